"""Offline closed loop: the reference ordering that the ROS node graph reproduces bit for bit.

One sample ``k`` (SPEC §4)::

    z = plant.output()                       # z[k]
    y_d, v_d, a_d = trajectory.sample(k)
    u0 = controller.step(y_d, v_d, a_d, z2)  # u0[k]
    v = allocator.output(z)                  # from the allocator state after k−1 (and z[k])
    u1, u2, v̂ = saturation.step(*u0, v)      # u[k]
    allocator.update(*u0, u1, u2, v̂)
    plant.update(u1, u2, d[k])               # integrate to k+1

A run's JSON object is assembled by :func:`run_metrics` alone, whoever made the run (this loop,
the node graph, a bag read back by ``hfd_control.analyze``): the metrics of its
:class:`SampleLog` plus the counters. The core reads no clock; ``wall_s`` is the runner's.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Callable, Dict, Mapping, Optional

import numpy as np

from .allocator_design import discrete_pb_blocks
from .allocators import NoAllocator, ProxyAllocator, SmbAllocator
from .causal_limit import causal_limit
from .disturbance import disturbance_sequence
from .errors import ConfigError
from .filters import lowpass_block
from .metrics import compute_metrics
from .nominal import NominalController
from .nominal_ch2 import build_nominal
from .nullspace import dynamic_null_space, static_null_space, zero_map
from .optimal import NominalLoop, OptimalAllocator, null_space_lq
from .plant import TwoMassPlant
from .saturation import ForceLimits, RecedingHorizon, SaturationHandler
from .trajectory import TrajectoryGenerator, profile


@dataclass
class Loop:
    """Fresh blocks for one run of a scenario.

    The saturation handler is built on first use: with a force limit its forecast calibration
    (an unconstrained run, ~1 s) is only paid by whoever steps it (the saturation node, not
    every node process of the graph). So is the nominal controller (a Ch. 2 state feedback is
    designed at start-up, ~30 s: only the controller node pays it).
    """

    scenario: object
    plant: TwoMassPlant
    trajectory: TrajectoryGenerator
    allocator: object
    null_map: object
    disturbance: np.ndarray
    design: Optional[object] = None

    @functools.cached_property
    def controller(self):
        """NominalController (Table 3.1) or nominal_ch2.Ch2Controller."""
        return build_nominal(self.scenario)

    @functools.cached_property
    def saturation(self) -> SaturationHandler:
        return build_saturation(self.scenario, self.null_map)

    @property
    def dt(self) -> float:
        return self.scenario.dt

    @property
    def n_steps(self) -> int:
        return self.scenario.n_steps


def planned_reference(sc, extra: int = 0) -> np.ndarray:
    """The planned ``(y_d, v_d, a_d)`` of every sample (and ``extra`` more), ``(n, 3)``."""
    t = np.arange(sc.n_steps + extra) * sc.dt
    return np.column_stack(profile(sc.trajectory, t))


def build_allocator(sc, plant: TwoMassPlant):
    """``(allocator, null_space_map, design)`` for ``sc.allocator``."""
    if sc.allocator == 'optimal':
        if not sc.nominal.is_thesis_ch3:
            raise ConfigError(
                'allocator optimal forecasts u0 with a model of the nominal loop and supports the '
                'rigid-body FF + PID of Table 3.1 only, got controller.feedforward '
                f'{sc.nominal.feedforward!r}, feedback {sc.nominal.feedback!r}; use controller '
                'feedforward: rb, feedback: pid, or allocator pb')
        null = dynamic_null_space(plant, sc.pb.hv_order, sc.pb.hv_cutoff_hz)
        ctrl = NominalController(sc.plant, sc.controller, sc.dt)
        alloc = OptimalAllocator(null, sc.motors.R, NominalLoop.build(plant.model, ctrl),
                                 planned_reference(sc), sc.optimal,
                                 model_recovery=sc.saturation.force_limit is not None)
        return alloc, null.copy(), None
    if sc.allocator == 'none':
        return NoAllocator(), zero_map(sc.dt), None
    if sc.allocator == 'smb':
        return SmbAllocator(sc.motors.R, sc.smb.kz, sc.dt), static_null_space(sc.dt), None
    blocks, design = discrete_pb_blocks(plant, sc.motors, sc.pb)
    # the anti-windup copy only acts when v is bounded (v̂ = v otherwise): leave it out then
    bounded = sc.saturation.force_limit is not None or sc.saturation.raw_limit is not None
    alloc = ProxyAllocator(blocks['beta'], blocks['hff'], blocks['hfb'], blocks['null'],
                           anti_windup=sc.pb.anti_windup and bounded)
    # the saturation handler owns its own copy of the null-space map
    return alloc, blocks['null'].copy(), design


def build_saturation(sc, null) -> SaturationHandler:
    """The handler of ``sc``; with a force limit its forecast is calibrated here."""
    cfg = sc.saturation
    raw = dict(raw_limits=cfg.raw_limit,
               feedforward=NominalController(sc.plant, sc.controller, sc.dt).feedforward(
                   planned_reference(sc, extra=1)) if cfg.raw_limit is not None else None)
    if sc.allocator == 'optimal' and cfg.force_limit is None:
        # it sees v̂ and feeds its null-space state back (v = −K x + ...): model its reaction
        raw['feedback_gain'] = null_space_lq(null, sc.motors.R, sc.optimal.epsilon)[0]
    if cfg.force_limit is None:
        return SaturationHandler(null, **raw)
    horizon = RecedingHorizon.from_seconds(sc.dt, cfg.horizon_s, cfg.solve_period_s,
                                           cfg.margin, cfg.objective)
    sat = SaturationHandler(null, ForceLimits.symmetric(cfg.force_limit),
                            lowpass_block(cfg.lowpass_hz, sc.dt), horizon,
                            weights=np.diag(sc.motors.R), **raw)
    log = calibration_log(sc)
    sat.forecaster.fit(log.u0, log.v[:, 0])
    return sat


_CALIBRATION: Dict[str, 'SampleLog'] = {}


def calibration_log(sc) -> 'SampleLog':
    """The unconstrained run the forecast is fitted on: ``sc`` without limits (low-passed and
    raw: the allocators recover from every correction, so their wish is the unconstrained one),
    with the independent noise seed ``seed + calibration_seed_offset`` and at least the whole
    move (so a cut run forecasts like the full one); cached per scenario."""
    full = sc.replace(duration_s=None).duration
    cal = sc.with_force_limit(None).replace(
        saturation=dataclasses.replace(sc.saturation, force_limit=None, raw_limit=None),
        seed=sc.seed + sc.saturation.calibration_seed_offset,
        duration_s=max(sc.duration, full))       # a cut run is calibrated like the whole one
    key = repr(cal)
    if key not in _CALIBRATION:
        _CALIBRATION.clear()
        _CALIBRATION[key] = run_loop(build_loop(cal))
    return _CALIBRATION[key]


def build_loop(sc) -> Loop:
    plant = TwoMassPlant(sc.plant, sc.dt)
    alloc, null, design = build_allocator(sc, plant)
    return Loop(scenario=sc, plant=plant,
                trajectory=TrajectoryGenerator(sc.trajectory, sc.dt, sc.n_steps),
                allocator=alloc, null_map=null,
                disturbance=disturbance_sequence(sc.disturbance, sc.dt, sc.n_steps, sc.seed),
                design=design)


@dataclass
class SampleLog:
    """Signals of one run, one row per sample (SI units)."""

    t: np.ndarray
    y_d: np.ndarray
    z: np.ndarray        # (n, 4): z1, z2, ż1, ż2
    u0: np.ndarray       # (n, 2)
    u: np.ndarray        # (n, 2)
    v: np.ndarray        # (n, 2): v, v̂
    proxy: np.ndarray    # (n, 2): u_D0, u_D
    d: np.ndarray


@dataclass
class RunResult:
    metrics: Dict[str, object]
    log: SampleLog


def run_loop(loop: Loop, progress: Optional[Callable[[int, int], None]] = None) -> SampleLog:
    """Run every sample of ``loop`` in the reference order; returns the log."""
    n = loop.n_steps
    t = np.arange(n) * loop.dt
    y_d, z, u0, u, v, proxy = [], [], [], [], [], []
    plant, traj, ctrl = loop.plant, loop.trajectory, loop.controller
    alloc, sat = loop.allocator, loop.saturation
    d = loop.disturbance
    d_list = d.tolist()
    chunk = max(1, n // 20)
    full_state = getattr(ctrl, 'full_state', False)     # Ch. 2 state feedback needs all of z
    applied = getattr(ctrl, 'null_motion', None) is not None and ctrl.applied
    for k in range(n):
        zk = plant.output()
        yd, vd, ad = traj.sample(k)
        if full_state:
            u01, u02 = ctrl.step_z(yd, vd, ad, zk)
        else:
            u01, u02 = ctrl.step(yd, vd, ad, zk[1])
        vk = alloc.output(zk)
        u1, u2, va = sat.step(u01, u02, vk)
        if applied:
            applied(u1, u2)
        alloc.update(u01, u02, u1, u2, va, zk)
        plant.update(u1, u2, d_list[k])
        y_d.append(yd)
        z.append(zk)
        u0.append((u01, u02))
        u.append((u1, u2))
        v.append((vk, va))
        proxy.append(alloc.proxy)
        if progress is not None and (k + 1) % chunk == 0:
            progress(k + 1, n)
    return SampleLog(t=t, y_d=np.array(y_d), z=np.array(z).reshape(-1, 4),
                     u0=np.array(u0).reshape(-1, 2), u=np.array(u).reshape(-1, 2),
                     v=np.array(v).reshape(-1, 2), proxy=np.array(proxy).reshape(-1, 2),
                     d=d.copy())


def result_metrics(sc, log: SampleLog, plant: Optional[TwoMassPlant] = None) -> Dict[str, object]:
    """The metrics of the run's signals ``log`` (the first keys of :func:`run_metrics`)."""
    m = compute_metrics(sc, log.t, log.y_d, log.z[:, 1], log.u,
                        proxy=log.proxy[:, 1] if sc.allocator == 'pb' else None, plant=plant)
    head = {'allocator': sc.allocator, 'force_limit_N': sc.saturation.force_limit,
            'rate_hz': sc.rate_hz, 'seed': sc.seed, 'steps': len(log.t)}
    if not sc.nominal.is_thesis_ch3:                # Ch. 2 nominal controller: name it
        n = sc.nominal
        head['feedforward'] = n.feedforward if n.feedforward == 'rb' else f'neo_{n.k_ff:g}'
        head['feedback'] = 'pid' if n.feedback == 'pid' else \
            ('given_K' if n.K is not None else n.gains)
    head.update(m)
    raw = sc.saturation.raw_limit
    head['raw_limit_N'] = None if raw is None else [float(x) for x in raw]
    head['P_causal_W'] = run_causal_limit(sc, log, plant)
    return head


