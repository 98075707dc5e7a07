"""One factory per block of the loop, and :class:`Loop`, the blocks of one run built on demand.

Each factory takes the scenario (and what it needs of the others' designs) and returns a fresh
block at its state before sample 0:

* :func:`build_plant` — the ZOH two-mass model (the plant the allocator designs use),
  :func:`build_machine` — the plant the simulator runs (:mod:`.machine`; the model when the
  scenario has no ``machine:``),
* :func:`build_trajectory`, :func:`build_controller` (the nominal controller),
  :func:`build_disturbance` (the cut force of every sample),
* :func:`build_null_map` and :func:`build_allocator` — the allocator and its null-space map come
  from one design: the map is built once, the allocator is built around it and the saturation
  handler steps its own copy,
* :func:`calibrate` then :func:`build_saturation` — with a force limit the handler's forecast is
  fitted on an unconstrained run; that run is an explicit step whose result
  (:class:`Calibration`) is passed in, so whoever builds the handler pays for it and can keep
  it (nothing is cached behind the caller's back).

A node builds only its own block (the saturation node: the null-space map, the calibration and
the handler; the controller node: the controller), as a ``PidROS`` holds one ``Pid``;
:class:`Loop` gives every block of a scenario to whoever asks and builds each on first use.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

import numpy as np

from .allocator_design import PbDesignResult, discrete_pb_blocks
from .allocators import NoAllocator, ProxyAllocator, SmbAllocator
from .choices import NULL_SPACE_ALLOCATORS, AllocatorKind, BoundMethod, ForecastKind, PlanSource
from .disturbance import disturbance_sequence
from .errors import ConfigError
from .filters import lowpass_block
from .input_checks import check_sampling
from .excitation import ExcitedController, excitation_sequence
from .lti import DiscreteStateSpace
from .machine import scenario_machine_plant
from .nominal import NominalController
from .nominal_ch2 import build_nominal
from .nullspace import dynamic_null_space, static_null_space, zero_map
from .nominal_loop import NominalLoop
from .optimal import OptimalAllocator, null_space_lq
from .plant import TwoMassPlant
from .protocols import Allocator, Controller
from .sample_order import run_loop
from .saturation import ForceLimits, RecedingHorizon, SaturationHandler
from .trajectory import TrajectoryGenerator, profile


def planned_reference(sc, extra: int = 0) -> np.ndarray:
    """The planned ``(y_d, v_d, a_d)`` of every sample (and ``extra`` more), ``(n, 3)``."""
    t = np.arange(sc.n_steps + extra) * sc.dt
    return np.column_stack(profile(sc.trajectory, t))


def allocator_plan(sc) -> Optional[np.ndarray]:
    """The plan the optimal allocator of ``sc`` is built with: the scenario's
    (:func:`planned_reference`, ``allocator.optimal.plan: scenario``), else None (``topic``:
    given later by ``set_plan``; ``hold``: none)."""
    return planned_reference(sc) if sc.optimal.plan == PlanSource.SCENARIO else None


def build_plant(sc) -> TwoMassPlant:
    """The two-mass plant of ``sc`` (ZOH at the scenario rate), at rest."""
    return TwoMassPlant(sc.plant, sc.dt)


def build_machine(sc) -> TwoMassPlant:
    """The plant the simulator runs (``sc.machine``, else the model), at rest."""
    return scenario_machine_plant(sc)


def build_trajectory(sc) -> TrajectoryGenerator:
    """The planned move of ``sc``, sampled."""
    return TrajectoryGenerator(sc.trajectory, sc.dt, sc.n_steps)


def build_controller(sc, check: bool = True) -> Controller:
    """The nominal controller: :class:`~.nominal.NominalController` (Table 3.1) or a Ch. 2
    :class:`~.nominal_ch2.Ch2Controller` (a state feedback is designed here, ~30 s); with an
    ``excitation:`` its known signal is added to ``u0`` (:mod:`.excitation`). ``check``: refuse
    a PID that makes the nominal loop unstable (:func:`check_controller_design`;
    False only for searches that need unstable loops)."""
    if check:
        check_controller_design(sc)
    ctrl = build_nominal(sc)
    if getattr(sc, 'excitation', None) is None:
        return ctrl
    return ExcitedController(ctrl, excitation_sequence(sc.excitation, sc.dt, sc.n_steps))


def build_disturbance(sc) -> np.ndarray:
    """The cut force ``d`` [N] of every sample (seeded)."""
    return disturbance_sequence(sc.disturbance, sc.dt, sc.n_steps, sc.seed)


def build_null_map(sc, model: TwoMassPlant) -> DiscreteStateSpace:
    """The null-space map ``v -> u − u0`` of ``sc.allocator``'s design on the plant ``model``:
    the exact discrete one (PB, optimal), SMB's static ``B⊥``, or zero (none)."""
    if sc.allocator in NULL_SPACE_ALLOCATORS:
        return dynamic_null_space(model, sc.pb.hv_order, sc.pb.hv_cutoff_hz)
    if sc.allocator == AllocatorKind.SMB:
        return static_null_space(sc.dt)
    return zero_map(sc.dt)


