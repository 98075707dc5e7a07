"""State feedback designs of thesis Ch. 2 (§2.4.2, §2.5.1): the full-state H∞ benchmark and the
energy-efficient EE direct and EE indirect gains.

Extended state (eq. 2.31) ``x = [∫z2, z1, z2, ż1, ż2]`` [m s, m, m, m/s, m/s], ``u_fb = −K x``
(eq. 2.30), K 2×5 (eq. 2.32). With ``d1,max = 0`` and ``d2,max = 400 N`` (§2.5.1):

* ``S_d = −z2/d̄2`` and ``S_u = u_fb/d̄2`` (eq. 2.35, 2.40), ``d2 = d2,max d̄2``.
* **Full state** (eq. 2.34): ``min_K ‖W_e S_d‖∞`` with ``W_e`` of eq. (2.47) on the model whose
  elements are low-passed by the 7th-order 1 kHz Butterworth of §2.5.1 (without it the gains grow
  without bound, §2.4.3), subject to closed-loop stability. The Butterworth states are not fed
  back (K acts on the five states of eq. 2.31 only), so this is a *structured* (static output
  feedback) H∞ problem: neither the Riccati solution of ``hinfsyn`` (full-order dynamic, or full
  state including the filter states) nor a convex LMI applies (it is a BMI). Like MATLAB's
  ``hinfstruct`` used by the thesis, we minimise the peak of ``|W_e S_d|`` locally over the ten
  gains (SLSQP on the epigraph over a dense frequency grid, with a spectral-abscissa constraint),
  from an LQR start, and check the peak against python-control's exact H∞ norm.
* **Matching Ŝ_d** (eq. 2.36-2.37): the zeros of ``z2/d2`` depend on ``K12, K14`` only and the
  closed-loop characteristic polynomial is affine in the second row ``K2`` for a fixed first row,
  so with ``K12, K14`` of the benchmark the free gains are ``K11, K13, K15`` and
  ``K2`` solves five linear equations (``K25`` is then the benchmark's, as in Table 2.3): S_d of
  the model equals Ŝ_d at every frequency.
* **EE direct** (eq. 2.41-2.43): the three free gains make ``S_u1 = β S_u2`` (eq. 2.39) at
  ``ω = 0`` (one real equation) and at ``ω = 120π`` (two), solved as nonlinear least squares.
* **EE indirect** (eq. 2.44, 2.49): the three free gains minimise ``‖W_ω diag(1, β) S_u‖∞``.
* Powers of eq. (2.50) for ``d2 = 200 + 200 sin(120πt)`` (eq. 2.48).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Dict, Optional

import numpy as np
from scipy import optimize, signal
from scipy.linalg import expm

from .errors import ConfigError, DesignError
from .plant import MotorParams, PlantParams
from .ratio import beta_causal

W60 = 120 * np.pi                     # [rad/s] the harmonic of eq. (2.48)


@dataclass(frozen=True)
class FeedbackSpec:
    """Design data of §2.5.1 (defaults as printed)."""

    d1_max: float = 0.0          # [N] (the rotary side's Coulomb friction is fed forward)
    d2_max: float = 400.0        # [N] cutting-force limit of the HFD
    we_order: int = 2            # n_w of eq. (2.47)
    we_m: float = 2.0            # M_w
    we_a: float = 5e-6           # A_w
    we_wb: float = 200 * np.pi   # [rad/s] ω_B
    lp_order: int = 7            # Butterworth on every element of G_m (§2.5.1)
    lp_hz: float = 1000.0        # [Hz]
    w_zeta: float = 8.2e-6       # ζ of eq. (2.49), ω_n = 120π
    d_dc: float = 200.0          # [N] DC part of d2 (eq. 2.48)
    d_amp: float = 200.0         # [N] 60 Hz amplitude of d2
    sigma_max: Optional[float] = None    # eq. (2.45) bound on the design loop above sigma_hz
    #                                     (None: stability only, as the thesis' simulations)
    sigma_hz: float = 100.0      # [Hz] ω_BW of eq. (2.45)

    def __post_init__(self):
        for name in ('d2_max', 'we_m', 'we_a', 'we_wb', 'lp_hz', 'w_zeta'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f'feedback.{name} must be > 0, got {v!r}')
        if self.d1_max != 0.0:
            raise ConfigError('feedback.d1_max must be 0 N (the designs of §2.5.1 match the '
                              f'scalar Ŝ_d(1,2) only), got {self.d1_max!r}')


def weight_we(spec: FeedbackSpec, s):
    """``W_e(s)`` of eq. (2.47)."""
    n = spec.we_order
    return ((s / spec.we_m ** (1 / n) + spec.we_wb) / (s + spec.we_wb * spec.we_a ** (1 / n))) ** n


def weight_womega(spec: FeedbackSpec, s):
    """``W_ω(s)`` of eq. (2.49): W_e times a resonance at 120π with ζ = 8.2e-6."""
    return weight_we(spec, s) * W60 ** 2 / (s ** 2 + 2 * spec.w_zeta * W60 * s + W60 ** 2)


class ExtendedModel:
    """The 5-state model of eq. (2.31) and the 19-state design loop with the Butterworth."""

    def __init__(self, plant: PlantParams, spec: FeedbackSpec):
        self.plant, self.spec = plant, spec
        Ap, Bp = plant.state_space()[:2]
        A = np.zeros((5, 5))
        A[0, 2] = 1.0
        A[1:, 1:] = Ap
        B = np.zeros((5, 2))
        B[1:, :] = Bp[:, :2]
        self.A, self.B = A, B
        self.Bd = B[:, 1].copy()                  # d2 enters like u2 (eq. 2.9)
        # Butterworth on both input channels (G_a = G_m · lowpass, elementwise)
        # normalised (1 rad/s) companion form, then time-scaled: coefficients stay O(1)
        z, p, k = signal.butter(spec.lp_order, 1.0, analog=True, output='zpk')
        Ab, Bb, Cb, _ = signal.zpk2ss(z, p, k)
        wc = 2 * np.pi * spec.lp_hz
        Ab, Bb, Cb = Ab * wc, Bb * wc, np.atleast_2d(Cb)
        nb = Ab.shape[0]
        self.nb = nb
        n = 5 + 2 * nb
        Ad = np.zeros((n, n))
        Ad[:5, :5] = A
        Ad[:5, 5:5 + nb] = np.outer(B[:, 0], Cb[0])
        Ad[:5, 5 + nb:] = np.outer(B[:, 1], Cb[0])
        Ad[5:5 + nb, 5:5 + nb] = Ab
        Ad[5 + nb:, 5 + nb:] = Ab
        self.A_lp = Ad
        self.Bu_lp = np.zeros((n, 2))
        self.Bu_lp[5:5 + nb, 0] = Bb[:, 0]
        self.Bu_lp[5 + nb:, 1] = Bb[:, 0]
        self.Bd_lp = self.Bu_lp[:, 1].copy()
        # eq. (2.45): input sensitivity of the design loop, L = K (sI − A)^-1 B · lowpass(s)
        self.w_sigma = _grid(spec.sigma_hz, 10 * spec.lp_hz, 300)
        _, hb = signal.freqs_zpk(*signal.butter(spec.lp_order, wc, analog=True, output='zpk'),
                                 self.w_sigma)
        self._Xs = np.linalg.solve(1j * self.w_sigma[:, None, None] * np.eye(5) - A,
                                   np.broadcast_to(B, (len(self.w_sigma), 5, 2))) * \
            hb[:, None, None]

    # closed loops ------------------------------------------------------------------------
    def closed_loop(self, K: np.ndarray, lowpass: bool = False):
        """``(A_cl, B_d, C_x)``: ``x' = A_cl x + B_d d2``, the five fed-back states ``C_x x``."""
        if not lowpass:
            return self.A - self.B @ K, self.Bd, np.eye(5)
        Cx = np.zeros((5, self.A_lp.shape[0]))
        Cx[:, :5] = np.eye(5)
        return self.A_lp - self.Bu_lp @ K @ Cx, self.Bd_lp, Cx

    def responses(self, K: np.ndarray, w: np.ndarray, lowpass: bool = False):
        """``(S_d, S_u)`` at ``w`` [rad/s] (``ω = 0`` allowed): ``S_d = −z2/d̄2``,
        ``S_u = u/d̄2`` (2 × len(w)) [m, N per unit d̄2]."""
        A, Bd, Cx = self.closed_loop(K, lowpass)
        s = 1j * np.asarray(w, dtype=float)
        # modal form: (sI − A)^-1 B = V diag(1/(s − λ)) V^-1 B (one eig instead of a solve per ω)
        lam, V = np.linalg.eig(A)
        if np.linalg.cond(V) < 1e10:
            x5 = (1.0 / (s[:, None] - lam[None, :]) * np.linalg.solve(V, Bd)) @ (Cx @ V).T
        else:
            n = A.shape[0]
            X = np.linalg.solve(s[:, None, None] * np.eye(n) - A,
                                np.broadcast_to(Bd, (len(s), n))[..., None])[..., 0]
            x5 = X @ Cx.T
        d2 = self.spec.d2_max
        return -d2 * x5[:, 2], -d2 * (x5 @ K.T).T

    def sigma_s(self, K: np.ndarray) -> np.ndarray:
        """σ̄ of the design loop's input sensitivity ``(I + L)^-1`` on :attr:`w_sigma`."""
        S = np.linalg.inv(np.eye(2) + K @ self._Xs)
        return np.linalg.svd(S, compute_uv=False)[:, 0]

    def poles(self, K: np.ndarray, lowpass: bool = False) -> np.ndarray:
        return np.linalg.eigvals(self.closed_loop(K, lowpass)[0])

    def charpoly(self, K: np.ndarray) -> np.ndarray:
        """Monic characteristic polynomial of the model loop ``det(sI − A + B K)``."""
        return np.real(np.poly(self.A - self.B @ K))

    def discrete_poles(self, K: np.ndarray, dt: float) -> np.ndarray:
        """Poles of the sampled loop: ZOH plant, ``∫z2`` as a running sum, ``u[k] = −K x[k]``."""
        Ap, Bp = self.A[1:, 1:], self.B[1:, :]
        F = expm(np.block([[Ap, Bp], [np.zeros((2, 6))]]) * dt)
        A = np.zeros((5, 5))
        A[0, 0], A[0, 2] = 1.0, dt
        A[1:, 1:] = F[:4, :4]
        B = np.zeros((5, 2))
        B[1:, :] = F[:4, 4:]
        return np.linalg.eigvals(A - B @ K)


