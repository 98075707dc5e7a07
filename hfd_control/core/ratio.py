"""Optimal control ratio and the proxy of its deviation (thesis §2.2-2.3, §3.2, §3.4.1).

For a dual-input single-output plant ``y = (G1n u1 + G2n u2)/D_ol`` with energy weight ``R``:

* the optimal control ratio ``β* = u1/u2`` (eq. 2.8) and its causal approximation ``β``
  (eq. 2.15), with the efficiency ratio ``R_β`` (eq. 2.19);
* ``Π = [G2n*, −G1n*] R [G2n; −G1n]`` (eq. 3.11), its spectral factor ``ψ`` with ``ψ*ψ = Π``
  (eq. 3.33) computed from the roots of ``Π`` for any coprime numerators, and the causal stable
  factors ``β1 = (R22 G1n* − R12 G2n*)/ψ``, ``β2 = (R11 G2n* − R12 G1n*)/ψ`` (eq. 3.3);
* the proxy ``u_D = β2 u1 − β1 u2`` (eq. 3.2) whose energy equals ``J − J_opt`` (eq. 3.13).

Polynomials are numpy coefficient arrays, highest power first; ``p*`` means ``p(−s)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import DesignError
from .lti import poly_mirror
from .plant import MotorParams, PlantParams


def _padd(*polys):
    n = max(len(p) for p in polys)
    out = np.zeros(n)
    for p in polys:
        out[n - len(p):] += p
    return out


@dataclass(frozen=True)
class ProxyFactors:
    """``Π``, ``ψ``, ``β1``, ``β2`` as polynomials (``β1 = beta1_num/psi`` etc.)."""

    pi: np.ndarray          # Π(s) [W⁻¹ N²-scaled polynomial], even in s
    psi: np.ndarray         # ψ(s), all roots in the open left half plane
    beta1_num: np.ndarray   # numerator of β1
    beta2_num: np.ndarray   # numerator of β2

    @property
    def psi_roots(self) -> np.ndarray:
        return np.roots(self.psi)


def spectral_factor(pi: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Stable ``ψ`` with ``ψ(−s) ψ(s) = Π(s)`` for an even polynomial ``Π`` positive on jω.

    Collects the left-half-plane roots of ``Π`` (eq. 3.33 text: "collect all the minimum phase
    zeros of Π into ψ"); the leading coefficient ``a`` satisfies ``a² (−1)^n = lead(Π)``.
    """
    pi = np.trim_zeros(np.asarray(pi, dtype=float), 'f')
    deg = len(pi) - 1
    if deg % 2:
        raise DesignError(f'Π must have even degree, got degree {deg}')
    roots = np.roots(pi)
    scale = max(1.0, float(np.max(np.abs(roots)))) if roots.size else 1.0
    if np.any(np.abs(roots.real) < tol * scale):
        raise DesignError('Π has a root on the imaginary axis: G1n and G2n share an '
                          'imaginary-axis zero (they must be coprime)')
    stable = roots[roots.real < 0]
    n = deg // 2
    if len(stable) != n:
        raise DesignError(f'Π of degree {deg} should have {n} stable roots, found {len(stable)}')
    lead = pi[0] * (-1) ** n
    if lead <= 0:
        raise DesignError('Π is not positive on the imaginary axis')
    return np.sqrt(lead) * np.real(np.poly(stable))


def proxy_factors(plant: PlantParams, motors: MotorParams) -> ProxyFactors:
    """Factorisation of eq. (3.3)/(3.32) for the HFD (or any DISO plant with these numerators)."""
    return proxy_factors_general(plant.g1n, plant.g2n, motors.R)


