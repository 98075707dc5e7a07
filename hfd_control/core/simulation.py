"""Offline closed loop: the reference ordering that the ROS node graph reproduces bit for bit.

One sample ``k`` (docs/design_basis.md §4)::

    z = plant.output()                       # z[k]
    y_d, v_d, a_d = trajectory.sample(k)
    u0 = controller.step(y_d, v_d, a_d, z2)  # u0[k]
    v = allocator.output(z)                  # from the allocator state after k−1 (and z[k])
    u1, u2, v̂ = saturation.step(*u0, v)      # u[k]
    allocator.update(*u0, u1, u2, v̂)
    plant.update(u1, u2, d[k])               # integrate to k+1

The blocks come from their factories (:mod:`.factory`, :class:`~.factory.Loop`); the sample
loop itself is :func:`~.sample_order.run_loop` (re-exported here). A run's JSON object is
assembled by :func:`run_metrics` alone, whoever made the run (this loop, the node graph, a bag
read back by ``hfd_control.analyze``): the metrics of its :class:`SampleLog` plus the counters.
The core reads no clock; ``wall_s`` is the runner's.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, Mapping, Optional, Tuple

import numpy as np

from .causal_limit import causal_limit, run_nominal_loop
from .choices import (NULL_SPACE_ALLOCATORS, PROXY_ALLOCATORS, AllocatorKind, FeedbackKind,
                      FeedforwardKind)
from .factory import Loop, build_loop  # noqa: F401 - the loop's blocks (re-exported)
from .machine import scenario_machine_plant
from .metrics import compute_metrics
from .plant import TwoMassPlant
from .robust import leak_metrics
from .sample_order import SampleLog, run_loop  # noqa: F401 - the sample loop (re-exported)
from .saturation import SaturationHandler


@dataclass
class RunResult:
    metrics: Dict[str, object]
    log: SampleLog


def result_metrics(sc, log: SampleLog, plant: Optional[TwoMassPlant] = None,
                   controller=None) -> Dict[str, object]:
    """The metrics of the run's signals ``log`` (the first keys of :func:`run_metrics`);
    ``controller`` the nominal controller block that ran (default: the scenario's), whose loop
    ``P_causal`` is computed on (``P_causal_loop`` says which: its model or identified)."""
    m = compute_metrics(sc, log.t, log.y_d, log.z[:, 1], log.u,
                        proxy=log.proxy[:, 1] if sc.allocator in PROXY_ALLOCATORS else None,
                        plant=plant)
    head = {'allocator': sc.allocator, 'force_limit_N': sc.saturation.force_limit,
            'rate_hz': sc.rate_hz, 'seed': sc.seed, 'steps': len(log.t)}
    if not sc.nominal.is_thesis_ch3:                # Ch. 2 nominal controller: name it
        n = sc.nominal
        head['feedforward'] = (n.feedforward if n.feedforward == FeedforwardKind.RB
                               else f'neo_{n.k_ff:g}')
        head['feedback'] = 'pid' if n.feedback == FeedbackKind.PID else \
            ('given_K' if n.K is not None else n.gains)
    head.update(m)
    raw = sc.saturation.raw_limit
    head['raw_limit_N'] = None if raw is None else [float(x) for x in raw]
    head['P_causal_W'], head['P_causal_loop'] = run_causal_limit(sc, log, plant, controller)
    if sc.allocator in NULL_SPACE_ALLOCATORS and np.all(np.isfinite(log.u0)):
        head.update(leak_metrics(sc, log.z, log.u, log.u0, log.y_d))   # core.robust
    return head


#: samples between the last cut force the loop knows and the v it informs: v[k] is chosen with
#: the plant state z[k], which reveals d[k−1] (core.optimal), so the limit is taken at lag 1
LOOP_INFO_LAG = 1


def run_causal_limit(sc, log: SampleLog, plant: Optional[TwoMassPlant] = None, controller=None
                     ) -> Tuple[Optional[float], str]:
    """``(P_causal, loop)`` of the run (:mod:`~hfd_control.core.causal_limit`) on the nominal
    loop of its own controller (:func:`~.causal_limit.run_nominal_loop`; ``loop`` its
    label), or None where the logged ``u0`` is not the nominal loop's (SMB's static ``B⊥`` is
    not an exact null space), a sample is missing from the log, or no linear controller
    replays the logged ``u0`` (the label says why)."""
    if sc.allocator == AllocatorKind.SMB:
        return None, 'not computable: SMB is not an exact null space'
    if len(log.t) < 16 or not (np.all(np.isfinite(log.d)) and np.all(np.isfinite(log.u0))
                               and np.all(np.isfinite(log.u)) and np.all(np.isfinite(log.z))):
        return None, 'not computable: samples missing from the log'
    if plant is None:
        plant = scenario_machine_plant(sc)
    found = run_nominal_loop(sc, log.u0, log.u, log.z, plant, controller)
    if found.loop is None:
        return None, found.label
    return float(causal_limit(sc, log.u0, log.d, plant, info_lag=LOOP_INFO_LAG,
                              loop=found.loop)['P_causal_W']), found.label


def offline_loop(sc) -> Loop:
    """:func:`build_loop` with every block built now (the saturation handler with its forecast
    calibration, a Ch. 2 state feedback design, the allocator design): what a runner does before
    it starts its clock, so that a timed :func:`run_loop` is the loop alone."""
    return build_loop(sc).build()


def run_offline(sc, progress: Optional[Callable[[int, int], None]] = None) -> RunResult:
    """Build the loop, run it, and compute the metrics. ``wall_s`` is None: the core reads no
    clock; the runner times the loop (``hfd_sim.run.run_offline_timed``)."""
    loop = offline_loop(sc)
    log = run_loop(loop, progress)
    return RunResult(metrics=loop_metrics(loop, log, None), log=log)


def run_metrics(sc, log: SampleLog, wall_s: Optional[float], saturation: Mapping[str, object],
                allocator: Optional[Mapping[str, object]] = None, k_al: Optional[float] = None,
                plant: Optional[TwoMassPlant] = None, controller=None) -> Dict[str, object]:
    """The run's JSON object, assembled in this one place for every way a run is made (offline,
    the node graph in one process or one per node, a bag read back by ``hfd_control.analyze``):
    :func:`result_metrics` of the signals, ``wall_s`` [s] as the runner measured it,
    ``K_AL`` (PB), the saturation handler's counters (:data:`SATURATION_COUNTERS`) and the
    optimal allocator's (:func:`allocator_counters`)."""
    out = result_metrics(sc, log, plant, controller)
    out['wall_s'] = wall_s
    if k_al is not None:
        out['K_AL'] = k_al
    out.update(saturation)
    out.update(allocator or {})
    return out


