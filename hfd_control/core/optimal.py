"""Causal energy-optimal allocator: LQ preview through the exact null space (thesis Ch. 5 view).

The forces are ``u = u0 + N(z) v`` with ``N`` the exact discrete null space of the sampled plant
(:func:`~hfd_control.core.nullspace.dynamic_null_space`), so the table moves exactly as with
``u = u0`` whatever ``v`` is, and ``u0`` does not depend on ``v``. The heat
``J = Σ_k uᵀ R u`` (eq. 3.31) is then a linear-quadratic problem in ``v`` with ``u0`` an exogenous
signal (thesis Ch. 5: LQ control with a disturbance model is OCS allocation). With ``x_n`` the
state of ``N`` (``u − u0 = C_n x_n``, ``x_n⁺ = A_n x_n + B_n v``) and a small penalty
``ε v²`` the optimum is

.. math:: v[k] = -K x_n[k] - G^{-1} B_n^T \\hat b[k+1], \\qquad
          b[k] = \\sum_{j \\ge 0} (A_c^T)^j C_n^T R\\, u_0[k+j],

``K, G`` from the DARE of ``(A_n, B_n, C_nᵀRC_n, ε)``, ``A_c = A_n − B_n K``. With ``b`` from
the true future of ``u0`` it reaches the non-causal floor ``P_opt`` (checked in the tests); the
causal allocator uses the conditional mean ``b̂`` (certainty equivalence), so everything reduces
to forecasting ``u0`` over the decay time of ``A_c`` (the spectral-factor roots, ~5 ms here).

``u0``'s future is the nominal closed loop's response (plant model + the nominal controller, both
known) to the previewed reference and to the future table disturbance ``d``. ``d`` is measured
one sample late from the plant state (``d[k−1] = b_d⁺ (x[k] − A x[k−1] − B u[k−1])``, exact for
the ZOH plant) and forecast by a Kalman predictor whose structure is **identified from the
data** (:func:`identify_disturbance`): a DC level, the harmonics that stand out of a sliding
spectrum of the measured ``d`` (any frequency below 0.4 f_s), and a first-order coloured residual
whose pole and innovation come from the same window. Nothing of the scenario's disturbance is
read. Closed-form sums: ``b̂[k] = S ξ̂[k] + c[k]`` with ``S = CᵀRC_e + A_cᵀ S A_e`` (a Stein
equation) for the exogenous state ``ξ = [plant, controller, disturbance model]`` and ``c`` the
reference preview ``c[k] = A_cᵀ c[k+1] + W r[k]``, computed once for the planned trajectory
(``plan: scenario``, or the plan of ``/hfd/plan`` given by :meth:`OptimalAllocator.set_plan`,
``plan: topic``). Without a plan (``plan: hold``) the allocator takes ``r[k]`` with each sample
and previews its extrapolation (:func:`hold_preview`): ``c[k+1] = P r[k]``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Optional, Sequence, Tuple

import numpy as np
import scipy.linalg as sla
from scipy import signal

from .choices import AllocatorKind, ForecastKind, PlanSource
from .nominal_loop import NominalLoop
from .controller_id import ROW, ArxEstimator, ArxLayout, arx_loop, check_order, hold_theta, stable
from .errors import ConfigError, DesignError
from .lti import DiscreteStateSpace


#: [s] the longest a lock-step sample waits for a controller fit's worker
FIT_WAIT_S = 30.0
#: What :meth:`OptimalAllocator._joined` returns for a free-running job not done yet (a job's
#: own result may be None).
NOT_READY = object()


class FitMode:
    """Where the agnostic allocator's controller fits compute
    (:meth:`OptimalAllocator.set_fit_mode`)."""

    INLINE, LOCKSTEP, FREE = 'inline', 'lockstep', 'free'
    ALL = (INLINE, LOCKSTEP, FREE)

    @classmethod
    def check(cls, value, where: str) -> str:
        if value not in cls.ALL:
            raise ConfigError(f'{where} must be one of {", ".join(cls.ALL)}, got {value!r}')
        return value


class _Fit(NamedTuple):
    """A controller fit's outcome: how many least-squares fits it made and, if it switches,
    the new design (``E`` the per-sample exogenous rows with the new preview; ``plan: hold``:
    the new preview map ``P`` of :func:`hold_preview`)."""

    fits: int
    theta: Optional[np.ndarray] = None
    loop: Optional['NominalLoop'] = None
    S_cl: Optional[np.ndarray] = None
    E: Optional[np.ndarray] = None
    dmodel: object = None
    maps: Optional[tuple] = None


class _Done:
    """A fit computed at once, with the interface of a finished future."""

    def __init__(self, value):
        self._value = value

    def done(self) -> bool:
        return True

    def result(self, timeout=None):
        return self._value


#: samples of vanished measured force (|d| < min_force_N) after which the agnostic allocator
#: takes the cut as ended (the tool left the part) and forgets its cut model
CUT_EXIT_SAMPLES = 3


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OptimalDesign:
    """Design knobs of the optimal allocator; none of them describes a disturbance.

    Defaults are chosen from the model (the LQ penalty relative to the heat weights, windows in
    periods of the identified content), documented in the scenario file, and the same for every
    cut and rate.
    """

    epsilon: float = 1e-4          # LQ penalty on v² relative to (r1 + r2) [-]
    window_s: float = 0.4          # identification window of the measured d [s]
    reidentify_s: float = 0.05     # time between two identifications [s]
    max_harmonics: int = 8         # harmonics kept per identification
    peak_ratio: float = 30.0       # a harmonic stands this far above the local spectrum [-]
    max_frequency_hz: float = 500.0  # upper end of the harmonic search (also <= 0.4 f_s) [Hz]
    dc_drift: float = 1e-3         # DC random-walk variance per sample, relative to the residual
    harmonic_drift_hz: float = 0.5  # bandwidth allowed to each harmonic's amplitude/phase [Hz]
    u0_tolerance_N: float = 1e-3   # [N] |u0 received − u0 of the model| counted as a mismatch
    min_force_N: float = 1e-3      # [N] a window whose |d| stays below this is not identified
    #: how u0's future is forecast: ``agnostic`` (the controller identified from the data,
    #: :mod:`.controller_id`) or ``model`` (the scenario's Table 3.1 controller)
    forecast: str = ForecastKind.AGNOSTIC.value
    controller_order: int = 3      # ARX order of the identified controller [samples]
    controller_memory_s: float = 1.0   # forgetting time of the controller identification [s]
    controller_reidentify_s: float = 0.05  # time between two controller identifications [s]
    #: a controller fit started at sample k takes effect at k + round(this / dt) (at least
    #: k + 1): the time a worker thread has to compute it off the sample path [s] (the
    #: CiA 402 presets: 5 ms, docs/optimal_allocator_agnostic.md)
    controller_fit_delay_s: float = 0.002
    #: a disturbance identification started at sample k takes effect at k + round(this / dt);
    #: 0 = within sample k itself, as the offline loop always did. A free-running allocator
    #: (hardware) computes every identification on the worker thread and applies it at
    #: k + max(1, that) at the earliest (later when not done by then: ``late_identifications``)
    reidentify_delay_s: float = 0.0
    #: where the planned move comes from: ``scenario`` (the scenario's ``trajectory:``),
    #: ``topic`` (the whole plan given once, :meth:`OptimalAllocator.set_plan`: /hfd/plan) or
    #: ``hold`` (no plan: ``r[k]`` with each sample, extrapolated by ``hold_order``)
    plan: str = PlanSource.SCENARIO.value
    #: ``plan: hold``: the future reference as ``r[k]`` held (0), at constant velocity (1,
    #: a_d = 0 ahead) or at constant acceleration (2) [-] (:func:`hold_preview`)
    hold_order: int = 2

    def __post_init__(self):
        def positive(name, lo=0.0):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > lo):
                raise ConfigError(f'allocator.optimal.{name} must be a finite number > {lo}, '
                                  f'got {v!r}')
        object.__setattr__(self, 'forecast',
                           ForecastKind.check(self.forecast, 'allocator.optimal.forecast'))
        check_order(self.controller_order)
        object.__setattr__(self, 'plan', PlanSource.check(self.plan, 'allocator.optimal.plan'))
        if not (isinstance(self.hold_order, int) and 0 <= self.hold_order <= 2):
            raise ConfigError('allocator.optimal.hold_order must be 0 (held), 1 (constant '
                              f'velocity) or 2 (constant acceleration), got {self.hold_order!r}')
        for name in ('epsilon', 'window_s', 'reidentify_s', 'max_frequency_hz', 'dc_drift',
                     'harmonic_drift_hz', 'u0_tolerance_N', 'min_force_N',
                     'controller_memory_s', 'controller_reidentify_s',
                     'controller_fit_delay_s'):
            positive(name)
        positive('peak_ratio', 1.0)
        if not (np.isfinite(self.reidentify_delay_s)
                and 0.0 <= self.reidentify_delay_s < self.reidentify_s):
            raise ConfigError('allocator.optimal.reidentify_delay_s must be >= 0 and < '
                              f'reidentify_s ({self.reidentify_s!r}), got '
                              f'{self.reidentify_delay_s!r}')
        if not (isinstance(self.max_harmonics, int) and 0 <= self.max_harmonics <= 32):
            raise ConfigError('allocator.optimal.max_harmonics must be an integer in 0..32, '
                              f'got {self.max_harmonics!r}')
        if self.reidentify_s > self.window_s:
            raise ConfigError('allocator.optimal.reidentify_s must be <= window_s, got '
                              f'{self.reidentify_s!r} > {self.window_s!r}')


# ---------------------------------------------------------------------------------------------
# disturbance model, identified from the measured d
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DisturbanceModel:
    """``d = C x``, ``x⁺ = A x + w``: DC level, harmonics at ``frequencies``, AR(1) residual."""

    frequencies: Tuple[float, ...]   # [Hz]
    pole: float                      # AR(1) pole of the residual (per sample)
    A: np.ndarray
    C: np.ndarray
    L: np.ndarray                    # steady-state Kalman gain (filter form)

    @property
    def n(self) -> int:
        return self.A.shape[0]


def disturbance_model(frequencies: Sequence[float], pole: float, residual_var: float,
                      amplitudes: Sequence[float], dt: float, design: OptimalDesign
                      ) -> DisturbanceModel:
    """The Kalman predictor for ``d`` with the given structure (all variances per sample)."""
    nh = len(frequencies)
    n = 2 + 2 * nh
    A = np.zeros((n, n))
    C = np.zeros(n)
    A[0, 0] = 1.0                 # DC random walk
    C[0] = 1.0
    # variances relative to the residual's (the Kalman gain depends only on their ratios)
    Q = np.zeros(n)
    Q[0] = design.dc_drift
    for i, (f, a) in enumerate(zip(frequencies, amplitudes)):
        w = 2 * np.pi * f * dt
        c, s = np.cos(w), np.sin(w)
        j = 1 + 2 * i
        A[j:j + 2, j:j + 2] = [[c, -s], [s, c]]
        C[j] = 1.0
        Q[j:j + 2] = a ** 2 / max(residual_var, 1e-300) * 2 * np.pi * design.harmonic_drift_hz * dt
    A[-1, -1] = pole
    C[-1] = 1.0
    Q[-1] = max(1.0 - pole ** 2, 1e-9)        # AR(1) innovation of a unit-variance residual
    r_meas = 1e-6
    P = dare_doubling(A.T, C[:, None], np.diag(np.maximum(Q, 1e-15)), np.array([[r_meas]]))
    L = P @ C / (C @ P @ C + r_meas)
    return DisturbanceModel(tuple(float(f) for f in frequencies), float(pole), A, C, L)


def dare_doubling(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                  tol: float = 1e-12, max_iter: int = 60) -> np.ndarray:
    """Stabilising solution ``X`` of ``X = AᵀXA − AᵀXB (R + BᵀXB)⁻¹ BᵀXA + Q`` by the
    structure-preserving doubling algorithm (Chu, Fan, Lin 2005): ``A_{j+1} = A_j W⁻¹ A_j``,
    ``G_{j+1} = G_j + A_j W⁻¹ G_j A_jᵀ``, ``H_{j+1} = H_j + A_jᵀ H_j W⁻¹ A_j``,
    ``W = I + G_j H_j``, from ``G_0 = B R⁻¹ Bᵀ``, ``H_0 = Q``; ``H_j → X`` quadratically.
    A few small products instead of scipy's ordered Schur form (~8 ms here), so the allocator
    can re-design its Kalman predictor while it runs. Checked against
    :func:`scipy.linalg.solve_discrete_are` in the tests."""
    n = A.shape[0]
    Ak, G, H = A.copy(), B @ np.linalg.solve(R, B.T), Q.copy()
    eye = np.eye(n)
    for _ in range(max_iter):
        W = eye + G @ H
        WiA = np.linalg.solve(W, Ak)
        WiG = np.linalg.solve(W, G)
        H_new = H + Ak.T @ H @ WiA
        G = G + Ak @ WiG @ Ak.T
        Ak = Ak @ WiA
        if np.max(np.abs(H_new - H)) <= tol * np.max(np.abs(H_new)):
            return H_new
        H = H_new
    return sla.solve_discrete_are(A, B, Q, R)     # slow but robust (ordered Schur form)


class Identified(NamedTuple):
    """What :func:`identify_disturbance` finds in a window of the measured ``d``."""

    frequencies: Tuple[float, ...]   # [Hz] harmonics, ascending
    amplitudes: Tuple[float, ...]    # [N]
    pole: float                      # AR(1) pole of the residual (per sample)
    variance: float                  # [N²] of the residual
    #: model state at the window's last sample (DC, harmonics, residual), in the layout of
    #: :func:`disturbance_model`
    state: np.ndarray


def identify_disturbance(d: np.ndarray, dt: float, design: OptimalDesign) -> Identified:
    """Harmonics, residual AR(1) pole and variance of a window ``d`` [N] of the measured
    disturbance, and the model state at its end.

    A harmonic is a local maximum of the Hann-windowed periodogram that stands ``peak_ratio``
    above the median of its neighbourhood (±8 % in frequency, at least ±12 bins), refined by
    parabolic interpolation of the log spectrum; the DC level and the harmonics are then fitted
    by least squares, and the residual's lag-1 autocorrelation is its AR(1) pole.
    """
    n = len(d)
    t = np.arange(n) * dt
    x = d - d.mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(n))) ** 2
    freqs = np.fft.rfftfreq(n, dt)
    df = freqs[1]
    f_max = min(design.max_frequency_hz, 0.4 / dt)
    peaks = []
    if design.max_harmonics > 0 and spec.size > 8:
        logs = np.log(spec + 1e-300)
        top = min(len(spec) - 1, int(f_max / df) + 1)
        for i in range(2, top):
            if not (spec[i] > spec[i - 1] and spec[i] >= spec[i + 1]):
                continue
            half = max(12, int(0.08 * freqs[i] / df))
            floor = np.median(spec[max(1, i - half):min(len(spec), i + half + 1)])
            if spec[i] < design.peak_ratio * floor:
                continue
            a, b, c = logs[i - 1], logs[i], logs[i + 1]
            den = a - 2 * b + c
            off = 0.5 * (a - c) / den if den < 0 else 0.0
            peaks.append((spec[i], (i + off) * df))
    peaks.sort(reverse=True)
    freqs_h = tuple(sorted(float(f) for _, f in peaks[:design.max_harmonics]))
    cols = [np.ones(n)]
    for f in freqs_h:
        cols += [np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)]
    M = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(M, d, rcond=None)
    res = d - M @ coef
    state = np.zeros(2 + 2 * len(freqs_h))
    state[0] = coef[0]
    amps = []
    for i, f in enumerate(freqs_h):
        ph = complex(coef[1 + 2 * i], -coef[2 + 2 * i]) * np.exp(2j * np.pi * f * t[-1])
        state[1 + 2 * i:3 + 2 * i] = ph.real, ph.imag
        amps.append(float(abs(ph)))
    state[-1] = res[-1]
    # a residual below 1e-6 of the signal's power (or below 1 mN) is numerically nothing
    var = max(float(np.mean(res ** 2)), 1e-6 * float(np.mean(d ** 2)), design.min_force_N ** 2)
    den = float(res[:-1] @ res[:-1])
    pole = float(np.clip(res[1:] @ res[:-1] / den, 0.0, 0.9999)) if den > 0 else 0.0
    return Identified(freqs_h, tuple(amps), pole, var, state)


# ---------------------------------------------------------------------------------------------
# LQ on the null-space state and its preview sums (shared with causal_limit.py)
# ---------------------------------------------------------------------------------------------
def null_space_lq(null: DiscreteStateSpace, R: np.ndarray, epsilon: float
                  ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(K, A_c, g)`` of the LQ problem ``min Σ uᵀRu + ε v²`` on ``x_n⁺ = A_n x_n + B_n v``,
    ``u − u0 = C_n x_n``, with ``ε = epsilon (r1 + r2)``: ``K = G⁻¹B_nᵀPA_n``,
    ``A_c = A_n − B_n K``, ``g = G⁻¹B_n`` (``G = ε + B_nᵀPB_n``, ``P`` from the DARE)."""
    A, B, C = null.A, null.B, null.C
    Rv = epsilon * float(R[0, 0] + R[1, 1])
    Q = C.T @ R @ C
    P = sla.solve_discrete_are(A, B, Q, np.array([[Rv]]))
    G = float((Rv + B.T @ P @ B)[0, 0])
    K = (B.T @ P @ A / G)[0]
    Ac = A - np.outer(B[:, 0], K)
    if np.max(np.abs(np.linalg.eigvals(Ac))) >= 1.0:
        raise DesignError('optimal allocator: the LQ loop on the null space is not stable')
    return K, Ac, B[:, 0] / G                      # g = G⁻¹ B_nᵀ