def proxy_factors_general(g1n, g2n, R) -> ProxyFactors:
    """Factorisation of eq. (3.3) for coprime numerators ``g1n, g2n`` and weight ``R``."""
    g1n, g2n = np.asarray(g1n, float), np.asarray(g2n, float)
    g1m, g2m = poly_mirror(g1n), poly_mirror(g2n)
    r11, r12, r22 = R[0, 0], R[0, 1], R[1, 1]
    pi = _padd(r11 * np.polymul(g2m, g2n), -r12 * np.polymul(g2m, g1n),
               -r12 * np.polymul(g1m, g2n), r22 * np.polymul(g1m, g1n))
    psi = spectral_factor(pi)
    beta1 = _padd(r22 * g1m, -r12 * g2m)
    beta2 = _padd(r11 * g2m, -r12 * g1m)
    return ProxyFactors(pi=pi, psi=psi, beta1_num=beta1, beta2_num=beta2)


def psi_closed_form(plant: PlantParams, motors: MotorParams) -> np.ndarray:
    """ψ of eq. (3.33)-(3.34), valid for the HFD's R = diag(Km1⁻², Km2⁻²)."""
    m1, b1, c, k = plant.m1, plant.b1, plant.c, plant.k
    g = motors.gamma
    a1 = np.sqrt(2 * m1 * k * np.sqrt(1 + g) - 2 * m1 * k + (c + b1) ** 2 + g * c ** 2)
    a0 = k * np.sqrt(1 + g)
    return np.array([m1, a1, a0]) / motors.Km1


def beta_star(plant: PlantParams, motors: MotorParams, w) -> np.ndarray:
    """Frequency response of the optimal control ratio β* (eq. 2.8/2.14) at ``w`` [rad/s]."""
    s = 1j * np.asarray(w, dtype=float)
    R = motors.R
    g1c, g2c = np.polyval(plant.g1n, -s), np.polyval(plant.g2n, -s)
    return (R[1, 1] * g1c - R[0, 1] * g2c) / (R[0, 0] * g2c - R[0, 1] * g1c)


def beta_causal(plant: PlantParams, motors: MotorParams, w) -> np.ndarray:
    """Frequency response of the causal approximation β = γ G1/G2 (eq. 2.15)."""
    s = 1j * np.asarray(w, dtype=float)
    return motors.gamma * np.polyval(plant.g1n, s) / np.polyval(plant.g2n, s)


def efficiency_ratio(plant: PlantParams, motors: MotorParams, w) -> np.ndarray:
    """``R_β(ω) = E_h(β*)/E_h(β)`` (eq. 2.18-2.19): energy of the optimal split over the causal."""
    s = 1j * np.asarray(w, dtype=float)
    g1, g2 = np.polyval(plant.g1n, s), np.polyval(plant.g2n, s)
    g = motors.gamma

    def energy(eta):
        return (np.abs(eta) ** 2 + g) / np.abs(g1 * eta + g2) ** 2

    return energy(beta_star(plant, motors, w)) / energy(beta_causal(plant, motors, w))


def feedforward_zeros(plant: PlantParams, motors: MotorParams, kff: float = 0.0) -> np.ndarray:
    """Zeros of ``G_ff-neo`` (eq. 2.27-2.28): roots of ``G1n G2n K_ff + γ G1n² + G2n²``.

    ``kff = 0`` gives the zeros of ``G_ff = β G21 + G22`` (eq. 2.21).
    """
    g1n, g2n = plant.g1n, plant.g2n
    poly = _padd(kff * np.polymul(g2n, g1n), motors.gamma * np.polymul(g1n, g1n),
                 np.polymul(g2n, g2n))
    return np.roots(poly)


def kff_min(plant: PlantParams, motors: MotorParams, hi: float = 1e4, tol: float = 1e-6) -> float:
    """Smallest ``K_ff`` making ``G_ff-neo⁻¹`` stable (thesis: 30.3); bisection on eq. (2.28)."""
    def stable(kff):
        return bool(np.all(feedforward_zeros(plant, motors, kff).real < 0))

    if stable(0.0):
        return 0.0
    if not stable(hi):
        raise DesignError(f'G_ff-neo has unstable zeros up to K_ff = {hi}')
    lo = 0.0
    while hi - lo > tol * max(1.0, hi):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if stable(mid) else (mid, hi)
    return hi