def loop_metrics(loop: Loop, log: SampleLog, wall_s: Optional[float],
                 saturation: Optional[Mapping[str, object]] = None,
                 allocator: Optional[Mapping[str, object]] = None) -> Dict[str, object]:
    """:func:`run_metrics` of a run of ``loop``'s blocks: ``K_AL`` from its design, the
    counters read off its saturation handler and allocator unless given (a graph of node
    processes has them from their diagnostics, not from blocks of this process)."""
    return run_metrics(
        loop.scenario, log, wall_s,
        saturation_counters(loop.saturation) if saturation is None else saturation,
        allocator_counters(loop.allocator) if allocator is None else allocator,
        k_al=None if loop.design is None else loop.design.k_al, plant=loop.plant,
        controller=loop.controller)


def allocator_counters(alloc) -> Dict[str, object]:
    """What the optimal allocator reports (JSON keys; empty for the others): samples whose
    received ``u0`` differed from its model of the nominal loop by more than the tolerance
    (the allocator is configured for another controller or plant), and the harmonics it
    identified last [Hz], how many disturbance identifications a free-running node applied
    a sample late (0 offline and in lock-step); with ``forecast: agnostic`` also how often it
    switched to a newly identified controller and how many controller fits a free-running
    node applied a sample late (their worker was not done by the fit delay; 0 offline and in
    lock-step)."""
    if getattr(alloc, 'kind', None) != AllocatorKind.OPTIMAL:
        return {}
    out = {'u0_model_mismatches': int(alloc.mismatches),
           'harmonics_hz': [round(float(f), 3) for f in alloc.last_frequencies],
           'late_identifications': int(alloc.late_identifications)}
    if getattr(alloc, 'layout', None) is not None:      # forecast agnostic
        out['controller_switches'] = int(alloc.controller_switches)
        out['late_fits'] = int(alloc.late_fits)
    if hasattr(alloc, 'counters'):                       # the bound in its own QP
        out.update(alloc.counters())
    return out


#: the saturation handler's counters a run reports (JSON keys, diagnostics values, bag run data)
SATURATION_COUNTERS = ('infeasible_samples', 'raw_governed_samples', 'raw_infeasible_samples',
                       'raw_clamped_samples', 'raw_clamp_max_N')


def saturation_counters(sat: SaturationHandler) -> Dict[str, object]:
    """The counters of a run's handler (:data:`SATURATION_COUNTERS`): solves left infeasible by
    the low-pass correction, samples the raw-force governor corrected or found infeasible, and
    samples the final clamp cut (with the largest cut [N])."""
    gov = sat.governor
    return {'infeasible_samples': sat.infeasible_count,
            'raw_governed_samples': 0 if gov is None else gov.active_count,
            'raw_infeasible_samples': 0 if gov is None else gov.infeasible_count,
            'raw_clamped_samples': sat.raw_clamped_count,
            'raw_clamp_max_N': float(sat.raw_clamp_max_N)}


def counters_from_values(values) -> Dict[str, object]:
    """:data:`SATURATION_COUNTERS` as numbers from strings (a diagnostics status, a bag's run
    data); a missing one is None."""
    out: Dict[str, object] = {}
    for key in SATURATION_COUNTERS:
        text = values.get(key)
        if text in (None, '', 'None'):
            out[key] = None
        else:
            out[key] = float(text) if key.endswith('_N') else int(float(text))
    return out
