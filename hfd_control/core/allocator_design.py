"""Design of the proxy-based allocator for the HFD (thesis §3.4.2.2, eq. 3.39-3.43).

* ``H_v = D_ol/D_d`` (eq. 3.39): ``D_d`` an ``order``-th Butterworth at ``hv_cutoff_hz``, scaled so
  ``D_d(0) = k`` (v in newtons).
* ``H_fb = K_AL W_d``, ``W_d = 1/(s + ε) · ω0²/(s² + 2ζω0 s + ω0²)`` (eq. 3.40-3.41).
  ``K_AL`` comes from the roots of ``θ(s) = 1 + H_fb H_v (β1 G1 + β2 G2) = 1 + H_fb ψ(−s)/D_d(s)``
  (eq. 3.20 with eq. 3.10): the critical gain ``K_crit`` where a root crosses into the right half
  plane is found by bisection, and ``K_AL = K_crit / gain_margin``. The printed 270 is above
  ``K_crit`` for this normalisation (a root at +0.48 ± 55j).
* ``H_ff = ψ(s) D_d(s) H0(s)/ψ(0)²`` (eq. 3.43), ``H0`` a 6th-order Butterworth at
  ``h0_cutoff_hz``.
* ``β1, β2`` of eq. (3.3) discretised with ZOH: forces are held between samples, so the sampled
  proxy is the continuous one at the sampling instants.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .errors import ConfigError, DesignError
from .lti import DiscreteStateSpace, tf_to_ss
from .nullspace import butterworth_poly
from .plant import MotorParams, PlantParams, TwoMassPlant
from .ratio import proxy_factors


@dataclass(frozen=True)
class PbDesign:
    """Proxy-based allocator design parameters (defaults: thesis §3.4.2.2 unless noted)."""

    hv_order: int = 3                 # D_d order
    hv_cutoff_hz: float = 16.0        # [Hz] allocator bandwidth
    omega0_hz: float = 10.0           # [Hz] W_d resonance (ω0 = 20π)
    zeta: float = 0.01                # W_d damping
    epsilon: float = 1e-5             # [rad/s] W_d quasi-integrator
    k_al: Optional[float] = None      # FB gain; None: K_crit / gain_margin
    gain_margin: float = 2.0          # K_crit / K_AL when k_al is None (2 = 6 dB)
    h0_order: int = 6                 # H0 order
    h0_cutoff_hz: float = 100.0       # [Hz] H0 cutoff (not in the thesis; docs/architecture.md)
    use_ff: bool = True
    use_fb: bool = True
    anti_windup: bool = True

    def __post_init__(self):
        checks = {'hv_cutoff_hz': self.hv_cutoff_hz, 'omega0_hz': self.omega0_hz,
                  'zeta': self.zeta, 'epsilon': self.epsilon, 'gain_margin': self.gain_margin,
                  'h0_cutoff_hz': self.h0_cutoff_hz}
        for name, value in checks.items():
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f'allocator.pb.{name} must be > 0, got {value!r}')
        if self.gain_margin <= 1:
            raise ConfigError(f'allocator.pb.gain_margin must be > 1, got {self.gain_margin!r}')
        if self.k_al is not None and not (np.isfinite(self.k_al) and self.k_al > 0):
            raise ConfigError(f'allocator.pb.k_al must be > 0 or null (auto), got {self.k_al!r}')
        for name in ('hv_order', 'h0_order'):
            if getattr(self, name) not in range(1, 11):
                raise ConfigError(f'allocator.pb.{name} must be an integer in 1..10, '
                                  f'got {getattr(self, name)!r}')
        if self.h0_order < 2 + self.hv_order:
            raise ConfigError('allocator.pb.h0_order must be >= 2 + hv_order so that H_ff is '
                              f'strictly proper, got h0_order={self.h0_order}, '
                              f'hv_order={self.hv_order}')


@dataclass
class PbDesignResult:
    """Continuous-time design polynomials and the chosen gain."""

    d_d: np.ndarray
    w_d_den: np.ndarray
    k_al: float
    k_crit: float
    theta_roots: np.ndarray
    psi: np.ndarray
    beta1_num: np.ndarray
    beta2_num: np.ndarray
    h0_den: np.ndarray


def theta_polynomial(d_d, w_d_den, omega0, psi, k_al):
    """Numerator of θ(s): ``D_d(s) W_den(s) + K_AL ω0² ψ(−s)``."""
    psi_m = psi * np.array([(-1.0) ** (len(psi) - 1 - i) for i in range(len(psi))])
    return np.polyadd(np.polymul(d_d, w_d_den), k_al * omega0 ** 2 * psi_m)


def design_pb(plant: PlantParams, motors: MotorParams, cfg: PbDesign) -> PbDesignResult:
    """Continuous design of §3.4.2.2 (no discretisation)."""
    f = proxy_factors(plant, motors)
    d_d = butterworth_poly(cfg.hv_order, cfg.hv_cutoff_hz, plant.k)
    w0 = 2 * np.pi * cfg.omega0_hz
    w_den = np.polymul([1.0, cfg.epsilon], [1.0, 2 * cfg.zeta * w0, w0 ** 2])

    def max_real(k):
        return float(np.max(np.roots(theta_polynomial(d_d, w_den, w0, f.psi, k)).real))

    if max_real(1e-9) >= 0:
        raise DesignError('θ(s) is unstable even for a vanishing K_AL')
    lo, hi = 0.0, 1.0
    while max_real(hi) < 0:
        lo, hi = hi, hi * 2
        if hi > 1e12:
            raise DesignError('no critical K_AL found below 1e12')
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if max_real(mid) < 0 else (lo, mid)
    k_crit = lo
    k_al = cfg.k_al if cfg.k_al is not None else k_crit / cfg.gain_margin
    roots = np.roots(theta_polynomial(d_d, w_den, w0, f.psi, k_al))
    if cfg.use_fb and np.max(roots.real) >= 0:
        raise DesignError(f'K_AL = {k_al:.4g} makes θ(s) unstable (critical gain '
                          f'{k_crit:.4g}); use allocator.pb.k_al < {k_crit:.4g} or null')
    h0 = butterworth_poly(cfg.h0_order, cfg.h0_cutoff_hz, 1.0)
    return PbDesignResult(d_d=d_d, w_d_den=w_den, k_al=float(k_al), k_crit=float(k_crit),
                          theta_roots=roots, psi=f.psi, beta1_num=f.beta1_num,
                          beta2_num=f.beta2_num, h0_den=h0)


def discrete_pb_blocks(plant: TwoMassPlant, motors: MotorParams, cfg: PbDesign):
    """Discrete blocks ``beta, hff, hfb`` for :class:`~.allocators.ProxyAllocator` (its
    null-space map is :func:`~.factory.build_null_map`'s, shared with the saturation handler)."""
    dt = plant.dt
    res = design_pb(plant.params, motors, cfg)
    beta = _two_input(res.beta2_num, -np.asarray(res.beta1_num), res.psi, dt)
    psi0 = np.polyval(res.psi, 0.0)
    w0 = 2 * np.pi * cfg.omega0_hz
    if cfg.use_ff:
        num_ff = np.polymul(res.psi, res.d_d) / psi0 ** 2
        hff = DiscreteStateSpace.from_tf(num_ff, res.h0_den, dt, 'zoh')
    else:
        hff = _zero_siso(dt)
    if cfg.use_fb:
        hfb = DiscreteStateSpace.from_tf([res.k_al * w0 ** 2], res.w_d_den, dt, 'zoh')
    else:
        hfb = _zero_siso(dt)
    return dict(beta=beta, hff=hff, hfb=hfb), res


def _two_input(num1, num2, den, dt) -> DiscreteStateSpace:
    """ZOH realisation of ``[num1/den, num2/den]`` (2 inputs, 1 output), one balanced
    realisation of ``1/den`` per input."""
    parts = [tf_to_ss(num, den) for num in (num1, num2)]
    n = parts[0][0].shape[0]
    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, 2))
    A[:n, :n], A[n:, n:] = parts[0][0], parts[1][0]
    B[:n, 0], B[n:, 1] = parts[0][1][:, 0], parts[1][1][:, 0]
    C = np.hstack([parts[0][2], parts[1][2]])
    D = np.array([[parts[0][3][0, 0], parts[1][3][0, 0]]])
    return DiscreteStateSpace.from_continuous(A, B, C, D, dt, 'zoh')


def _zero_siso(dt) -> DiscreteStateSpace:
    return DiscreteStateSpace(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)),
                              np.zeros((1, 1)), dt)