# -- full-state H∞ benchmark ------------------------------------------------------------------

def _grid(lo_hz=0.1, hi_hz=5000.0, n=500):
    return 2 * np.pi * np.geomspace(lo_hz, hi_hz, n)


def lqr_start(model: ExtendedModel, motors: MotorParams, q: float = 1e12) -> np.ndarray:
    """A start for the H∞ search: LQR on eq. (2.31), ``Q = q diag(100 s⁻², 0, 1, 0, 0)``,
    ``R = diag(Km1⁻², Km2⁻²)`` (the heat weight)."""
    from scipy.linalg import solve_continuous_are
    Q = np.diag([1e2, 0.0, 1.0, 0.0, 0.0]) * q
    R = motors.R
    P = solve_continuous_are(model.A, model.B, Q, R)
    return np.linalg.solve(R, model.B.T @ P)


@dataclass
class HinfResult:
    K: np.ndarray
    norm: float              # ‖W_e S_d‖∞ on the design loop (grid peak) [m]
    norm_exact: Optional[float]
    iterations: int


def _abscissa(model, K, lowpass=True):
    return float(np.max(model.poles(K, lowpass).real))


def stability_constraints(model: ExtendedModel, K) -> np.ndarray:
    """The "stability constraints" of eq. (2.34)/(2.43)/(2.44), ``>= 0`` when met: design-loop
    poles left of −MIN_DECAY, and (``spec.sigma_max``) eq. (2.45), ``log σ_max − log σ̄(S(jω))``
    above ``sigma_hz``."""
    c = [-MIN_DECAY - _abscissa(model, K)]
    if model.spec.sigma_max is None:
        return np.array(c)
    return np.concatenate([c, np.log(model.spec.sigma_max) - np.log(model.sigma_s(K))])