def bound_in_allocator(sc) -> bool:
    """The low-passed force bound is held by the optimal allocator's own QP
    (``saturation.bound: qp``, :mod:`.optimal_bound`), not by the saturation handler."""
    return sc.saturation.force_limit is not None and sc.saturation.bound == BoundMethod.QP


def handler_force_limit(sc) -> Optional[float]:
    """The low-passed force limit the saturation handler holds [N] (None: none, or the
    allocator holds it)."""
    return None if bound_in_allocator(sc) else sc.saturation.force_limit


def _bounded(sc, alloc: OptimalAllocator, null: DiscreteStateSpace):
    """``alloc`` with the force bound in its own optimisation where ``sc`` asks for it."""
    if not bound_in_allocator(sc):
        return alloc
    from .optimal_bound import BoundedOptimalAllocator
    cfg = sc.saturation
    return BoundedOptimalAllocator(alloc, null, cfg.force_limit, cfg.raw_limit, cfg.lowpass_hz,
                                   cfg.horizon_s, cfg.solve_period_s, cfg.margin,
                                   R_diag=np.diag(sc.motors.R))


def build_allocator(sc, model: TwoMassPlant, null: Optional[DiscreteStateSpace] = None,
                    check: bool = True) -> Tuple[Allocator, Optional[PbDesignResult]]:
    """``(allocator, design)`` for ``sc.allocator`` around the null-space map ``null`` (default
    :func:`build_null_map`); ``design`` is PB's (K_AL, θ roots), else None. ``check``: refuse
    an unstable allocator loop first (:func:`check_allocator_design`; False
    only for searches that need unstable loops, core.robust.stability_margin)."""
    if check:
        check_allocator_design(sc)
    if null is None:
        null = build_null_map(sc, model)
    if sc.allocator == AllocatorKind.OPTIMAL and sc.optimal.plan != PlanSource.SCENARIO and \
            bound_in_allocator(sc):
        raise ConfigError(
            f'allocator.optimal.plan {sc.optimal.plan} with saturation.bound qp: not supported '
            '(the QP previews the scenario\'s plan); use plan scenario or bound handler')
    if sc.allocator == AllocatorKind.OPTIMAL and sc.optimal.forecast == ForecastKind.AGNOSTIC:
        # reads nothing of sc.controller / sc.nominal: the controller is identified from data
        return _bounded(sc, OptimalAllocator.agnostic(
            null, sc.motors.R, model.model, allocator_plan(sc), sc.optimal,
            model_recovery=sc.saturation.force_limit is not None), null), None
    if sc.allocator == AllocatorKind.OPTIMAL:
        if not sc.nominal.is_thesis_ch3:
            raise ConfigError(
                'allocator optimal forecasts u0 with a model of the nominal loop and supports the '
                'rigid-body FF + PID of Table 3.1 only (allocator.optimal.forecast: model), got '
                'controller.feedforward '
                f'{sc.nominal.feedforward!r}, feedback {sc.nominal.feedback!r}; use controller '
                'feedforward: rb, feedback: pid, or allocator.optimal.forecast: agnostic')
        ctrl = NominalController(sc.plant, sc.controller, sc.dt)
        return _bounded(sc, OptimalAllocator(
            null, sc.motors.R, NominalLoop.build(model.model, ctrl), allocator_plan(sc),
            sc.optimal, model_recovery=sc.saturation.force_limit is not None), null), None
    if sc.allocator == AllocatorKind.NONE:
        return NoAllocator(), None
    if sc.allocator == AllocatorKind.SMB:
        return SmbAllocator(sc.motors.R, sc.smb.kz, sc.dt), None
    blocks, design = discrete_pb_blocks(model, sc.motors, sc.pb)
    # the anti-windup copy only acts when v is bounded (v̂ = v otherwise): leave it out then
    bounded = sc.saturation.force_limit is not None or sc.saturation.raw_limit is not None
    return ProxyAllocator(blocks['beta'], blocks['hff'], blocks['hfb'], null,
                          anti_windup=sc.pb.anti_windup and bounded), design