def stein(Ac: np.ndarray, A_e: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """``S`` with ``S = Q + A_cᵀ S A_e`` (``Q``: n_n × n_e)."""
    nn, ne = Q.shape
    M = np.eye(nn * ne) - np.kron(A_e.T, Ac.T)
    return np.linalg.solve(M, Q.reshape(-1, order='F')).reshape(nn, ne, order='F')


def stein_doubling(Ac: np.ndarray, A_e: np.ndarray, Q: np.ndarray, steps: int = 18
                   ) -> np.ndarray:
    """``S = Σ_j (A_cᵀ)^j Q A_e^j`` by doubling (``S ← S + (A_cᵀ)^m S A_e^m``, ``m = 2^i``):
    2·``steps`` small products instead of the Kronecker solve of :func:`stein` (n_n n_e
    unknowns), for an allocator that re-designs while it runs; converges while
    ``ρ(A_c) ρ(A_e) < 1`` (here ``ρ(A_c)^(2^18)`` is 0 to double precision)."""
    S = Q.copy()
    P, E = Ac.T.copy(), A_e.copy()
    for _ in range(steps):
        dS = P @ S @ E
        S = S + dS
        if np.max(np.abs(dS)) <= 1e-17 * np.max(np.abs(S)):
            break
        P = P @ P
        E = E @ E
    return S


def backward_preview(Ac: np.ndarray, r: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``c[k] = A_cᵀ c[k+1] + W r[k]`` backwards over the plan; after it, the rest value
    (``r`` held at ``r[-1]``); ``n + 3`` rows."""
    n = len(r)
    Act = Ac.T
    nn = Act.shape[0]
    tail = np.linalg.solve(np.eye(nn) - Act, W @ r[-1])
    lam, V = np.linalg.eig(Act)                 # modes of the backward recursion
    y_end = np.linalg.solve(V, tail)
    f = np.linalg.solve(V, (r @ W.T).T)         # (nn, n)
    y = np.empty((nn, n), dtype=complex)
    for i in range(nn):
        # y[k] = λ y[k+1] + f[k], run backwards from y[n] = y_end
        out, _ = signal.lfilter([1.0], [1.0, -lam[i]], f[i, ::-1], zi=[lam[i] * y_end[i]])
        y[i] = out[::-1]
    c = np.empty((n + 3, nn))
    c[:n] = np.real(V @ y).T
    c[n:] = tail
    return c


def hold_preview(Ac: np.ndarray, W: np.ndarray, dt: float, order: int) -> np.ndarray:
    """``P`` with ``c[k+1] = P r[k]`` when the reference ahead is ``r[k]`` extrapolated
    (``plan: hold``): ``c[k+1] = Σ_j M^j W T_{j+1} r[k]``, ``M = A_cᵀ``, ``T_m`` the move of
    ``r = (y_d, v_d, a_d)`` over ``m`` samples: the identity (``order`` 0: held),
    ``y_d + m dt v_d`` with ``a_d = 0`` ahead (1: constant velocity), or the constant-
    acceleration move (2). Closed forms with ``G = (I − M)⁻¹``: ``Σ_j M^j = G``,
    ``Σ_j (j+1) M^j = G²``, ``Σ_j (j+1)² M^j = (I + M) G³``."""
    M = Ac.T
    eye = np.eye(M.shape[0])
    G = np.linalg.inv(eye - M)
    if order == 0:
        return G @ W
    G2 = G @ G
    P = np.zeros_like(W)
    P[:, 0] = G @ W[:, 0]
    P[:, 1] = G @ W[:, 1] + dt * (G2 @ W[:, 0])
    if order == 2:
        G3 = (eye + M) @ G2 @ G                  # Σ_j (j+1)² M^j
        P[:, 2] = G @ W[:, 2] + dt * (G2 @ W[:, 1]) + 0.5 * dt ** 2 * (G3 @ W[:, 0])
    return P


# ---------------------------------------------------------------------------------------------
# the allocator
# ---------------------------------------------------------------------------------------------
class OptimalAllocator:
    """Causal LQ-preview allocator (see the module docstring).

    ``output(z)`` gives ``v[k]`` from the state after sample ``k−1`` and the plant state
    ``z = (z1, z2, ż1, ż2)`` [m, m/s] of sample ``k`` (which reveals ``d[k−1]``);
    ``update(u0_1, u0_2, u1, u2, v_applied)`` then takes the rest of sample ``k``.
    ``reference`` is the planned ``(y_d, v_d, a_d)`` per sample, ``(n, 3)`` (the move is known
    before it starts, as the thesis' feedforward assumes); with ``design.plan`` topic it may be
    None until :meth:`set_plan`; with ``hold`` it is not used: ``output(z, r)`` takes ``r[k]``.
    """

    kind = AllocatorKind.OPTIMAL
    #: ``update`` needs the plant state ``z`` of the sample (the node subscribes to it)
    needs_state = True

    def __init__(self, null: DiscreteStateSpace, R: np.ndarray, loop: NominalLoop,
                 reference: np.ndarray, design: OptimalDesign = OptimalDesign(),
                 default_pole: Optional[float] = None, model_recovery: bool = False):
        self.design = design
        self.model_recovery = model_recovery
        self.dt = dt = null.dt
        self.loop = loop
        self._An, self._Bn = null.A, null.B[:, 0]
        self.K, self.Ac, self._g = null_space_lq(null, R, design.epsilon)
        self._CtR = null.C.T @ R                   # (n_n, 2)
        # Stein equation for the closed-loop part: S_cl = CᵀR C_e + A_cᵀ S_cl A_e
        self._S_cl = (stein if loop.register is None else stein_doubling)(
            self.Ac, loop.A, self._CtR @ loop.C)
        W = self._CtR @ loop.D_r + self.Ac.T @ self._S_cl @ loop.B_r      # (n_n, 3)
        #: plan hold: r[k] comes with each sample (output(z, r)); c[k+1] = P r[k]
        self.needs_reference = design.plan == PlanSource.HOLD
        self._P: Optional[np.ndarray] = None
        self._r = np.zeros(3)
        # no plan yet (topic) or none (hold): no rows (_n_ref 0)
        self._ref, self._n_ref = np.empty((0, 3)), 0
        self._E = np.empty((0, 3 + self.Ac.shape[0]))
        if self.needs_reference:
            self._P = hold_preview(self.Ac, W, dt, design.hold_order)
        elif reference is not None:
            self._set_reference(reference, W)
        # plant-side helpers
        self._bd_pinv = loop.b_d / float(loop.b_d @ loop.b_d)
        self._default_pole = (float(np.exp(-2 * np.pi * 16.0 * dt)) if default_pole is None
                              else default_pole)
        self._win = max(16, int(round(design.window_s / dt)))
        self._reid = max(1, int(round(design.reidentify_s / dt)))
        #: samples from an identification's start to the sample it takes effect (0: the same)
        self.identify_delay = int(round(design.reidentify_delay_s / dt))
        #: the identified controller (forecast agnostic): its ARX layout, else None
        self.layout: Optional[ArxLayout] = None
        self._loop0 = loop
        if loop.register is not None:
            self.layout = ArxLayout(design.controller_order)
            self._creid = max(1, int(round(design.controller_reidentify_s / dt)))
            self._cwin = self._creid + self.layout.n        # a batch and its lags
            self._forget_per_sample = float(np.exp(-dt / design.controller_memory_s))
            self._est = ArxEstimator(self.layout, 1.0)
            #: samples from a fit's start to the sample it takes effect (>= 1; 1 = the next)
            self.fit_delay = self._fit_delay = max(1, int(round(design.controller_fit_delay_s
                                                                / dt)))
            su_, se_, sr_ = self.layout.slices()
            #: register positions of u0[k], e[k], r[k] after the update of sample k
            self._row_idx = self._An.shape[0] + 4 + np.r_[
                su_.start:su_.start + 2, se_.start:se_.start + 4, sr_.start:sr_.start + 3]
            r = np.asarray(R, dtype=float)
            self._rw = np.sqrt(np.array([r[0, 0], r[1, 1]]))      # heat weight [1/√W ...]
        self.dmodel = None
        self.fit_mode = FitMode.INLINE
        self._pool = None
        self._pending = None
        self._id_pending = None
        self.reset()

    @classmethod
    def agnostic(cls, null: DiscreteStateSpace, R: np.ndarray, plant_model: DiscreteStateSpace,
                 reference: np.ndarray, design: OptimalDesign = OptimalDesign(),
                 model_recovery: bool = False) -> 'OptimalAllocator':
        """The allocator that knows the plant but not the nominal controller: it identifies the
        controller from the measured ``u0``, state and reference (:mod:`.controller_id`), and
        forecasts with the hold predictor ``u0[k] = u0[k−1]`` until the first fit."""
        loop = cls._hold_loop(plant_model, ArxLayout(design.controller_order))
        return cls(null, R, loop, reference, design, model_recovery=model_recovery)

    def _set_reference(self, reference, W: np.ndarray) -> None:
        """The plan ``reference`` ``(n, 3)`` and its preview ``c`` with ``W``."""
        self._c = backward_preview(self.Ac, np.asarray(reference, dtype=float), W)
        self._ref = np.asarray(reference, dtype=float)
        self._n_ref = n_ref = len(self._ref)
        # per-sample exogenous inputs of output(): [r[k], c[k+1]]; one row more after the plan
        ref_ext = np.vstack([self._ref, self._ref[-1:]])
        self._E = np.hstack([ref_ext[:n_ref + 1], self._c[1:n_ref + 2]])

    @property
    def needs_plan(self) -> bool:
        """``plan: topic`` and no plan given yet (:meth:`set_plan`)."""
        return self._n_ref == 0 and not self.needs_reference

    def set_plan(self, reference) -> None:
        """Take the whole planned move ``reference`` ``(n, 3)`` [m, m/s, m/s²] (``plan:
        topic``: from /hfd/plan) before sample 0: the same allocator as one built with it."""
        if self.needs_reference:
            raise ConfigError('the optimal allocator with allocator.optimal.plan hold takes no '
                              'plan (it reads r[k] of every sample); use plan topic')
        if self._k != 0:
            raise ConfigError(f'the optimal allocator takes its plan before sample 0, got it at '
                              f'sample {self._k}')
        ref = np.asarray(reference, dtype=float)
        if ref.ndim != 2 or ref.shape[1] != 3 or len(ref) < 1 or not np.all(np.isfinite(ref)):
            raise ConfigError('a plan must be finite (y_d, v_d, a_d) rows, shape (n >= 1, 3), '
                              f'got shape {ref.shape}')
        loop = self.loop
        self._set_reference(ref, self._CtR @ loop.D_r + self.Ac.T @ self._S_cl @ loop.B_r)

    @staticmethod
    def _hold_loop(plant_model: DiscreteStateSpace, layout: ArxLayout) -> NominalLoop:
        B = plant_model.B
        return arx_loop(plant_model.A, B[:, :2], B[:, 2], hold_theta(layout), layout)

    # -- design helpers -------------------------------------------------------------------
    def _set_model(self, model: DisturbanceModel, xd: Optional[np.ndarray] = None) -> None:
        """Switch to ``model`` with the disturbance state ``xd`` (default zero) and build the two
        per-sample maps: ``output`` ``[x̂_d'; v; d_meas] = M_o [X; z, r, c]`` and ``update``
        ``[X'; u0 residual] = M_u [X; u0, u, v̂, z, r]``."""
        self._install(self._maps(self.loop, model), model, xd)

    def _maps(self, loop: NominalLoop, model: DisturbanceModel) -> tuple:
        """The per-sample maps of ``loop`` with ``model`` (pure: reads only what the
        constructor fixed, so a worker thread may call it)."""
        nl, nn, nc, nd = loop.n, self._An.shape[0], loop.n - 4, model.n
        # exogenous ξ = [x_cl, x_d]: A_e = [[A_cl, B_d C_d], [0, A_d]]
        ne = nl + nd
        A_e = np.zeros((ne, ne))
        A_e[:nl, :nl] = loop.A
        A_e[:nl, nl:] = np.outer(loop.B_d, model.C)
        A_e[nl:, nl:] = model.A
        Q = np.zeros((nn, ne))
        Q[:, :nl] = self._CtR @ loop.C
        S = (stein if self.layout is None else stein_doubling)(self.Ac, A_e, Q)
        Br = np.vstack([loop.B_r, np.zeros((nd, 3))])
        # state X = [x_n, x_null, x_pid, x_d, x_prev, u_prev]
        sn, snull = slice(0, nn), slice(nn, nn + 4)
        sp = slice(snull.stop, snull.stop + nc)
        sd = slice(sp.stop, sp.stop + nd)
        sx, su = slice(sd.stop, sd.stop + 4), slice(sd.stop + 4, sd.stop + 6)
        nX = su.stop
        # output(z[k]): inputs [z, r[k], c[k+1]] -> [x̂_d[k|k−1]; v[k]; d[k−1]]
        iz, ir, ic = nX + np.arange(4), nX + 4 + np.arange(3), nX + 7 + np.arange(nn)
        Mo = np.zeros((nd + 2, nX + 7 + nn))
        # d[k−1] = b_d⁺ (z[k] − A_p x_prev − B_u u_prev)   (exact for the ZOH plant)
        Md = np.zeros(Mo.shape[1])
        Md[iz] = self._bd_pinv
        Md[sx] = -self._bd_pinv @ loop.A_p
        Md[su] = -self._bd_pinv @ loop.B_u
        Mo[nd + 1] = Md
        # x̂_d[k|k−1] = A_d (I − L C_d) x̂_d[k−1|k−2] + A_d L d[k−1]
        Mxd = np.zeros((nd, Mo.shape[1]))
        Mxd[:, sd] = model.A @ (np.eye(nd) - np.outer(model.L, model.C))
        Mxd += np.outer(model.A @ model.L, Md)
        Mo[:nd] = Mxd
        # ξ[k] = [z − x_null, x_pid, x̂_d[k|k−1]];  b̂[k+1] = S (A_e ξ + B_r r[k]) + c[k+1]
        Mxi = np.zeros((ne, Mo.shape[1]))
        Mxi[:4, iz] = np.eye(4)
        Mxi[:4, snull] = -np.eye(4)
        Mxi[4:nl, sp] = np.eye(nc)
        Mxi[nl:] = Mxd
        Mb = S @ A_e @ Mxi
        Mb[:, ir] += S @ Br
        Mb[:, ic] += np.eye(nn)
        # v[k] = −K x_n[k] − G⁻¹B_nᵀ b̂[k+1]
        Mo[nd] = -self._g @ Mb
        Mo[nd, sn] -= self.K
        # update(k): inputs [u0, u, v̂, z, r[k]] -> [X(k+1); u0 residual]
        ju0, ju, jv = nX + np.arange(2), nX + 2 + np.arange(2), nX + 4
        jz, jr = nX + 5 + np.arange(4), nX + 9 + np.arange(3)
        Mu = np.zeros((nX + 2, nX + 12))
        Mu[sn, sn] = self._An                        # x_n[k+1] = A_n x_n + B_n v̂
        Mu[sn, jv] = self._Bn
        Mu[snull, snull] = loop.A_p                  # x_null[k+1] = A_p x_null + B_u (u − u0)
        Mu[snull, ju] = loop.B_u
        Mu[snull, ju0] = -loop.B_u
        xi_cl = np.zeros((nl, nX + 12))              # ξ_cl[k] = [z − x_null, x_pid]
        xi_cl[:4, jz] = np.eye(4)
        xi_cl[:4, snull] = -np.eye(4)
        xi_cl[4:, sp] = np.eye(nc)
        if loop.register is None:
            Mu[sp] = loop.A[4:] @ xi_cl              # the PID copy
            Mu[sp, jr[0]:jr[-1] + 1] += loop.B_r[4:]
        else:                                        # the register, from the measured u0
            A_x, B_x, E_u = loop.register
            Mu[sp] = A_x @ xi_cl
            Mu[sp, jr[0]:jr[-1] + 1] += B_x
            Mu[sp, ju0[0]:ju0[-1] + 1] += E_u
        Mu[sd, sd] = np.eye(nd)                      # x̂_d is output()'s
        Mu[sx, jz] = np.eye(4)
        Mu[su, ju] = np.eye(2)
        Mr = loop.C @ xi_cl                          # u0 residual = C ξ_cl + D_r r − u0
        Mr[:, jr[0]:jr[-1] + 1] += loop.D_r
        Mr[:, ju0] -= np.eye(2)
        Mu[nX:] = Mr
        return Mo, Mu, S, Br, sd, nX, nd

    def _install(self, maps: tuple, model: DisturbanceModel,
                 xd: Optional[np.ndarray] = None) -> None:
        """Put the maps of :meth:`_maps` in place; the states are kept, ``x̂_d`` := ``xd``."""
        Mo, Mu, S, Br, sd, nX, nd = maps
        xd = np.zeros(model.n) if xd is None else xd
        X = self._X if self.dmodel is not None else np.zeros(nX)
        newX = np.zeros(nX)
        if self.dmodel is not None:
            os_ = self._sd
            newX[:os_.start] = X[:os_.start]
            newX[sd.stop:] = X[os_.stop:]
        newX[sd] = xd
        self._X, self._sd, self._nX, self._nd = newX, sd, nX, nd
        self._Mo, self._Mu, self._S, self._Br = Mo, Mu, S, Br
        self._XO = np.zeros(Mo.shape[1])
        self._XU = np.zeros(Mu.shape[1])
        self.dmodel = model

    def _identify(self) -> None:
        """Identify the disturbance on the window measured up to ``d[k−1]`` (``output`` of
        sample k): at once (``identify_delay`` 0, not free-running: the new model is in place
        for this sample's update), else started here and applied at the output of sample
        ``k + identify_delay`` (:meth:`_join_identification`), computed at once (inline) or on
        the worker thread (lockstep, free), the same run either way."""
        d = np.roll(self._dbuf, -self._pos) if self._count >= self._win else \
            self._dbuf[:self._count]
        args = (d, self.dmodel, self._var, self.loop)
        delay = self.identify_delay
        if self.fit_mode == FitMode.FREE:
            delay = max(1, delay)
        elif delay == 0:
            self._apply_identification(self._identification(*args), 0, self.loop)
            return
        if self._id_pending is not None:
            return                                  # one identification in flight at a time
        if self._count < self._win:                 # a view of the buffer: the worker's own
            args = (d.copy(),) + args[1:]
        if self.fit_mode == FitMode.INLINE:
            job = _Done(self._identification(*args))
        else:
            job = self._pool.submit(self._identification, *args)
        self._id_pending = (self._k + delay, self._k, job, self.loop)

    def _identification(self, d: np.ndarray, old: Optional[DisturbanceModel], var: float,
                        loop: NominalLoop):
        """What the window ``d`` [N] says (pure: a worker thread may run it): None if nothing
        was measured yet, ``(found, None, None)`` if its structure is ``old``'s (variance
        ``var``), else ``(found, model, maps)`` with the per-sample maps of ``loop``."""
        active = np.flatnonzero(np.abs(d) >= self.design.min_force_N)
        if active.size == 0 or len(d) - active[0] < 32:
            return None                             # nothing measured yet (before the cut)
        d = d[active[0]:]                           # from where the signal starts
        found = identify_disturbance(d, self.dt, self.design)
        if old is not None and len(found.frequencies) == len(old.frequencies) and \
                all(abs(x - y) < self.design.harmonic_drift_hz for x, y in
                    zip(found.frequencies, old.frequencies)) and \
                abs(found.pole - old.pole) < 0.02 * (1 - old.pole) + 1e-3 and \
                abs(found.variance / var - 1) < 0.5:
            return found, None, None                # same structure: keep the design
        model = disturbance_model(found.frequencies, found.pole, found.variance,
                                  found.amplitudes, self.dt, self.design)
        return found, model, self._maps(loop, model)

    def _apply_identification(self, result, lag: int, loop: NominalLoop) -> None:
        """Put an identification's ``result`` (:meth:`_identification`) in place ``lag``
        samples after the output that started it (0: that output), its maps made for ``loop``.
        The model's state is the window's fit one sample on, the prior ``x̂_d[k|k−1]``, run
        through the new model's predictor with the ``lag − 1`` forces measured since."""
        if result is None:
            return
        found, model, maps = result
        self.identifications += 1
        if model is None:
            return
        self._var = found.variance
        if loop is not self.loop:                   # a controller fit switched meanwhile
            maps = self._maps(self.loop, model)
        xd = model.A @ found.state
        if lag > 1:
            gain = model.A @ model.L
            A_f = model.A - np.outer(gain, model.C)
            buf, win = self._dbuf, self._win
            for j in range(self._pos - lag + 1, self._pos):
                xd = A_f @ xd + gain * buf[j % win]
        self._install(maps, model, xd)
        self.redesigns += 1
        self._held[self._freq_key] = self._held.get(self._freq_key, 0) + self._k - self._since
        self._freq_key, self._since = tuple(round(f, 1) for f in found.frequencies), self._k

    def _joined(self, job, late_counter: str, what: str):
        """The result of a worker job whose sample has come, or :data:`NOT_READY`:
        free-running, a job not done yet counts one sample late on ``late_counter`` (the caller
        keeps its current model and tries the next sample); lock-step and inline wait for it,
        bounded by :data:`FIT_WAIT_S`."""
        if self.fit_mode == FitMode.FREE and not job.done():
            setattr(self, late_counter, getattr(self, late_counter) + 1)
            return NOT_READY
        try:
            return job.result(timeout=FIT_WAIT_S)
        except TimeoutError:
            raise DesignError(f'optimal allocator: {what} did not finish within '
                              f'{FIT_WAIT_S:g} s') from None

    def _join_identification(self) -> None:
        """The pending identification's sample has come: apply it (lockstep: wait for the
        worker, bounded; free: if it is not ready, count it late and try the next sample)."""
        due, k0, job, loop = self._id_pending
        result = self._joined(job, 'late_identifications', f'the identification started at '
                                                           f'sample {k0}')
        if result is NOT_READY:
            return
        self._id_pending = None
        self._apply_identification(result, self._k - k0, loop)

    def _preview(self, loop: NominalLoop) -> None:
        """``loop`` and its reference preview ``c`` (the per-sample maps not rebuilt)."""
        self.loop = loop
        self._S_cl = stein_doubling(self.Ac, loop.A, self._CtR @ loop.C)
        W = self._CtR @ loop.D_r + self.Ac.T @ self._S_cl @ loop.B_r
        if self.needs_reference:
            self._P = hold_preview(self.Ac, W, self.dt, self.design.hold_order)
            return
        if self._n_ref == 0:
            return                              # plan topic: set_plan has not come yet
        n_ref = self._n_ref
        k0 = min(self._k, n_ref - 1)            # the preview of the samples still to come
        c = backward_preview(self.Ac, self._ref[k0:], W)
        self._E[k0:, 3:] = c[1:n_ref - k0 + 2]

    def _identify_controller(self, early: bool = False) -> bool:
        """Start a controller fit on the newest batch (:meth:`_fit`); it takes effect at the
        sample ``fit_delay`` on (:meth:`_join_fit`), computed at once (``fit_mode`` inline,
        offline) or on a worker thread (lockstep, free). False if there was nothing to fit."""
        new = self._c_new
        if self._c_count < self._cwin or new == 0:
            return False
        self._c_new = 0
        rows = np.roll(self._cbuf, -self._c_pos, axis=0)[-(new + self.layout.n):]
        due = self._k + self._fit_delay - 1          # update(k) ran: self._k is k + 1
        args = (rows, self._forget_per_sample ** new, self._theta, min(due, self._n_ref - 1),
                self.loop, self.dmodel)
        if self.fit_mode == FitMode.INLINE:
            job = _Done(self._fit(*args))
        else:
            job = self._pool.submit(self._fit, *args)
        self._pending = (due, job, early)
        return True

    def _fit(self, rows, forget, theta_cur, k0, loop_cur, dmodel) -> '_Fit':
        """Add the batch ``rows`` to the controller's least squares and, if the current fit
        misses u0 (heat-weighted, over the data so far) by more than ``u0_tolerance_N`` and
        the new one at least halves that error and its loop is stable, the whole new design:
        the loop, its Stein sum, the reference preview from ``k0`` and the per-sample maps
        (with ``dmodel``). Touches only the estimator (one fit in flight at a time), so it
        may run on a worker thread."""
        est = self._est
        est.forget = forget
        est.add(rows)
        if est.weight < 4 * self.layout.n_regressors:
            return _Fit(0)
        rw = self._rw
        cur = float(np.linalg.norm(rw * est.rms(theta_cur)))
        if cur <= self.design.u0_tolerance_N * float(np.linalg.norm(rw)):
            return _Fit(0)
        theta = est.fit()
        if float(np.linalg.norm(rw * est.rms(theta))) > 0.5 * cur:
            return _Fit(1)
        loop = arx_loop(loop_cur.A_p, loop_cur.B_u, loop_cur.b_d, theta, self.layout)
        if not stable(loop):
            return _Fit(1)
        S_cl = stein_doubling(self.Ac, loop.A, self._CtR @ loop.C)
        W = self._CtR @ loop.D_r + self.Ac.T @ S_cl @ loop.B_r
        if self.needs_reference:                # plan hold: E is the new P
            P = hold_preview(self.Ac, W, self.dt, self.design.hold_order)
            return _Fit(1, theta, loop, S_cl, P, dmodel, self._maps(loop, dmodel))
        c = backward_preview(self.Ac, self._ref[k0:], W)
        E = self._E.copy()
        E[k0:, 3:] = c[1:self._n_ref - k0 + 2]
        return _Fit(1, theta, loop, S_cl, E, dmodel, self._maps(loop, dmodel))

    def _join_fit(self) -> None:
        """The pending fit's sample has come: apply it (lockstep: wait for the worker, bounded;
        free: if it is not ready keep the current model, count a late fit, try next sample)."""
        due, job, early = self._pending
        fit = self._joined(job, 'late_fits', f'the controller fit started at sample '
                                             f'{due - self._fit_delay + 1}')
        if fit is NOT_READY:
            return
        self._pending = None
        self.controller_fits += fit.fits
        if fit.loop is None:
            if early:
                self._c_armed = False
            return
        self._theta = fit.theta
        self.loop, self._S_cl = fit.loop, fit.S_cl
        if self.needs_reference:
            self._P = fit.E
        else:
            self._E = fit.E
        maps = fit.maps if fit.dmodel is self.dmodel else self._maps(fit.loop, self.dmodel)
        self._install(maps, self.dmodel, self._X[self._sd].copy())
        self.controller_switches += 1
        self._c_armed = True

    def set_fit_mode(self, mode: str) -> None:
        """Where controller fits and disturbance identifications compute: ``inline`` (at
        once; offline), ``lockstep`` (a worker thread, joined ``fit_delay`` /
        ``identify_delay`` samples later, waiting for it; an identification with
        ``identify_delay`` 0 stays inline) or ``free`` (a worker; one not ready by then is
        counted in ``late_fits`` / ``late_identifications`` and applied at the first sample it
        is). Inline and lockstep give the same run bit for bit."""
        self._cancel_fit()
        self.fit_mode = FitMode.check(mode, 'optimal allocator fit mode')
        if mode != FitMode.INLINE and self._pool is None:
            # the worker started here, not by the first fit on the sample path
            from concurrent.futures import ThreadPoolExecutor
            self._pool = ThreadPoolExecutor(max_workers=1,
                                            thread_name_prefix='hfd-allocator-fit')
            self._pool.submit(int).result()

    def _cancel_fit(self) -> None:
        if getattr(self, '_pending', None) is not None:
            self._pending[1].result()               # let the worker finish; discard it
        self._pending = None
        if getattr(self, '_id_pending', None) is not None:
            self._id_pending[2].result()
        self._id_pending = None

    # -- per-sample interface ---------------------------------------------------------------
    @property
    def last_frequencies(self) -> Tuple[float, ...]:
        """The harmonics [Hz] of the disturbance model used for the most samples so far (the
        empty model only if no harmonic was ever found)."""
        held = dict(self._held)
        held[self._freq_key] = held.get(self._freq_key, 0) + self._k - self._since
        found = {f: n for f, n in held.items() if f}
        return max(found, key=found.get) if found else ()

    def output(self, z=None, r=None) -> float:
        """``v[k]`` from the state after sample ``k−1`` and the plant state ``z[k]``
        ``(z1, z2, ż1, ż2)`` [m, m/s] of this sample (it measures ``d[k−1]``); ``plan: hold``:
        and the reference ``r[k] = (y_d, v_d, a_d)`` [m, m/s, m/s²] of this sample."""
        if z is None:
            raise ConfigError('the optimal allocator needs the plant state z of every sample '
                              '(/hfd/joint_states)')
        if self._n_ref == 0:
            if not self.needs_reference:
                raise ConfigError('the optimal allocator with allocator.optimal.plan topic has '
                                  'no plan yet (set_plan: the plan of /hfd/plan)')
            if r is None:
                raise ConfigError('the optimal allocator with allocator.optimal.plan hold needs '
                                  'the reference r[k] = (y_d, v_d, a_d) of every sample '
                                  '(/hfd/reference)')
        k = self._k
        if self._pending is not None and k >= self._pending[0]:
            self._join_fit()
        if self._id_pending is not None and k >= self._id_pending[0]:
            self._join_identification()
        nX, nd = self._nX, self._nd
        XO = self._XO
        XO[:nX] = self._X
        z1, z2, dz1, dz2 = z
        XO[nX:nX + 4] = (z1, z2, dz1, dz2)
        if self._n_ref == 0:                     # plan hold: [r[k], P r[k]]
            rk = self._r
            rk[0], rk[1], rk[2] = r
            XO[nX + 4:nX + 7] = rk
            np.dot(self._P, rk, out=XO[nX + 7:])  # c[k+1] = P r[k], in place
        else:
            XO[nX + 4:] = self._E[k if k < self._n_ref else self._n_ref]
        out = self._Mo @ XO
        self._X[self._sd] = out[:nd]
        self._v = float(out[nd])
        self._z = (z1, z2, dz1, dz2)
        if k > 0:
            d_meas = out[nd + 1]
            self._dbuf[self._pos] = d_meas
            self._pos = (self._pos + 1) % self._win
            self._count += 1
            if self.layout is not None:          # agnostic: the cut may stop and start again
                lo = self.design.min_force_N
                self._quiet = self._quiet + 1 if -lo < d_meas < lo else 0
                if self._quiet == CUT_EXIT_SAMPLES and self.dmodel.frequencies:
                    self._cut_exit()
            if self._count % self._reid == 0:
                self._identify()
        return self._v

    def _cut_exit(self) -> None:
        """The measured force has vanished (the tool left the part): forecast zero force and
        identify the next cut afresh, as at the first onset."""
        self._dbuf[:] = 0.0
        self._pos = 0
        self._count = 0
        self._var = 1.0
        self._id_pending = None                     # its window ended with the cut
        self._set_model(disturbance_model((), self._default_pole, 1.0, (), self.dt, self.design))
        self.cut_exits += 1

    def update(self, u0_1, u0_2, u1, u2, v_applied, z=None) -> None:
        """Advance with sample ``k`` (``z`` is the one :meth:`output` took; ignored here)."""
        k = self._k
        nX = self._nX
        XU = self._XU
        XU[:nX] = self._X
        # with model recovery the LQ state follows the allocator's own v, not the handler's v̂:
        # a low-pass correction v̂ − v is the handler's to plan and unwind over its horizon, and
        # the LQ would fight it (measured: 46.8 W at ±100 N without, 1.02 W with)
        XU[nX:nX + 5] = (u0_1, u0_2, u1, u2, self._v if self.model_recovery else v_applied)
        XU[nX + 5:nX + 9] = self._z
        XU[nX + 9:] = self._r if self._n_ref == 0 else \
            self._ref[k if k < self._n_ref else self._n_ref - 1]
        out = self._Mu @ XU
        self._X = out[:nX]
        r1, r2 = out[nX], out[nX + 1]
        tol = self.design.u0_tolerance_N
        if r1 > tol or r1 < -tol or r2 > tol or r2 < -tol:
            self.mismatches += 1
        self._k = k + 1
        if self.layout is not None:
            self._cbuf[self._c_pos] = self._X[self._row_idx]
            self._c_pos = (self._c_pos + 1) % self._cwin
            self._c_count += 1
            self._c_new += 1
            # every controller_reidentify_s, and at once when u0 leaves the model's
            # prediction for 3 samples in a row (a cut's onset excites new directions)
            self._c_miss = self._c_miss + 1 if (r1 > tol or r1 < -tol or r2 > tol or
                                                r2 < -tol) else 0
            if self._pending is not None:
                pass                                 # one fit in flight at a time
            elif self._c_new >= self._creid:
                self._identify_controller()
            elif self._c_miss >= 3 and self._c_new >= 3 and self._c_armed:
                # armed until an early batch finds nothing better: a model that misses by a
                # few mN does not re-identify every 3 samples
                if not self._identify_controller(early=True):
                    self._c_armed = False

    def reset(self) -> None:
        self._cancel_fit()
        self._k = 0
        if self.layout is not None and self.loop is not self._loop0:
            self._preview(self._loop0)              # back to the hold predictor
        self._dbuf = np.zeros(self._win)
        self._pos = 0
        self._count = 0
        self.dmodel = None
        self._var = 1.0
        self._set_model(disturbance_model((), self._default_pole, 1.0, (), self.dt, self.design))
        self.mismatches = 0
        self.identifications = 0
        self.redesigns = 0
        self._held: dict = {}                    # harmonics [Hz] -> samples they were used
        self._freq_key: Tuple[float, ...] = ()
        self._since = 0
        self.proxy = (0.0, 0.0)
        self._v = 0.0
        self._z = (0.0, 0.0, 0.0, 0.0)
        self.controller_fits = 0
        self.controller_switches = 0
        self.late_fits = 0
        self.late_identifications = 0
        self.cut_exits = 0
        self._quiet = 0
        if self.layout is not None:
            self._cbuf = np.zeros((self._cwin, ROW))
            self._c_pos = 0
            self._c_count = 0
            self._c_new = 0
            self._c_miss = 0
            self._c_armed = True
            self._theta = hold_theta(self.layout)
            self._est.reset()