MIN_DECAY = 1.0            # [rad/s] closed-loop poles of the design loop left of −MIN_DECAY
LQR_STARTS = (1e12,)      # q of the LQR starts (stabilising on the design loop)


def design_full_state(model: ExtendedModel, motors: MotorParams, passes: int = 1) -> HinfResult:
    """Structured H∞ minimisation of eq. (2.34) on the Butterworth-filtered model: SLSQP from
    each LQR start of :data:`LQR_STARTS`, restarted ``passes`` times from its own result (the
    step scale follows the gains; for Table 2.1 a second pass found nothing better within the
    constraints); the lowest peak wins."""
    best = None
    for q in LQR_STARTS:
        K = lqr_start(model, motors, q)
        if _abscissa(model, K) >= 0:
            continue
        good = None
        for _ in range(passes):
            r = _hinf_local(model, K)
            if not np.isfinite(r.norm):
                break
            good, K = r, r.K
        if good is not None and (best is None or good.norm < best.norm):
            best = good
    if best is None:
        raise DesignError('full-state H∞: no LQR start of LQR_STARTS led to gains within the '
                          'stability constraints (poles, eq. 2.45)')
    best.norm_exact = _exact_norm(model, best.K)
    return best


def _hinf_local(model: ExtendedModel, K0, maxiter: int = 200) -> HinfResult:
    spec = model.spec
    w = _grid(0.1, 5000.0, 300)
    we = np.abs(weight_we(spec, 1j * w))
    scale = np.abs(K0) + 1e-3 * np.abs(K0).max(axis=0, keepdims=True) + 1e-12

    def gains(th):
        return K0 + scale * th.reshape(2, 5)

    def peak_log(th):
        sd, _ = model.responses(gains(th), w, lowpass=True)
        return np.log(we * np.abs(sd) / spec.d2_max)

    ref = float(np.max(peak_log(np.zeros(10))))
    # epigraph: min t  s.t.  log|W_e S_d(ω_i)| − ref <= t, spectral abscissa <= −MIN_DECAY
    cons = [{'type': 'ineq', 'fun': lambda z: z[10] - (peak_log(z[:10]) - ref)},
            {'type': 'ineq', 'fun': lambda z: stability_constraints(model, gains(z[:10]))}]
    z0 = np.zeros(11)
    res = optimize.minimize(lambda z: z[10], z0, jac=lambda z: np.eye(11)[10],
                            constraints=cons, method='SLSQP',
                            options={'maxiter': maxiter, 'ftol': 1e-9})
    th = res.x[:10]
    if not np.all(np.isfinite(th)) or np.min(stability_constraints(model, gains(th))) < -1e-2:
        return HinfResult(K=K0, norm=float('inf'), norm_exact=None, iterations=res.nit)
    K = gains(th)
    norm = float(np.exp(np.max(peak_log(th)))) * spec.d2_max
    return HinfResult(K=K, norm=norm, norm_exact=None, iterations=res.nit)