#: samples between the last cut force the loop knows and the v it informs: v[k] is chosen with
#: the plant state z[k], which reveals d[k−1] (core.optimal), so the limit is taken at lag 1
LOOP_INFO_LAG = 1


def run_causal_limit(sc, log: SampleLog, plant: Optional[TwoMassPlant] = None
                     ) -> Optional[float]:
    """``P_causal`` of the run (:mod:`~hfd_control.core.causal_limit`), or None where the logged
    ``u0`` is not the nominal loop's (SMB's static ``B⊥`` is not an exact null space) or a
    sample is missing from the log."""
    if sc.allocator == 'smb' or len(log.t) < 16 or not np.all(np.isfinite(log.d)):
        return None
    return float(causal_limit(sc, log.u0, log.d, plant, info_lag=LOOP_INFO_LAG)['P_causal_W'])


def offline_loop(sc) -> Loop:
    """:func:`build_loop` with the blocks a node builds on first use built now (the saturation
    handler with its forecast calibration, a Ch. 2 state feedback design): what a runner does
    before it starts its clock, so that a timed :func:`run_loop` is the loop alone."""
    loop = build_loop(sc)
    loop.saturation                  # built (and calibrated) on first use
    loop.controller                  # so is a Ch. 2 state feedback (designed on first use)
    return loop