@dataclass(frozen=True)
class Calibration:
    """The unconstrained run a force-limited handler's forecast is fitted on: its nominal
    forces ``u0`` (n×2) [N] and allocation ``v`` (n) [N], and the scenario it ran
    (:func:`calibration_scenario`; ``key`` = its repr, to check a handler is given its own)."""

    key: str
    u0: np.ndarray
    v: np.ndarray


def calibration_scenario(sc):
    """The scenario of ``sc``'s calibration run: ``sc`` without limits (low-passed and raw:
    the allocators recover from every correction, so their wish is the unconstrained one),
    with the independent noise seed ``seed + calibration_seed_offset``, at least the whole
    move (so a cut run forecasts like the full one), and on the model (``machine`` dropped: the
    forecast is part of the design, which only knows ``plant:``)."""
    full = sc.replace(duration_s=None).duration
    return sc.with_force_limit(None).replace(
        machine=None,                   # on the model: no design may know the machine
        saturation=dataclasses.replace(sc.saturation, force_limit=None, raw_limit=None),
        seed=sc.seed + sc.saturation.calibration_seed_offset,
        duration_s=max(sc.duration, full))       # a cut run is calibrated like the whole one


def calibrate(sc) -> Optional[Calibration]:
    """Run ``sc``'s calibration (an offline run of :func:`calibration_scenario`, ~1 s at
    10 kHz); None without a force limit (nothing to fit)."""
    if handler_force_limit(sc) is None:
        return None
    cal = calibration_scenario(sc)
    log = run_loop(Loop(cal))
    return Calibration(key=repr(cal), u0=log.u0, v=log.v[:, 0])


def build_saturation(sc, null: DiscreteStateSpace,
                     calibration: Optional[Calibration] = None) -> SaturationHandler:
    """The handler of ``sc`` on its own null-space map ``null``; with a force limit its
    forecast is fitted on ``calibration`` (:func:`calibrate` of the same scenario)."""
    cfg = sc.saturation
    raw = dict(raw_limits=cfg.raw_limit,
               feedforward=NominalController(sc.plant, sc.controller, sc.dt).feedforward(
                   planned_reference(sc, extra=1)) if cfg.raw_limit is not None else None)
    if sc.allocator == AllocatorKind.OPTIMAL and cfg.force_limit is None:
        # it sees v̂ and feeds its null-space state back (v = −K x + ...): model its reaction
        # (with a force limit its LQ state follows its own v: no reaction to the correction)
        raw['feedback_gain'] = null_space_lq(null, sc.motors.R, sc.optimal.epsilon)[0]
    if handler_force_limit(sc) is None:          # no bound, or the allocator's QP holds it
        return SaturationHandler(null, **raw)
    if calibration is None or calibration.key != repr(calibration_scenario(sc)):
        raise ConfigError(
            f'the saturation handler with force limit {cfg.force_limit} N needs the calibration '
            'of its own scenario (core.factory.calibrate(scenario)), got '
            + ('none' if calibration is None else 'the calibration of another scenario'))
    horizon = RecedingHorizon.from_seconds(sc.dt, cfg.horizon_s, cfg.solve_period_s,
                                           cfg.margin, cfg.objective)
    sat = SaturationHandler(null, ForceLimits.symmetric(cfg.force_limit),
                            lowpass_block(cfg.lowpass_hz, sc.dt), horizon,
                            weights=np.diag(sc.motors.R), **raw)
    sat.forecaster.fit(calibration.u0, calibration.v)
    return sat


