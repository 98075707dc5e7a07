"""Design of the MIMO proxy-based allocator (thesis §4.3, Fig. 4.1-4.2, eq. 4.24-4.30, 4.37-4.38).

* Null space with pre-filter (eq. 4.24-4.25): ``u = u0 + [−N Ψ0⁻¹; D Ψ0⁻¹] v`` with
  ``Ψ0⁻¹ = diag(b(s))``, ``b`` a unit-DC Butterworth low-pass (§4.4: 3rd order, 10 Hz).
* ``H_v = [β_p, −β_r][−N; D] Ψ0⁻¹ = −Ψ*(s) Ψ0⁻¹(s)`` (eq. 4.27 with ``Π = ΨΨ*``).
* ``H_fb`` by H∞ synthesis (Fig. 4.2 without the nominal controller, as §4.4 does): exogenous
  ``d`` shaped by ``W_d`` (eq. 4.37) gives ``u_D0 = W_d d``; outputs ``v_w = W_v v`` (eq. 4.38)
  and ``u_D = u_D0 + H_v v``; measurement ``u_D`` plus ``ρ n`` — a small sensor-noise channel
  (``ρ`` = ``measurement_weight``), which the standard (Glover-Doyle) solver needs because
  ``W_d`` is strictly proper (``D21 = 0``); MATLAB's ``hinfsyn`` regularises the same way.
  ``v = H_fb u_D`` (eq. 4.28; positive feedback, python-control's convention).

Python-control (with slycot) is used here, at design time only.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from ..errors import ConfigError, DesignError
from . import polymat as pm
from .spectral import ProxyDesign


@dataclass(frozen=True)
class MimoPbDesign:
    """Parameters of the MIMO PB allocator (defaults: thesis §4.4)."""

    prefilter_order: int = 3          # Ψ0⁻¹: Butterworth order
    prefilter_cutoff_hz: float = 10.0  # [Hz]
    omega0_hz: float = 1.0            # [Hz] W_d resonance, eq. (4.37)
    zeta: float = 0.1                 # W_d damping
    epsilon: float = 1e-5             # [rad/s] W_d quasi-integrator
    wv_low_hz: float = 50.0           # [Hz] ω1 of W_v, eq. (4.38)
    wv_high_hz: float = 500.0         # [Hz] ω2 of W_v
    wv_gain: float = 1.0              # κ scaling W_v (1 = eq. 4.38 as printed; docs/thesis_ch4_5)
    measurement_weight: float = 1e-3  # ρ of the regularising noise channel (not in the thesis)
    gamma_margin: float = 1.05        # controller for γ = margin × the optimum found

    def __post_init__(self):
        for name in ('prefilter_cutoff_hz', 'omega0_hz', 'zeta', 'epsilon', 'wv_low_hz',
                     'wv_high_hz', 'wv_gain', 'measurement_weight'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f'allocator.pb.{name} must be a finite number > 0, '
                                  f'got {value!r}')
        if self.prefilter_order not in range(1, 11):
            raise ConfigError(f'allocator.pb.prefilter_order must be an integer in 1..10, '
                              f'got {self.prefilter_order!r}')
        if not self.gamma_margin >= 1.0:
            raise ConfigError(f'allocator.pb.gamma_margin must be >= 1, got '
                              f'{self.gamma_margin!r}')
        if self.wv_high_hz <= self.wv_low_hz:
            raise ConfigError(f'allocator.pb.wv_high_hz must be > wv_low_hz '
                              f'({self.wv_low_hz}), got {self.wv_high_hz!r}')


@dataclass(frozen=True)
class Realisation:
    """Continuous state space ``(A, B, C, D)``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def response(self, s) -> np.ndarray:
        n = self.A.shape[0]
        return self.C @ np.linalg.solve(s * np.eye(n) - self.A, self.B) + self.D if n else \
            self.D.astype(complex)

    @property
    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)


@dataclass(frozen=True)
class MimoPbAllocatorDesign:
    """Continuous-time blocks of the PB allocator."""

    proxy: Realisation       # [β_p, −β_r]: u (n_u) → u_D (n_r)
    null_map: Realisation    # [−N; D] Ψ0⁻¹: v (n_r) → Δu (n_u)
    h_v: Realisation         # −Ψ* Ψ0⁻¹: v → Δu_D
    h_fb: Realisation        # u_D → v
    gamma: float             # H∞ norm of the closed L_d
    prefilter_den: np.ndarray
    w_d: tuple               # (num, den)
    w_v: tuple


def butterworth(order: int, cutoff_hz: float):
    """Unit-DC analog Butterworth ``(num, den)``."""
    b, a = signal.butter(order, 2 * np.pi * cutoff_hz, analog=True)
    return np.atleast_1d(b), a


def realise(num, den) -> Realisation:
    """Minimal realisation of a MIMO ``num[i, j](s) / den(s)`` (``num`` a polynomial matrix)
    with python-control / slycot."""
    import control
    num = pm.as_polymat(num)
    rows, cols = num.shape[:2]
    tf = control.tf([[list(np.trim_zeros(num[i, j], 'f')) or [0.0] for j in range(cols)]
                     for i in range(rows)], [[list(den)] * cols for _ in range(rows)])
    ss = control.ss(tf)
    ss = control.minreal(ss, tol=1e-9, verbose=False) if ss.nstates else ss
    return Realisation(np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C), np.asarray(ss.D))