def _exact_norm(model: ExtendedModel, K) -> Optional[float]:
    """‖W_e S_d‖∞ of the design loop by python-control (slycot ab13dd), None without slycot."""
    try:
        import control
        A, Bd, Cx = model.closed_loop(K, lowpass=True)
        sd = control.ss(A, Bd[:, None] * model.spec.d2_max, -Cx[2:3], 0)
        s = model.spec
        n = s.we_order
        num = np.poly1d([1 / s.we_m ** (1 / n), s.we_wb]) ** n
        den = np.poly1d([1.0, s.we_wb * s.we_a ** (1 / n)]) ** n
        sys = control.series(sd, control.ss(control.tf(num.coeffs, den.coeffs)))
        return float(control.norm(sys, p='inf'))
    except Exception:   # noqa: BLE001 - slycot missing or the norm did not converge
        return None


# -- Ŝ_d-preserving structure ---------------------------------------------------------------

class MatchedStructure:
    """Gains with the benchmark's ``S_d`` on the model: free ``K11, K13, K15``; ``K12, K14`` of
    K̂; ``K2`` from the five affine characteristic-polynomial equations."""

    FREE = (0, 2, 4)

    def __init__(self, model: ExtendedModel, K_hat: np.ndarray):
        self.model, self.K_hat = model, np.array(K_hat, float)
        self.target = model.charpoly(self.K_hat)[1:]
        self.scale = np.abs(self.K_hat[0, list(self.FREE)])
        self.scale2 = np.abs(self.K_hat[1]) + 1.0

    def gains(self, theta) -> np.ndarray:
        """K for free gains ``K1j = K̂1j (1 + θ)`` (j = 1, 3, 5)."""
        K = self.K_hat.copy()
        K[0, list(self.FREE)] = self.K_hat[0, list(self.FREE)] + self.scale * np.asarray(theta)
        K1 = K[0]
        m = self.model
        base = K.copy()
        base[1] = 0.0
        c0 = m.charpoly(base)[1:]
        J = np.zeros((5, 5))
        for j in range(5):
            Kj = base.copy()
            Kj[1, j] = self.scale2[j]
            J[:, j] = (m.charpoly(Kj)[1:] - c0) / self.scale2[j]
        try:
            K2 = np.linalg.solve(J, self.target - c0)
        except np.linalg.LinAlgError:
            raise DesignError('the Ŝ_d-matching equations are singular for this first row '
                              f'{K1}') from None
        K[1] = K2
        return K