def run_offline(sc, progress: Optional[Callable[[int, int], None]] = None) -> RunResult:
    """Build the loop, run it, and compute the metrics. ``wall_s`` is None: the core reads no
    clock; the runner times the loop (``hfd_sim.run.run_offline_timed``)."""
    loop = offline_loop(sc)
    log = run_loop(loop, progress)
    return RunResult(metrics=loop_metrics(loop, log, None), log=log)


def run_metrics(sc, log: SampleLog, wall_s: Optional[float], saturation: Mapping[str, object],
                allocator: Optional[Mapping[str, object]] = None, k_al: Optional[float] = None,
                plant: Optional[TwoMassPlant] = None) -> Dict[str, object]:
    """The run's JSON object, assembled in this one place for every way a run is made (offline,
    the node graph in one process or one per node, a bag read back by ``hfd_control.analyze``):
    :func:`result_metrics` of the signals, ``wall_s`` [s] as the runner measured it,
    ``K_AL`` (PB), the saturation handler's counters (:data:`SATURATION_COUNTERS`) and the
    optimal allocator's (:func:`allocator_counters`)."""
    out = result_metrics(sc, log, plant)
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
        k_al=None if loop.design is None else loop.design.k_al, plant=loop.plant)


def allocator_counters(alloc) -> Dict[str, object]:
    """What the optimal allocator reports (JSON keys; empty for the others): samples whose
    received ``u0`` differed from its model of the nominal loop by more than the tolerance
    (the allocator is configured for another controller or plant), and the harmonics it
    identified last [Hz]."""
    if getattr(alloc, 'kind', None) != 'optimal':
        return {}
    return {'u0_model_mismatches': int(alloc.mismatches),
            'harmonics_hz': [round(float(f), 3) for f in alloc.last_frequencies]}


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
