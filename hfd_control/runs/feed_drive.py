"""The run of the two-mass feed drive read back from its bag (``python -m hfd_control.analyze``).

Each bag recorded by ``python -m hfd_sim.run --record DIR`` carries its run description
(:mod:`hfd_control.runs.run_data`); the signals are read back by sample index ``k = stamp / dt``
(:func:`hfd_control.runs.samples.read_samples`) from ``/hfd/reference`` (y_d),
``/hfd/joint_states`` (z), ``/hfd/nominal_force`` (u0), ``/hfd/force_cmd`` (u),
``/hfd/allocation`` and ``/hfd/allocation_applied`` (v, v̂), ``/hfd/proxy`` (u_D0, u_D) and
``/hfd/disturbance`` (d), and the metrics are computed by the same function as the run's own
JSON (:func:`hfd_control.core.simulation.run_metrics`), so they agree to rounding. Keys that are
not signals: ``wall_s`` is the span of the receive times of ``/hfd/force_cmd`` [s]; ``K_AL``
comes from the scenario's allocator design; ``infeasible_samples`` and the raw-limit counters
from the saturation node's last ``/hfd/diagnostics`` status, else the run description (an
offline bag), else ``None``. A message the contract's codec does not take as is is decoded by
:func:`hfd_control.bag.reader.deserialize` (no rclpy either).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from hfd_control import contract as c
from hfd_control.bag.reader import BagReader, deserialize
from hfd_control.runs.run_data import scenario_from_run_data
from hfd_control.runs.samples import Signal, read_samples

#: topic -> (SampleLog array, column offset) of each signal read back
_ARRAYS: dict[str, tuple[str, int]] = {
    c.TOPIC_REFERENCE: ('y_d', 0),
    c.TOPIC_JOINT_STATES: ('z', 0),
    c.TOPIC_NOMINAL_FORCE: ('u0', 0),
    c.TOPIC_FORCE_CMD: ('u', 0),
    c.TOPIC_ALLOCATION: ('v', 0),
    c.TOPIC_ALLOCATION_APPLIED: ('v', 1),
    c.TOPIC_PROXY: ('proxy', 0),
    c.TOPIC_DISTURBANCE: ('d', 0),
}
#: topic -> (contract codec, SampleLog array, first column): no message objects
SIGNALS: dict[str, Signal] = {
    topic: Signal(c.CODECS[topic], name, col) for topic, (name, col) in _ARRAYS.items()}
#: topic -> (first JointState field of the contract, number of values): what the fallback
#: decoder reads of a message the codec refuses
_FIELDS: dict[str, tuple[str, int]] = {
    topic: (next(iter(c.TOPICS[topic].fields)), len(c.TOPICS[topic].names)) for topic in _ARRAYS}
REQUIRED = (c.TOPIC_REFERENCE, c.TOPIC_JOINT_STATES, c.TOPIC_FORCE_CMD)


class BagRun(NamedTuple):
    """One run read back from its bag."""

    path: Path
    scenario: Any
    log: Any                 # hfd_control.core.simulation.SampleLog
    wall_s: float | None     # receive-time span of /hfd/force_cmd [s]
    counters: dict[str, Any]   # the saturation handler's: core.simulation.SATURATION_COUNTERS

    @property
    def label(self) -> str:
        limit = self.scenario.saturation.force_limit
        return self.scenario.allocator + ('' if limit is None else f' ±{limit:g} N')


def load_run(path: str | Path, progress: bool = True) -> BagRun:
    """Read the run of bag ``path`` into a ``SampleLog`` (one row per sample k).

    Raises:
        BagReadError: no run description, a required topic missing, or a sample missing or
            recorded twice.
    """
    from hfd_control.core.simulation import SampleLog, counters_from_values

    counters = None

    def diagnostics(raw: Any) -> None:            # the saturation node's last counters
        nonlocal counters
        for status in deserialize(raw).status:
            if status.name == c.status_name('saturation'):
                counters = counters_from_values(c.parse_status(status))

    with BagReader(path) as bag:
        sc = scenario_from_run_data(bag.run_data())
        n = sc.n_steps
        arrays = {'y_d': np.full(n, np.nan), 'z': np.full((n, 4), np.nan),
                  'u0': np.full((n, 2), np.nan), 'u': np.full((n, 2), np.nan),
                  'v': np.full((n, 2), np.nan), 'proxy': np.full((n, 2), np.nan),
                  'd': np.full(n, np.nan)}
        got = read_samples(bag, path, n, round(sc.dt * 1e9), SIGNALS, arrays, REQUIRED,
                           fallback=_decode_message, others={c.TOPIC_DIAGNOSTICS: diagnostics},
                           times_of=c.TOPIC_FORCE_CMD, progress=progress)
        if counters is None:                       # an offline bag: stored with the run
            stored = bag.run_data()
            counters = counters_from_values({k[4:]: v for k, v in stored.items()
                                             if k.startswith('hfd.')})
    log = SampleLog(t=np.arange(n) * sc.dt, **arrays)
    u_times = got.times
    wall = (max(u_times) - min(u_times)) * 1e-9 if u_times else None
    return BagRun(Path(path), sc, log, wall, counters)


def _decode_message(raw: Any) -> tuple[int, list[float]]:
    """``(stamp_ns, values)`` of a message the contract's codec does not take as is (other
    channel names, a foreign publisher): decoded into its message object."""
    msg = deserialize(raw)
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    field, width = _FIELDS[raw.topic]
    values = list(getattr(msg, field)[:width])
    if raw.topic == c.TOPIC_JOINT_STATES:          # z1, z2 then their velocities
        values += list(msg.velocity[:2])
    return stamp, values


def run_metrics(run: BagRun) -> dict[str, Any]:
    """The run's JSON metrics from its bag (same keys as ``hfd_sim.run``'s JSON, assembled by
    the same :func:`hfd_control.core.simulation.run_metrics`; no allocator counters)."""
    from hfd_control.core.allocator_design import design_pb
    from hfd_control.core.choices import AllocatorKind
    from hfd_control.core.simulation import run_metrics as assemble

    sc = run.scenario
    k_al = design_pb(sc.plant, sc.motors, sc.pb).k_al if sc.allocator == AllocatorKind.PB else None
    return assemble(sc, run.log, run.wall_s, run.counters, k_al=k_al)