class Loop:
    """The blocks of one run of ``scenario``, each built by its factory on first use.

    A node takes the block it owns (``loop.controller``, ...) and builds nothing else; the
    offline run (:func:`~.simulation.run_offline`) and the in-process graph take them all from
    one Loop. ``model`` is the plant model the allocator and the null-space map are designed
    on (the simulated ``plant`` may be replaced by a wrapper). ``calibration`` (optional) is
    the :func:`calibrate` result of ``scenario`` for the handler; without it the handler's
    build runs it. A block may be replaced by assignment (a recording or test wrapper).
    """

    #: run the design checks (:func:`check_controller_design`, :func:`check_allocator_design`)
    #: when the controller and the allocator are built
    check_design = True

    def __init__(self, scenario, calibration: Optional[Calibration] = None,
                 check_design: bool = True) -> None:
        self.scenario = scenario
        if not check_design:
            self.check_design = False
        if calibration is not None:
            self.calibration = calibration

    @functools.cached_property
    def model(self) -> TwoMassPlant:
        return build_plant(self.scenario)

    @functools.cached_property
    def plant(self) -> TwoMassPlant:
        return build_machine(self.scenario)

    @functools.cached_property
    def trajectory(self) -> TrajectoryGenerator:
        return build_trajectory(self.scenario)

    @functools.cached_property
    def controller(self) -> Controller:
        return build_controller(self.scenario, self.check_design)

    @functools.cached_property
    def disturbance(self) -> np.ndarray:
        return build_disturbance(self.scenario)

    @functools.cached_property
    def null_map(self) -> DiscreteStateSpace:
        """The designed map (never stepped: the allocator embeds it, the handler steps a copy)."""
        return build_null_map(self.scenario, self.model)

    @functools.cached_property
    def _allocation(self) -> Tuple[Allocator, Optional[PbDesignResult]]:
        return build_allocator(self.scenario, self.model, self.null_map, self.check_design)

    @functools.cached_property
    def allocator(self) -> Allocator:
        return self._allocation[0]

    @property
    def design(self) -> Optional[PbDesignResult]:
        """PB's design (K_AL, ...), else None."""
        return self._allocation[1]

    @functools.cached_property
    def calibration(self) -> Optional[Calibration]:
        return calibrate(self.scenario)

    @functools.cached_property
    def saturation(self) -> SaturationHandler:
        return build_saturation(self.scenario, self.null_map.copy(), self.calibration)

    def build(self) -> 'Loop':
        """Build every block now (before a timed run); returns the Loop."""
        for name in BLOCKS:
            getattr(self, name)
        return self

    @property
    def dt(self) -> float:
        return self.scenario.dt

    @property
    def n_steps(self) -> int:
        return self.scenario.n_steps


#: The blocks of a :class:`Loop`, in the order :meth:`Loop.build` builds them.
BLOCKS = ('plant', 'trajectory', 'controller', 'allocator', 'saturation', 'disturbance')


def build_loop(sc, calibration: Optional[Calibration] = None, check_design: bool = True
               ) -> Loop:
    """The :class:`Loop` of ``sc`` (its blocks are built on first use; ``check_design``: see
    :func:`build_allocator`)."""
    return Loop(sc, calibration, check_design)


# ---------------------------------------------------------------------------------------------
# design checks: the nominal and the allocator loop stable at the scenario's rate (spectral
# radius of the closed-loop state matrix); here, where the designs are built
def spectral_radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


#: An allocator loop is refused when its spectral radius exceeds 1 by more than this (round-off
#: of the eigenvalues of the ~30-state matrix). Measured radii: PB 0.99993 at 10 kHz, 0.99893
#: at 1 kHz (presets); the smallest instability of interest, the θ root at +0.48 rad/s of
#: K_AL = 270 (docs/design_basis.md §3), is exp(0.48 dt) - 1 = 4.8e-5 above 1 at 10 kHz.
RADIUS_TOL = 1e-8