def beta_residual(model: ExtendedModel, motors: MotorParams, K) -> np.ndarray:
    """``S_u1/(β S_u2) − 1`` at ω = 0 (real part) and at 120π (real, imaginary): eq. (2.41)."""
    _, su = model.responses(K, np.array([0.0, W60]))
    b = beta_causal(model.plant, motors, np.array([0.0, W60]))
    r = su[0] / (b * su[1]) - 1.0
    return np.array([r[0].real, r[1].real, r[1].imag])


def solve_beta_exact(ms: MatchedStructure, motors: MotorParams, starts=None):
    """``K11, K13, K15`` that zero :func:`beta_residual` (eq. 2.41 at 0 and 120π exactly):
    nonlinear least squares from several starts; the smallest residual wins. Returns K."""
    model = ms.model
    starts = [np.zeros(3)] + list(starts if starts is not None else
                                  np.random.default_rng(0).normal(0, 3, (8, 3)))
    best = None
    for th0 in starts:
        try:
            res = optimize.least_squares(lambda th: beta_residual(model, motors, ms.gains(th)),
                                         th0, xtol=1e-14, ftol=1e-14, max_nfev=400)
        except (DesignError, np.linalg.LinAlgError):
            continue
        cost = float(np.sum(res.fun ** 2))
        if best is None or cost < best[0]:
            best = (cost, ms.gains(res.x))
    if best is None:
        raise DesignError('EE direct: no start of the β equations converged')
    return best[1]


def design_ee_direct(ms: MatchedStructure, motors: MotorParams):
    """EE direct (eq. 2.43): β enforced exactly at ω = 0 with one gain, the 120π residual of
    eq. (2.41) minimised with the other two, *subject to stability* of the design loop (the
    1 kHz Butterworth stands in for G_a, §2.4.3; poles left of −MIN_DECAY).

    Returns ``(K, K_exact)``: ``K_exact`` solves all three equations (:func:`solve_beta_exact`);
    when it keeps the design loop stable it is ``K`` as well. For Table 2.1 it does not (one
    solution found from 160 starts, a design-loop pole at +627 rad/s), so ``K`` is the
    constrained least-squares solution, as the thesis' own EE direct (which also misses β at 60 Hz:
    32 dB for 23.5 dB)."""
    model = ms.model
    K_exact = solve_beta_exact(ms, motors)
    if np.min(stability_constraints(model, K_exact)) >= 0:
        return K_exact, K_exact

    def res(th):
        return beta_residual(model, motors, ms.gains(th))

    cons = [{'type': 'eq', 'fun': lambda th: res(th)[0]},
            {'type': 'ineq', 'fun': lambda th: stability_constraints(model, ms.gains(th))}]
    # the benchmark itself (θ = 0) is a feasible start for the stability constraint
    r = optimize.minimize(lambda th: float(np.sum(res(th)[1:] ** 2)), np.zeros(3),
                          method='SLSQP', constraints=cons,
                          options={'maxiter': 300, 'ftol': 1e-12})
    K = ms.gains(r.x)
    if np.min(stability_constraints(model, K)) < -1e-3 or abs(res(r.x)[0]) > 1e-6:
        raise DesignError('EE direct: the constrained least squares of eq. (2.43) found no '
                          'stable gain with β met at ω = 0')
    return K, K_exact


