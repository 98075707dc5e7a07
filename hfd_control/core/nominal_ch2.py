"""Nominal controllers of thesis Ch. 2 (Fig. 2.6): RB or NEO feedforward, PID or state feedback.

``u0 = u_ff + u_fb``. The feedforward (:mod:`.feedforward`) gives ``u_ff`` and the reference
state ``z_r`` (eq. 2.22/2.29); the feedback is either the Table 3.1 PID on ``e = y_d − z2`` acting
on ``u2`` (eq. 3.38) or the state feedback of eq. (2.30) on the error of the extended state
(eq. 2.31), ``u_fb = K e``, ``e = [∫(z_r2 − z2), z_r1 − z1, z_r2 − z2, ż_r1 − ż1, ż_r2 − ż2]``,
with the integral a running sum (``e_i[k+1] = e_i[k] + dt e_z2[k]``, the loop of
:meth:`.feedback.ExtendedModel.discrete_poles`). ``step_z(y_d, v_d, a_d, z)`` takes the measured
state ``z = (z1, z2, ż1, ż2)`` [m, m/s].

The gains come from :func:`.feedback.cached_designs` (designed once per process) or are given.

**With an allocator on top** the null-space motion ``u − u0`` leaves ``z2`` alone but moves ``z1``,
``ż1``, which the state feedback sees: the feedback would fight the allocator (the PB run on the
machining cut diverged). With ``track_allocation`` the controller runs the ZOH plant model on
``Δu = u − u0`` (:meth:`Ch2Controller.applied`, told ``u[k]`` after each sample) and feeds back
``z − δz``, the state the plant would have without the allocation (exact on the model, since the
null space is the sampled plant's): the nominal forces are those of the run without allocator,
as with the PID on ``z2``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

import numpy as np

from .choices import (CONTROLLER_CHOICES, AllocatorKind, FeedbackKind, FeedforwardKind,
                      GainSet)
from .errors import ConfigError
from .feedback import cached_designs
from .feedforward import FeedforwardBlock, FeedforwardConfig, FeedforwardDesign
from .lti import DiscreteStateSpace
from .nominal import NominalController, PidGains
from .nominal_loop import ControllerStateSpace, NominalLoop, pid_on_z2
from .plant import MotorParams, PlantParams, TwoMassPlant

#: the key of each gain set in :func:`.feedback.cached_designs`
_DESIGN_KEYS: Dict[str, str] = {GainSet.FULL: 'full_state', GainSet.EE_DIRECT: 'ee_direct',
                                GainSet.EE_INDIRECT: 'ee_indirect'}


@dataclass(frozen=True)
class NominalSpec:
    """``controller.feedforward`` / ``k_ff`` / ``feedback`` / ``gains`` of a scenario."""

    feedforward: str = FeedforwardKind.RB.value    # a FeedforwardKind (core.choices)
    k_ff: float = 1000.0
    feedback: str = FeedbackKind.PID.value         # a FeedbackKind
    gains: str = GainSet.FULL.value                # a GainSet (feedback: state)
    K: Optional[Tuple[Tuple[float, ...], ...]] = None   # a given 2×5 K [N/(m s), N/m, N s/m]

    def __post_init__(self):
        # plain strings (the repr goes into bags); FeedforwardConfig checks k_ff too
        object.__setattr__(self, 'feedforward',
                           FeedforwardConfig(self.feedforward, self.k_ff).kind)
        object.__setattr__(self, 'feedback',
                           FeedbackKind.check(self.feedback, 'controller.feedback'))
        object.__setattr__(self, 'gains', GainSet.check(self.gains, 'controller.gains'))
        if self.K is not None:
            K = np.asarray(self.K, dtype=float)
            if K.shape != (2, 5) or not np.all(np.isfinite(K)):
                raise ConfigError('controller.K must be a 2x5 list of finite gains (eq. 2.32), '
                                  f'got {self.K!r}')

    @property
    def is_thesis_ch3(self) -> bool:
        """RB FF + PID: the Table 3.1 controller (:class:`.nominal.NominalController`)."""
        return self.feedforward == FeedforwardKind.RB and self.feedback == FeedbackKind.PID


class Ch2Controller:
    """``step_z(y_d, v_d, a_d, z) -> (u0_1, u0_2)`` [N]; ``step(..., z2)`` is not available
    (the state feedback needs the whole state)."""

    full_state = True          # the loop and the node call step_z with z = (z1, z2, ż1, ż2)

    def __init__(self, plant: PlantParams, motors: MotorParams, pid: PidGains,
                 spec: NominalSpec, dt: float, track_allocation: bool = False):
        self.spec, self.dt = spec, float(dt)
        self._neo = None
        if spec.feedforward == FeedforwardKind.NEO:
            design = FeedforwardDesign(plant, motors, FeedforwardConfig(spec.feedforward,
                                                                        spec.k_ff))
            self._neo = FeedforwardBlock(design, dt)
        self._m = (plant.m1, plant.b1, plant.m2, plant.b2)
        self.pid = None
        self.K: Any = None        # the 2×5 state-feedback gain; None with a PID feedback
        if spec.feedback == FeedbackKind.PID:
            num, den = pid.transfer_function()
            self.pid = DiscreteStateSpace.from_tf(num, den, dt, method='tustin')
        else:
            if spec.K is not None:
                self.K = np.asarray(spec.K, dtype=float)
            else:
                d = cached_designs(plant, motors, dt=dt)
                self.K = np.array(d.gains[_DESIGN_KEYS[spec.gains]])
        self._ei = 0.0
        self._e = np.zeros(5)
        self._u0 = (0.0, 0.0)
        # δz: ZOH model driven by u − u0 (only the state feedback sees z1)
        self.null_motion = TwoMassPlant(plant, dt) if (track_allocation and
                                                       self.K is not None) else None

    def step_z(self, y_d: float, v_d: float, a_d: float, z) -> Tuple[float, float]:
        if self._neo is None:
            m1, b1, m2, b2 = self._m
            f1, f2 = m1 * a_d + b1 * v_d, m2 * a_d + b2 * v_d
            zr1, vr1 = y_d, v_d
        else:
            f1, f2 = self._neo.step(v_d, a_d)
            zr = self._neo.z_ref
            zr1, vr1 = float(zr[0]), float(zr[2])
        if self.pid is not None:
            return f1, f2 + float(self.pid.step((y_d - z[1],))[0])
        if self.null_motion is not None:
            dz = self.null_motion.x
            z = (z[0] - dz[0], z[1] - dz[1], z[2] - dz[2], z[3] - dz[3])
        e = self._e
        e[0] = self._ei
        e[1] = zr1 - z[0]
        e[2] = y_d - z[1]
        e[3] = vr1 - z[2]
        e[4] = v_d - z[3]
        self._ei += self.dt * e[2]
        u = self.K @ e
        self._u0 = (f1 + float(u[0]), f2 + float(u[1]))
        return self._u0

    def state_space(self) -> ControllerStateSpace:
        """This controller as a linear map of ``(z, r)`` with its own state (the one
        :meth:`step_z` computes): ``q = [s_ff, q_fb]`` with the NEO feedforward's state
        (:meth:`.feedforward.FeedforwardBlock.state_space`; none for RB) and the feedback's
        (the Tustin PID's on ``e = y_d − z2``, or the running sum ``e_i[k+1] = e_i[k] + dt
        e_z2[k]`` of eq. 2.31 with ``u_fb = K e``, eq. 2.30). ``z`` is the state it feeds
        back (with ``track_allocation``: the measured state minus the null-space motion)."""
        m1, b1, m2, b2 = self._m
        if self._neo is None:                 # y_f = [u_ff (2), z_ref (4)] = C_f s + D_f r
            A_f, B_f, C_f = np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((6, 0))
            D_f = np.array([[0.0, b1, m1], [0.0, b2, m2], [1.0, 0.0, 0.0],
                            [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
        else:
            A_f, B_f, C_f, D_f = self._neo.state_space()
        if self.pid is not None:              # u0 = u_ff + [0; 1] PID(y_d − z2)
            return pid_on_z2(self.pid, A_f, B_f, C_f[:2], D_f[:2])
        ns = A_f.shape[0]
        e2 = np.array([0.0, 1.0, 0.0, 0.0])              # z2 in z
        y1 = np.array([1.0, 0.0, 0.0])                   # y_d in r
        K = np.asarray(self.K, dtype=float)
        K0, K1 = K[:, 0], K[:, 1:]
        # z_rv = (z_r1, y_d, ż_r1, v_d) = S_f y_f + S_r r: the references of e[1..4]
        S_f = np.zeros((4, 6))
        S_f[0, 2], S_f[2, 4] = 1.0, 1.0
        S_r = np.zeros((4, 3))
        S_r[1, 0], S_r[3, 1] = 1.0, 1.0
        A = np.zeros((ns + 1, ns + 1))
        A[:ns, :ns], A[ns, ns] = A_f, 1.0
        B_z = np.vstack([np.zeros((ns, 4)), -self.dt * e2[None, :]])
        B_r = np.vstack([B_f, self.dt * y1[None, :]])
        C = np.hstack([C_f[:2] + K1 @ S_f @ C_f, K0[:, None]])
        D_r = D_f[:2] + K1 @ (S_f @ D_f + S_r)
        return ControllerStateSpace(A, B_z, B_r, C, -K1, D_r)

    def nominal_loop(self, plant_model: DiscreteStateSpace) -> NominalLoop:
        """:meth:`state_space` closed with ``plant_model`` (:meth:`.NominalLoop.close`)."""
        return NominalLoop.close(plant_model, self.state_space())

    def applied(self, u1: float, u2: float) -> None:
        """The force ``u[k]`` [N] applied at the sample just stepped (after the allocator and the
        saturation handler): advances δz with ``u[k] − u0[k]``."""
        if self.null_motion is not None:
            self.null_motion.update(u1 - self._u0[0], u2 - self._u0[1], 0.0)

    def reset(self) -> None:
        if self._neo is not None:
            self._neo.reset()
        if self.pid is not None:
            self.pid.reset()
        self._ei = 0.0
        if self.null_motion is not None:
            self.null_motion.reset()


def build_nominal(sc):
    """The scenario's nominal controller: the Table 3.1 :class:`NominalController` for RB FF +
    PID (unchanged, bit for bit), a :class:`Ch2Controller` otherwise."""
    spec = getattr(sc, 'nominal', None) or NominalSpec()
    if spec.is_thesis_ch3:
        return NominalController(sc.plant, sc.controller, sc.dt)
    return Ch2Controller(sc.plant, sc.motors, sc.controller, spec, sc.dt,
                         track_allocation=sc.allocator != AllocatorKind.NONE)


def controller_choice(sc) -> str:
    """The ``--controller`` value that selects ``sc``'s nominal feedback ('' for a given K:
    the scenario file's own)."""
    n = sc.nominal
    if n.feedback == FeedbackKind.PID:
        return FeedbackKind.PID.value
    return '' if n.K is not None else n.gains


def with_controller(sc, choice: str):
    """``sc`` with the feedback ``choice``: 'pid' or a state-feedback gain set
    (``--controller``)."""
    import dataclasses
    if choice not in CONTROLLER_CHOICES:
        raise ConfigError(f'--controller must be one of {", ".join(CONTROLLER_CHOICES)}, '
                          f'got {choice!r}')
    spec = sc.nominal
    spec = dataclasses.replace(spec, feedback=FeedbackKind.PID.value) \
        if choice == FeedbackKind.PID else \
        dataclasses.replace(spec, feedback=FeedbackKind.STATE.value, gains=choice, K=None)
    return sc.replace(nominal=spec)
