"""Matrix spectral factor ``Π = Ψ Ψ*`` (eq. 4.18, 4.22) and the proxy ``[β_p, −β_r]``
(eq. 4.12-4.13).

``Π = X* R X`` with ``X = [N; −D]``. With ``R = L Lᵀ`` and ``V(s) = Lᵀ X(−s)``,
``Π(−s) = V*(s) V(s)``; the minimum-phase factor ``Φ`` of ``V*V = Φ*Φ`` gives ``Ψ = Φᵀ``
(det ``Ψ`` = det ``Φ``, zeros in the open left half plane). ``Φ`` comes from one algebraic
Riccati equation: for a column-reduced ``V`` with column degrees ``c_j`` and a Hurwitz
``Δ = diag(δ_j)``, ``V Δ⁻¹ = D_v + C (sI − A)⁻¹ B`` (companion blocks of ``δ_j``) and the LQ
spectral factor of that proper system, ``W₀ (I + K (sI − A)⁻¹ B)``, times ``Δ`` is the
polynomial ``Φ = W₀ (Δ + K S(s))``, ``S`` the blocks ``[1, s, …, s^{c_j−1}]ᵀ``.

``Ψ`` is unique up to ``Ψ Q`` (``Q`` orthogonal); we pick ``Q`` so that the leading row
coefficient matrix of ``Ψ`` is lower triangular with a positive diagonal (the form of eq. 4.35).
Then ``[β_p, −β_r] = Ψ⁻¹ X* R`` (eq. 4.13; proper and stable, eq. 4.36).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from ..errors import DesignError
from . import polymat as pm
from .coprime import CoprimeFraction


@dataclass(frozen=True)
class ProxyDesign:
    """``Π``, ``Ψ`` and the proxy ``[β_p, −β_r] = num / den`` of eq. (4.13)."""

    n_y: int
    R: np.ndarray            # (n_u, n_u) input weight of eq. (4.5)
    fraction: CoprimeFraction
    pi: np.ndarray           # Π(s), (n_r, n_r, L), eq. (4.18)
    psi: np.ndarray          # Ψ(s), (n_r, n_r, L), eq. (4.22)
    proxy_num: np.ndarray    # adj(Ψ) X* R, (n_r, n_u, L): [β_p, −β_r] = proxy_num / den
    den: np.ndarray          # det Ψ (monic), the common denominator

    @property
    def beta_p_num(self) -> np.ndarray:
        return self.proxy_num[:, :self.n_y]

    @property
    def beta_r_num(self) -> np.ndarray:
        return -self.proxy_num[:, self.n_y:]

    def proxy_response(self, s) -> np.ndarray:
        """``[β_p, −β_r](s)`` at a complex ``s``, ``(n_r, n_u)``."""
        return pm.evaluate(self.proxy_num, s) / np.polyval(self.den, s)


def _freq_scale(P) -> float:
    """Geometric mean of the magnitudes of the entries' nonzero roots (1 if none)."""
    P = pm.as_polymat(P)
    mags = []
    for i in range(P.shape[0]):
        for j in range(P.shape[1]):
            p = np.trim_zeros(P[i, j], 'f')
            if len(p) > 1:
                r = np.abs(np.roots(p))
                mags.extend(r[r > 0])
    return float(np.exp(np.mean(np.log(mags)))) if mags else 1.0


def stable_factor(V) -> np.ndarray:
    """Minimum-phase ``Φ`` with ``Φ*Φ = V*V`` for a column-reduced polynomial ``V``
    (``m × n``, ``m ≥ n``) with no zeros on the imaginary axis (Riccati construction above).

    Scaled first: ``V(s) = V̂(s/w) diag(c)`` (``w`` the roots' geometric mean, ``c`` the
    column sizes), so ``Φ(s) = Φ̂(s/w) diag(c)``; the HFD's coefficients span 1e-5..1e13.
    """
    V = pm.trim(pm.as_polymat(V))
    w = _freq_scale(V)
    L = V.shape[2]
    up = w ** np.arange(L - 1, -1, -1)
    Vh = V * up
    c = np.max(np.abs(Vh), axis=(0, 2))
    phi_h = _stable_factor_scaled(Vh / c[None, :, None])
    Lp = phi_h.shape[2]
    return phi_h / w ** np.arange(Lp - 1, -1, -1) * c[None, :, None]