def _diag_tf(num, den, n: int) -> Realisation:
    A, B, C, D = signal.tf2ss(num, den)
    return Realisation(np.kron(np.eye(n), A), np.kron(np.eye(n), B), np.kron(np.eye(n), C),
                       np.kron(np.eye(n), D))


def hinf_controller(A, B, C, D, n_io: int, margin: float, gamma_max: float = 1e12):
    """H∞ controller (slycot ``sb10ad``): bisection for the optimal γ (relative tolerance
    1e-4), then the central controller for ``margin`` × that γ (better conditioned than the
    optimum). python-control's ``hinfsyn`` starts the bisection at 1e100 with a zero
    tolerance, which does not return for this plant."""
    from slycot import sb10ad
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    try:
        g_opt = sb10ad(n, m, p, n_io, n_io, gamma_max, A, B, C, D, job=1, gtol=1e-4)[0]
        out = sb10ad(n, m, p, n_io, n_io, margin * g_opt, A, B, C, D, job=4)
    except Exception as exc:       # slycot raises its own error types
        raise DesignError(f'H∞ synthesis of H_fb failed: {exc}') from exc
    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in out[1:5])
    Ac = np.asarray(out[5])
    if np.any(np.linalg.eigvals(Ac).real >= 0):
        raise DesignError('H∞ synthesis returned a controller that does not stabilise L_d')
    return Ak, Bk, Ck, Dk, float(margin * g_opt)


def design_allocator(proxy: ProxyDesign, cfg: MimoPbDesign = MimoPbDesign()
                     ) -> MimoPbAllocatorDesign:
    """Blocks of Fig. 4.1 and ``H_fb`` from the H∞ problem of Fig. 4.2."""
    nr = proxy.psi.shape[0]
    X = proxy.fraction.X
    bw_num, bw_den = butterworth(cfg.prefilter_order, cfg.prefilter_cutoff_hz)
    if pm.col_degrees(X).max() >= len(bw_den) - 1:
        raise DesignError(f'the pre-filter Ψ0 (order {cfg.prefilter_order}) must exceed the '
                          f'null-space degree {pm.col_degrees(X).max()} for a strictly proper '
                          f'null space')
    null_map = realise(-X * bw_num[-1], bw_den)
    hv = realise(-pm.adjoint(proxy.psi) * bw_num[-1], bw_den)
    beta = realise(proxy.proxy_num, proxy.den)
    w0 = 2 * np.pi * cfg.omega0_hz
    wd_num = [w0 ** 2]
    wd_den = np.polymul([1.0, cfg.epsilon], [1.0, 2 * cfg.zeta * w0, w0 ** 2])
    w1, w2 = 2 * np.pi * cfg.wv_low_hz, 2 * np.pi * cfg.wv_high_hz
    wv_num, wv_den = [cfg.wv_gain * w2 / w1, cfg.wv_gain * w2], [1.0, w2]
    Wd, Wv = _diag_tf(wd_num, wd_den, nr), _diag_tf(wv_num, wv_den, nr)
    # generalised plant: inputs [d, n, v], outputs [v_w, u_D, y]; states [Wd, Wv, Hv]
    nd, nv, nh = Wd.A.shape[0], Wv.A.shape[0], hv.A.shape[0]
    A = np.zeros((nd + nv + nh,) * 2)
    A[:nd, :nd], A[nd:nd + nv, nd:nd + nv], A[nd + nv:, nd + nv:] = Wd.A, Wv.A, hv.A
    Bm = np.zeros((A.shape[0], 3 * nr))
    Bm[:nd, :nr] = Wd.B
    Bm[nd:nd + nv, 2 * nr:] = Wv.B
    Bm[nd + nv:, 2 * nr:] = hv.B
    Cm = np.zeros((3 * nr, A.shape[0]))
    Dm = np.zeros((3 * nr, 3 * nr))
    Cm[:nr, nd:nd + nv] = Wv.C
    Dm[:nr, 2 * nr:] = Wv.D
    for r0 in (nr, 2 * nr):
        Cm[r0:r0 + nr, :nd] = Wd.C
        Cm[r0:r0 + nr, nd + nv:] = hv.C
        Dm[r0:r0 + nr, 2 * nr:] = hv.D
    Dm[2 * nr:, nr:2 * nr] = cfg.measurement_weight * np.eye(nr)
    Ak, Bk, Ck, Dk, gamma = hinf_controller(A, Bm, Cm, Dm, nr, cfg.gamma_margin)
    hfb = Realisation(Ak, Bk, Ck, Dk)
    return MimoPbAllocatorDesign(proxy=beta, null_map=null_map, h_v=hv, h_fb=hfb,
                                 gamma=float(gamma), prefilter_den=bw_den,
                                 w_d=(np.array(wd_num), wd_den), w_v=(np.array(wv_num),
                                                                      np.array(wv_den)))
