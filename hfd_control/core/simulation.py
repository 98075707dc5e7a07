"""Offline closed loop: the reference ordering that the ROS node graph reproduces bit for bit.

One sample ``k`` (SPEC §4)::

    z = plant.output()                       # z[k]
    y_d, v_d, a_d = trajectory.sample(k)
    u0 = controller.step(y_d, v_d, a_d, z2)  # u0[k]
    v = allocator.output()                   # from the allocator state after k−1
    u1, u2, v̂ = saturation.step(*u0, v)      # u[k]
    allocator.update(*u0, u1, u2, v̂)
    plant.update(u1, u2, d[k])               # integrate to k+1
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Callable, Dict, Optional

import numpy as np

from .allocator_design import discrete_pb_blocks
from .allocators import NoAllocator, ProxyAllocator, SmbAllocator
from .disturbance import disturbance_sequence
from .filters import lowpass_block
from .metrics import compute_metrics
from .nominal_ch2 import build_nominal
from .nullspace import static_null_space, zero_map
from .plant import TwoMassPlant
from .saturation import ForceLimits, RecedingHorizon, SaturationHandler
from .trajectory import TrajectoryGenerator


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


def build_allocator(sc, plant: TwoMassPlant):
    """``(allocator, null_space_map, design)`` for ``sc.allocator``."""
    if sc.allocator == 'none':
        return NoAllocator(), zero_map(sc.dt), None
    if sc.allocator == 'smb':
        return SmbAllocator(sc.motors.R, sc.smb.kz, sc.dt), static_null_space(sc.dt), None
    blocks, design = discrete_pb_blocks(plant, sc.motors, sc.pb)
    # the anti-windup copy only acts when v is bounded (v̂ = v otherwise): leave it out then
    bounded = sc.saturation.force_limit is not None
    alloc = ProxyAllocator(blocks['beta'], blocks['hff'], blocks['hfb'], blocks['null'],
                           anti_windup=sc.pb.anti_windup and bounded)
    # the saturation handler owns its own copy of the null-space map
    return alloc, blocks['null'].copy(), design


def build_saturation(sc, null) -> SaturationHandler:
    """The handler of ``sc``; with a force limit its forecast is calibrated here."""
    cfg = sc.saturation
    if cfg.force_limit is None:
        return SaturationHandler(null)
    horizon = RecedingHorizon.from_seconds(sc.dt, cfg.horizon_s, cfg.solve_period_s,
                                           cfg.margin, cfg.objective)
    sat = SaturationHandler(null, ForceLimits.symmetric(cfg.force_limit),
                            lowpass_block(cfg.lowpass_hz, sc.dt), horizon,
                            weights=np.diag(sc.motors.R))
    log = calibration_log(sc)
    sat.forecaster.fit(log.u0, log.v[:, 0])
    return sat


_CALIBRATION: Dict[str, 'SampleLog'] = {}


def calibration_log(sc) -> 'SampleLog':
    """The unconstrained run the forecast is fitted on: ``sc`` without limits, with the
    independent noise seed ``seed + calibration_seed_offset`` and at least the whole move (so a
    cut run forecasts like the full one); cached per scenario."""
    full = sc.replace(duration_s=None).duration
    cal = sc.with_force_limit(None).replace(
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
        vk = alloc.output()
        u1, u2, va = sat.step(u01, u02, vk)
        if applied:
            applied(u1, u2)
        alloc.update(u01, u02, u1, u2, va)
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
    """The run's JSON metrics (without ``wall_s``)."""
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
    return head


def run_offline(sc, progress: Optional[Callable[[int, int], None]] = None) -> RunResult:
    """Build the loop, run it, and compute the metrics (``wall_s`` = loop time only)."""
    loop = build_loop(sc)
    loop.saturation                  # built (and calibrated) outside the timed loop
    loop.controller                  # so is a Ch. 2 state feedback (designed on first use)
    t0 = time.perf_counter()
    log = run_loop(loop, progress)
    wall = time.perf_counter() - t0
    metrics = result_metrics(sc, log, loop.plant)
    metrics['wall_s'] = wall
    if loop.design is not None:
        metrics['K_AL'] = loop.design.k_al
    metrics['infeasible_samples'] = loop.saturation.infeasible_count
    return RunResult(metrics=metrics, log=log)