def design_ee_indirect(ms: MatchedStructure, motors: MotorParams, starts=None):
    """EE indirect: ``min ‖W_ω diag(1, β) S_u‖∞`` over ``K11, K13, K15`` (eq. 2.44, 2.49) on
    the model loop, the Butterworth design loop kept stable (poles left of −MIN_DECAY)."""
    model, spec = ms.model, ms.model.spec
    w = np.concatenate([[0.0, W60], _grid(0.1, 1000.0, 400)])
    s = 1j * w
    ww = np.abs(weight_womega(spec, s))
    ww[0] = abs(weight_we(spec, 0.0))
    b = beta_causal(model.plant, motors, w)

    def cost(th):
        try:
            K = ms.gains(th)
        except DesignError:
            return 1e6
        if np.min(stability_constraints(model, K)) < 0:
            return 1e6
        _, su = model.responses(K, w)
        v = ww * np.sqrt(np.abs(su[0]) ** 2 + np.abs(b * su[1]) ** 2) / spec.d2_max
        return float(np.log(np.max(v)))

    starts = [np.zeros(3)] + list(starts if starts is not None else
                                  np.random.default_rng(1).normal(0, 2, (12, 3)))
    best = None
    for th0 in starts:
        if cost(th0) >= 1e6:
            continue
        res = optimize.minimize(cost, th0, method='Nelder-Mead',
                                options={'xatol': 1e-8, 'fatol': 1e-10, 'maxiter': 3000})
        if best is None or res.fun < best[0]:
            best = (res.fun, res.x)
    if best is None:
        raise DesignError('EE indirect: no stabilising start')
    return ms.gains(best[1])


# -- figures ----------------------------------------------------------------------------------

def powers_2_50(model: ExtendedModel, motors: MotorParams, K) -> np.ndarray:
    """Average heat power [W] per motor of eq. (2.50) for ``d2 = 200 + 200 sin(120πt)``."""
    spec = model.spec
    _, su = model.responses(K, np.array([0.0, W60]))
    t = np.abs(su) / spec.d2_max                        # |u_i / d2|
    km = np.array([motors.Km1, motors.Km2])
    return ((spec.d_dc * t[:, 0]) ** 2 + 0.5 * (spec.d_amp * t[:, 1]) ** 2) / km ** 2


def sd_max_rel_dev(model: ExtendedModel, K, K_hat, lowpass=False, lo_hz=0.1, hi_hz=1000.0):
    """``max |S_d − Ŝ_d|/|Ŝ_d|`` over ``lo_hz`` to ``hi_hz``."""
    w = _grid(lo_hz, hi_hz, 2000)
    sd, _ = model.responses(K, w, lowpass)
    sh, _ = model.responses(K_hat, w, lowpass)
    return float(np.max(np.abs(sd - sh) / np.abs(sh)))


def loop_margins(model: ExtendedModel, K) -> Dict[str, float]:
    """Loop-at-a-time margins at the plant inputs of the model loop (the other loop closed):
    gain margin [dB] (inf if the phase never crosses −180°), phase margin [deg], crossover
    [Hz]; and the peak of σ̄(S) above 100 Hz (eq. 2.45)."""
    out = {}
    w = _grid(0.01, 1e5, 20000)
    s = 1j * w
    for i in (0, 1):
        o = 1 - i
        A = model.A - np.outer(model.B[:, o], K[o])
        X = np.linalg.solve(s[:, None, None] * np.eye(5) - A,
                            np.broadcast_to(model.B[:, i], (len(s), 5))[..., None])[..., 0]
        L = X @ K[i]
        mag = np.abs(L)
        ph = np.unwrap(np.angle(L))
        cross = np.where(np.diff(np.sign(mag - 1.0)) != 0)[0]
        pm = [float((np.degrees(ph[j]) + 180) % 360) for j in cross]     # 180° + phase
        pm = [p - 360 if p > 180 else p for p in pm]
        pc = np.where(np.diff(np.floor((np.degrees(ph) + 180) / 360)) != 0)[0]
        gm = [float(-20 * np.log10(mag[j])) for j in pc if mag[j] > 0]
        gm_pos = [g for g in gm if g > 0]
        out[f'pm{i + 1}_deg'] = min(pm, key=abs) if pm else float('inf')
        out[f'wc{i + 1}_hz'] = float(w[cross[-1]] / (2 * np.pi)) if len(cross) else 0.0
        out[f'gm{i + 1}_db'] = min(gm_pos) if gm_pos else float('inf')
    # σ̄(S) at the plant input, S = (I + L)^-1, L = K (sI − A)^-1 B
    wh = _grid(100.0, 1e4, 2000)
    X = np.linalg.solve(1j * wh[:, None, None] * np.eye(5) - model.A, model.B)
    L = K @ X
    S = np.linalg.inv(np.eye(2) + L)
    out['sigma_S_max_above_100hz'] = float(np.max(np.linalg.svd(S, compute_uv=False)))
    return out