def _stable_factor_scaled(V) -> np.ndarray:
    V = pm.trim(pm.as_polymat(V))
    m, n, Lv = V.shape
    c = pm.col_degrees(V)
    Dv = pm.col_leading(V, c)
    if np.linalg.matrix_rank(Dv) < n:
        raise DesignError('spectral factorisation needs a column-reduced basis (its leading '
                          'column coefficient matrix has full column rank)')
    w = 1.0
    blocks_A, cols_C = [], []
    Delta = np.zeros((n, n, int(c.max()) + 1))
    for j in range(n):
        delta = np.poly(-w * np.ones(c[j])) if c[j] > 0 else np.ones(1)
        Delta[j, j, Delta.shape[2] - len(delta):] = delta
        Lj = max(Lv, len(delta))
        rem = pm.pad(V[:, j:j + 1], Lj)[:, 0] - np.outer(Dv[:, j],
                                                         pm.pad(delta[None, None], Lj)[0, 0])
        if c[j] > 0:
            Aj = np.zeros((c[j], c[j]))
            Aj[:-1, 1:] = np.eye(c[j] - 1)
            Aj[-1] = -delta[::-1][:-1]
            blocks_A.append(Aj)
            cols_C.append(rem[:, ::-1][:, :c[j]])       # coefficients of 1, s, …, s^{c_j−1}
    nx = int(c.sum())
    if nx == 0:
        W0 = np.linalg.cholesky(Dv.T @ Dv).T
        return W0[:, :, None]
    A = np.zeros((nx, nx))
    B = np.zeros((nx, n))
    C = np.hstack(cols_C)
    k = 0
    for j, Aj in zip([j for j in range(n) if c[j] > 0], blocks_A):
        A[k:k + c[j], k:k + c[j]] = Aj
        B[k + c[j] - 1, j] = 1.0
        k += c[j]
    Rm = Dv.T @ Dv
    X = solve_continuous_are(A, B, C.T @ C, Rm, s=C.T @ Dv)
    K = np.linalg.solve(Rm, B.T @ X + Dv.T @ C)
    if np.any(np.linalg.eigvals(A - B @ K).real >= 0):
        raise DesignError('spectral factor is not minimum phase: Π has zeros on the '
                          'imaginary axis (N and D share a zero there?)')
    # Φ = W0 (Δ + K S): column j of K S is K[:, block j] [1, s, …]ᵀ
    KS = np.zeros((n, n, Delta.shape[2]))
    k = 0
    for j in range(n):
        for i in range(c[j]):
            KS[:, j, Delta.shape[2] - 1 - i] = K[:, k + i]
        k += c[j]
    W0 = np.linalg.cholesky(Rm).T
    return pm.mul(W0, Delta + KS)


def normalise_psi(psi) -> np.ndarray:
    """``Ψ Q`` with ``Q`` orthogonal making the leading row coefficient matrix lower
    triangular with a positive diagonal (an LQ decomposition)."""
    psi = pm.as_polymat(psi)
    M = pm.row_leading(psi)
    Q, Rt = np.linalg.qr(M.T)                # Mᵀ = Q Rt  →  M = Rtᵀ Qᵀ, M Q = Rtᵀ
    Q = Q * np.sign(np.diag(Rt))[None, :]
    return np.einsum('ikl,kj->ijl', psi, Q)


def proxy_design(fraction: CoprimeFraction, R) -> ProxyDesign:
    """``Π`` (eq. 4.18), ``Ψ`` (eq. 4.22) and ``[β_p, −β_r] = Ψ⁻¹ [N; −D]* R`` (eq. 4.13)."""
    R = np.asarray(R, dtype=float)
    ny = fraction.N.shape[0]
    X = fraction.X
    nu = X.shape[0]
    if R.shape != (nu, nu) or not np.allclose(R, R.T) or np.any(np.linalg.eigvalsh(R) <= 0):
        raise DesignError(f'R must be a symmetric positive definite {nu}x{nu} matrix, got '
                          f'{R.tolist()}')
    L = np.linalg.cholesky(R)
    pi = pm.trim(pm.mul(pm.mul(pm.adjoint(X), R), X), 1e-12 * np.max(np.abs(R)))
    phi_min = stable_factor(pm.mirror(pm.mul(L.T, fraction.basis)))
    psi_min = phi_min.transpose(1, 0, 2)
    psi = normalise_psi(pm.trim(pm.mul(pm.adjoint(fraction.U), psi_min), 1e-12))
    psi = pm.trim(psi, 1e-12 * np.max(np.abs(psi)))
    det = np.trim_zeros(pm.det(psi), 'f')
    num = pm.mul(pm.mul(pm.adjugate(psi), pm.adjoint(X)), R) / det[0]
    den = det / det[0]
    if pm.trim(num, 1e-12 * np.max(np.abs(num))).shape[2] > len(den):
        raise DesignError('Ψ⁻¹ [N; −D]* R is improper: Ψ does not match the column degrees')
    if np.any(np.roots(den).real >= 0):
        raise DesignError('det Ψ has a root in the closed right half plane')
    return ProxyDesign(n_y=ny, R=R, fraction=fraction, pi=pi, psi=psi,
                       proxy_num=pm.trim(num, 1e-12 * np.max(np.abs(num))), den=den)


def cancel(num, den, rtol: float = 1e-6):
    """``num/den`` with common roots (within ``rtol`` relative) removed; returns
    ``(num, den)`` with monic ``den``."""
    num = np.trim_zeros(np.asarray(num, float), 'f')
    den = np.trim_zeros(np.asarray(den, float), 'f')
    if num.size == 0:
        return np.zeros(1), np.ones(1)
    kn, kd = num[0], den[0]
    rn, rd = list(np.roots(num)), list(np.roots(den))
    keep_d = []
    for r in rd:
        match = [i for i, q in enumerate(rn) if abs(q - r) <= rtol * max(1.0, abs(r))]
        if match:
            rn.pop(match[0])
        else:
            keep_d.append(r)
    return (np.atleast_1d(kn / kd * np.real(np.poly(rn))),
            np.atleast_1d(np.real(np.poly(keep_d))))
