"""The run of a generic LTI plant (``plant.kind: lti``, thesis §4.4) read back from its bag.

A bag recorded by ``python -m hfd_sim.run --scenario <lti file> --backend ros --record DIR``
carries :func:`hfd_control.runs.run_data.lti_run_data`; the signals are read by sample index
``k = stamp / dt`` (:func:`hfd_control.runs.samples.read_samples`, the feed drive's reader too)
with the channel names of the scenario
(:data:`hfd_control.contract.LTI_TOPICS`): y from ``/hfd/joint_states``, u0 from
``/hfd/nominal_force``, Δu from ``/hfd/allocation``, u from ``/hfd/force_cmd``, u_D from
``/hfd/proxy`` (PB). Table 4.1's columns (:func:`hfd_control.core.mimo.loop.loop_metrics`):
``max_dy`` against the offline run without allocation of the same scenario
(:func:`~hfd_control.core.mimo.loop.run_per_sample`), ``P_bar_total_W``, ``P_W`` per input
(steady state), ``P_total_W``.
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from hfd_control import contract as c
from hfd_control.bag.reader import BagReader
from hfd_control.runs.run_data import lti_scenario_from_run_data
from hfd_control.runs.samples import Signal, read_samples

#: topic -> run key (run_per_sample's); the REQUIRED ones must hold every sample once
SIGNALS = {c.TOPIC_JOINT_STATES: 'y', c.TOPIC_FORCE_CMD: 'u', c.TOPIC_NOMINAL_FORCE: 'u0',
           c.TOPIC_ALLOCATION: 'du', c.TOPIC_PROXY: 'u_D'}
REQUIRED = (c.TOPIC_JOINT_STATES, c.TOPIC_FORCE_CMD)


class LtiBagRun(NamedTuple):
    """One LTI run read back from its bag."""

    path: Path
    system: Any              # core.mimo.simulation.MimoSystem, the bag's scenario designed
    allocator: str
    run: dict                # run_per_sample's keys, from the bag
    messages: dict           # messages per topic in the bag


def load_lti_run(path: str | Path) -> LtiBagRun:
    """Read the LTI run of bag ``path`` (signals by sample; the design rebuilt from the
    scenario text in the bag).

    Raises:
        BagReadError: no lti run description, a required topic missing, or a sample of it
            missing or recorded twice.
    """
    from hfd_control.core.mimo.loop import system_channels
    from hfd_control.core.mimo.simulation import build_system

    with BagReader(path) as bag:
        sc, allocator = lti_scenario_from_run_data(bag.run_data())
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')          # scipy's BadCoefficients on W_d's tf2ss
            system = build_system(sc)
        codecs = c.lti_codecs(system_channels(system))
        n = sc.n_steps
        signals = {topic: Signal(codecs[topic], name) for topic, name in SIGNALS.items()}
        present = set(bag.topics())
        arrays = {name: np.full((n, len(codecs[topic].names)), np.nan)
                  for topic, name in SIGNALS.items() if topic in present}
        read_samples(bag, path, n, round(sc.dt * 1e9), signals, arrays, REQUIRED)
        messages = dict(sorted(bag.message_counts().items()))
    run = dict(arrays, t=np.arange(n) * sc.dt)
    if 'u_D' in run and np.isnan(run['u_D']).any():
        del run['u_D']                # no (complete) proxy: loop_metrics filters u by β
    return LtiBagRun(Path(path), system, allocator, run, messages)


def lti_bag_metrics(run: LtiBagRun) -> dict[str, Any]:
    """Table 4.1's columns of the bag's run plus ``scenario``, ``allocator``, ``steps``,
    ``dt_s``, ``messages`` (per topic)."""
    from hfd_control.core.mimo.loop import build_mimo_loop, loop_metrics, run_per_sample
    ref = run_per_sample(build_mimo_loop(run.system, 'none'))
    sc = run.system.scenario
    return {'scenario': sc.name, 'plant': 'lti', 'allocator': run.allocator,
            'steps': sc.n_steps, 'dt_s': sc.dt, **loop_metrics(run.system, run.run, ref['y']),
            'messages': run.messages}