@dataclass
class FeedbackDesigns:
    """The three gain sets with the figures of Tables 2.3-2.4."""

    model: ExtendedModel
    gains: Dict[str, np.ndarray]
    hinf: HinfResult
    figures: Dict[str, dict] = field(default_factory=dict)


def design_all(plant: PlantParams, motors: MotorParams, spec: Optional[FeedbackSpec] = None,
               dt: float = 1e-4) -> FeedbackDesigns:
    """Design the three gain sets and evaluate them (poles, margins, S_d match, eq. 2.50)."""
    spec = spec or FeedbackSpec()
    model = ExtendedModel(plant, spec)
    hinf = design_full_state(model, motors)
    ms = MatchedStructure(model, hinf.K)
    K_direct, K_exact = design_ee_direct(ms, motors)
    gains = {'full_state': hinf.K, 'ee_direct': K_direct,
             'ee_indirect': design_ee_indirect(ms, motors)}
    d = FeedbackDesigns(model=model, gains=gains, hinf=hinf)
    extra = {} if K_exact is K_direct else {'ee_direct_exact': K_exact}
    for key, K in list(gains.items()) + list(extra.items()):
        poles = model.poles(K)
        plp = model.poles(K, lowpass=True)
        pdis = model.discrete_poles(K, dt)
        p = powers_2_50(model, motors, K)
        _, su = model.responses(K, np.array([0.0, W60]))
        d.figures[key] = {
            'K': K.tolist(),
            'poles': [[float(z.real), float(z.imag)] for z in poles],
            'stable': bool(np.all(poles.real < 0)),
            'stable_lowpass': bool(np.all(plp.real < 0)),
            'max_pole_re_lowpass': float(np.max(plp.real)),
            'sigma_s_max_lowpass': float(np.max(model.sigma_s(K))),
            'stable_sampled': bool(np.all(np.abs(pdis) < 1)),
            'max_abs_pole_sampled': float(np.max(np.abs(pdis))),
            'P1_W': float(p[0]), 'P2_W': float(p[1]), 'P_W': float(p.sum()),
            'sd_max_rel_dev': sd_max_rel_dev(model, K, hinf.K),
            'sd_max_rel_dev_lowpass': sd_max_rel_dev(model, K, hinf.K, lowpass=True),
            'ratio_db_0': float(20 * np.log10(abs(su[0, 0] / su[1, 0]))),
            'ratio_db_60hz': float(20 * np.log10(abs(su[0, 1] / su[1, 1]))),
            'margins': loop_margins(model, K),
        }
    d.figures['full_state']['hinf_norm'] = hinf.norm
    d.figures['full_state']['hinf_norm_exact'] = hinf.norm_exact
    return d


@functools.lru_cache(maxsize=4)
def cached_designs(plant: PlantParams, motors: MotorParams,
                   spec: FeedbackSpec = FeedbackSpec(), dt: float = 1e-4) -> FeedbackDesigns:
    """:func:`design_all`, once per process for each (plant, motors, spec, dt) (~30 s)."""
    return design_all(plant, motors, spec, dt)


def relative_power_db(model: ExtendedModel, motors: MotorParams, K, K_ref, w) -> np.ndarray:
    """Fig. 2.12: heat power of ``K`` relative to ``K_ref`` [dB] for ``d2 = sin(ω t)``."""
    km2 = np.array([motors.Km1, motors.Km2])[:, None] ** 2
    _, su = model.responses(K, w)
    _, sr = model.responses(K_ref, w)
    return 10 * np.log10(np.sum(np.abs(su) ** 2 / km2, axis=0) /
                         np.sum(np.abs(sr) ** 2 / km2, axis=0))