def controller_loop_radius(sc) -> float:
    """Spectral radius of the nominal loop: ZOH two-mass plant, Tustin PID from -z2 to u2 (the
    feedforward is outside the loop)."""
    plant = TwoMassPlant(sc.plant, sc.dt).model
    pid = NominalController(sc.plant, sc.controller, sc.dt).pid
    Ap, Bp2, C2 = plant.A, plant.B[:, 1:2], plant.C[1:2, :]
    Ac, Bc, Cc, Dc = pid.A, pid.B, pid.C, pid.D
    A = np.block([[Ap - Bp2 @ Dc @ C2, Bp2 @ Cc], [-Bc @ C2, Ac]])
    return spectral_radius(A)


def allocator_loop_radius(sc) -> float:
    """Spectral radius of the allocator closed with its null-space map (``u = u0 + N v``, the
    proxy of ``u`` fed back, eq. 3.20 in discrete time); 0 for ``none`` and for kinds this
    check does not know (their own design code must check them)."""
    if sc.allocator not in (AllocatorKind.SMB, AllocatorKind.PB):
        return 0.0
    model = build_plant(sc)
    null = build_null_map(sc, model)
    # the concrete SmbAllocator / ProxyAllocator's matrices, not the per-sample Protocol
    alloc: Any = build_allocator(sc, model, null, check=False)[0]
    if sc.allocator == AllocatorKind.SMB:
        # w[k+1] = w - (g1, g2) . B_perp w, B_perp = [1, -1]/sqrt(2) (static null space)
        return abs(1.0 - (alloc._g1 - alloc._g2) / math.sqrt(2.0))
    n = alloc._n
    A, B = alloc._M[:n, :n], alloc._M[:n, n:]
    Acl = np.block([[A, B[:, 2:4] @ null.C], [null.B @ alloc._Cv[None, :], null.A]])
    return spectral_radius(Acl)


#: (part, repr) of the scenarios a design check passed (most recent last): an entry point checks,
#: then builds, and the build's own check is free
_PASSED: Dict[Tuple[str, str], None] = {}
_PASSED_MAX = 128


def _once(part: str, sc, check) -> None:
    key = (part, repr(sc))
    if key in _PASSED:
        return
    check(sc)
    _PASSED[key] = None
    while len(_PASSED) > _PASSED_MAX:
        del _PASSED[next(iter(_PASSED))]


def check_design(sc) -> None:
    """Refuse an unstable nominal loop or allocator loop at the scenario's rate (the continuous
    θ(s) check of :func:`~.allocator_design.design_pb` runs inside the allocator build). The
    factories run each half where they build (:func:`check_controller_design` in
    ``build_controller``, :func:`check_allocator_design` in ``build_allocator``), so library
    callers are checked too; a scenario that passed once is not checked again."""
    check_sampling(sc)
    check_controller_design(sc)
    check_allocator_design(sc)


def check_controller_design(sc) -> None:
    """Refuse a PID (``controller:``) that makes the nominal loop unstable at the rate."""
    _once('controller', sc, _check_controller)


def check_allocator_design(sc) -> None:
    """Refuse an allocator loop (SMB, PB) that is unstable at the rate; reads nothing of
    ``controller:`` (the agnostic optimal allocator must not)."""
    _once('allocator', sc, _check_allocator)


def _check_controller(sc) -> None:
    r = controller_loop_radius(sc)
    if not r < 1.0:
        raise ConfigError(
            f'controller: the PID (kp {sc.controller.kp:.3g}, ki {sc.controller.ki:.3g}, kd '
            f'{sc.controller.kd:.3g}, tf {sc.controller.tf:.3g}) makes the nominal loop unstable '
            f'at rate_hz {sc.rate_hz:g} Hz (closed-loop spectral radius {r:.6f}, allowed < 1); '
            'use gains designed for this rate (config/scenarios/cia402_1khz.yaml, '
            'cia402_2khz.yaml) or a higher rate')


def _check_allocator(sc) -> None:
    r = allocator_loop_radius(sc)
    if not r < 1.0 + RADIUS_TOL:
        raise ConfigError(
            f'allocator.{sc.allocator}: the allocator loop is unstable at rate_hz '
            f'{sc.rate_hz:g} Hz (closed-loop spectral radius {r:.9f}, allowed <= 1); '
            + ('lower allocator.smb.kz' if sc.allocator == AllocatorKind.SMB
               else 'lower allocator.pb.k_al (null = automatic) or raise rate_hz'))
