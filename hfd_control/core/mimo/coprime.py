"""Right-coprime matrix fraction ``G_p⁻¹ G_r = N D⁻¹`` of an over-actuated plant (eq. 4.10).

``G_p N = G_r D`` is ``G [N; −D] = 0``: the columns of ``X = [N; −D]`` are a polynomial basis of
the right null space of ``G``. A *minimal* basis (Forney) is irreducible — ``X(s)`` has full
column rank for every ``s`` — so ``N`` and ``D`` are right coprime, and ``D`` is nonsingular
whenever ``G_p`` (the first ``n_y`` inputs, eq. 4.3) is. It is found degree by degree from the
null spaces of block-Toeplitz matrices of the numerator matrix of ``G`` (any ``n_u``, ``n_y``,
any common denominator).

``N`` and ``D`` are unique up to a unimodular ``U`` (``N U``, ``D U``); we fix ``U`` by bringing
``D`` to column Popov form (each column has a monic pivot entry of the column's degree, the last
row attaining it, and every other entry of a pivot row has lower degree) — the form of the
thesis' eq. (4.33). ``β_p`` and ``β_r`` do not depend on ``U`` (only on the orthogonal freedom
of the spectral factor), ``Ψ`` does (``Ψ → U* Ψ``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from . import polymat as pm


@dataclass(frozen=True)
class CoprimeFraction:
    """``G_p⁻¹ G_r = N D⁻¹`` (eq. 4.10) with the unimodular ``U`` from the minimal basis."""

    N: np.ndarray        # (n_y, n_r, L) polynomial matrix
    D: np.ndarray        # (n_r, n_r, L) polynomial matrix, column Popov form
    basis: np.ndarray    # minimal basis X0 = [N0; −D0] (column reduced) before normalisation
    U: np.ndarray        # unimodular (n_r, n_r, L): [N; −D] = X0 U

    @property
    def X(self) -> np.ndarray:
        """``[N; −D]`` stacked, ``(n_u, n_r, L)``."""
        L = max(self.N.shape[2], self.D.shape[2])
        return np.concatenate([pm.pad(self.N, L), -pm.pad(self.D, L)], axis=0)


def numerator_matrix(A, B, C, D):
    """``G(s) = C (sI − A)⁻¹ B + D = N_G(s) / d(s)`` with ``d = det(sI − A)``.

    Entry ``(i, j)``: ``det(sI − A + b_j c_i) − det(sI − A) + D_ij det(sI − A)`` (matrix
    determinant lemma). Returns ``(N_G, d)``, ``N_G`` of shape ``(n_y, n_u, n + 1)``.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    n = A.shape[0]
    den = np.poly(A) if n else np.ones(1)
    out = np.zeros((C.shape[0], B.shape[1], n + 1))
    for i in range(C.shape[0]):
        for j in range(B.shape[1]):
            num = np.poly(A - np.outer(B[:, j], C[i])) - den if n else np.zeros(1)
            out[i, j] = num + D[i, j] * den
    return out, den


def _toeplitz(G_low: np.ndarray, k: int) -> np.ndarray:
    """Block Toeplitz map from coefficients (lowest first) of a degree-k vector to those of
    ``N_G x``."""
    dg = G_low.shape[0] - 1
    ny, nu = G_low.shape[1:]
    T = np.zeros((ny * (dg + k + 1), nu * (k + 1)))
    for i in range(k + 1):
        for m in range(dg + 1):
            T[(i + m) * ny:(i + m + 1) * ny, i * nu:(i + 1) * nu] = G_low[m]
    return T


def minimal_null_basis(NG, rtol: float = 1e-9, max_degree: int | None = None) -> np.ndarray:
    """Minimal polynomial basis of the right null space of ``N_G(s)`` (``n_y × n_u``, normal
    rank ``n_y``): ``n_u − n_y`` columns of minimal degrees, as ``(n_u, n_r, L)``.

    Frequency scaling ``s = σ ŝ`` and row/column scaling keep the Toeplitz SVD conditioned
    when coefficients span many decades (the HFD's span 1e2..1e7).
    """
    NG = pm.trim(np.asarray(NG, dtype=float))
    ny, nu, L = NG.shape
    nr = nu - ny
    if nr < 1:
        raise DesignError(f'the plant needs more inputs than outputs (n_u > n_y) to be '
                          f'over-actuated, got n_u = {nu}, n_y = {ny}')
    dg = L - 1
    # scaling: σ from the entries' roots, then rows and columns to unit max coefficient
    roots = np.concatenate([np.roots(np.trim_zeros(NG[i, j], 'f'))
                            for i in range(ny) for j in range(nu)
                            if len(np.trim_zeros(NG[i, j], 'f')) > 1] or [np.ones(1)])
    roots = np.abs(roots[np.abs(roots) > 0])
    sigma = float(np.exp(np.mean(np.log(roots)))) if roots.size else 1.0
    powers = sigma ** np.arange(dg, -1, -1)
    G = NG * powers
    row = np.max(np.abs(G), axis=(1, 2))
    col = np.max(np.abs(G / row[:, None, None]), axis=(0, 2))
    if np.any(row == 0) or np.any(col == 0):
        raise DesignError('the numerator matrix has a zero row or column')
    G = G / row[:, None, None] / col[None, :, None]
    G_low = G[:, :, ::-1].transpose(2, 0, 1)            # (dg+1, ny, nu), lowest power first
    basis: list[np.ndarray] = []                         # each (k+1, nu), lowest first
    kmax = max_degree if max_degree is not None else dg * nu + 1
    for k in range(kmax + 1):
        T = _toeplitz(G_low, k)
        _, sv, Vt = np.linalg.svd(T)
        sv_full = np.zeros(T.shape[1])
        sv_full[:len(sv)] = sv
        null = Vt[sv_full <= rtol * max(sv[0], 1e-300)].T    # (nu(k+1), dim)
        shifts = []
        for b in basis:
            kb = b.shape[0] - 1
            for j in range(k - kb + 1):
                v = np.zeros((k + 1, nu))
                v[j:j + kb + 1] = b
                shifts.append(v.reshape(-1))
        need = null.shape[1] - len(shifts)
        if need > 0:
            if shifts:
                S = np.column_stack(shifts)
                Q, _ = np.linalg.qr(S)
                resid = null - Q @ (Q.T @ null)
            else:
                resid = null
            U_, _, _ = np.linalg.svd(resid, full_matrices=False)
            for c in range(min(need, nr - len(basis))):
                vec = U_[:, c].reshape(k + 1, nu)
                vec = vec / np.max(np.abs(vec))
                vec[np.abs(vec) < 1e3 * np.finfo(float).eps] = 0.0    # rounding residue
                basis.append(vec)
        if len(basis) >= nr:
            break
    if len(basis) < nr:
        raise DesignError(f'found {len(basis)} of {nr} null-space directions up to degree '
                          f'{kmax}: the numerator matrix is rank deficient or badly scaled')
    Lx = max(b.shape[0] for b in basis)
    X = np.zeros((nu, nr, Lx))
    for j, b in enumerate(basis):
        kb = b.shape[0] - 1
        # unscale: x(s) = diag(1/col) x̂(s/σ)
        coefs = b / col[None, :] / sigma ** np.arange(kb + 1)[:, None]
        X[:, j, Lx - kb - 1:] = coefs[::-1].T
    return X


def _popov(X: np.ndarray, ny: int, tol: float, max_pass: int = 20):
    """Column operations bringing the ``D`` rows of ``X = [N; −D]`` to column Popov form.

    Returns ``(X U, U)``. Step 1 orders columns by degree and reduces each column's leading
    coefficients at the earlier pivot rows (adding ``s^k`` times earlier columns); step 2
    divides every pivot row by its pivot (subtracting polynomial multiples of the pivot's
    column). Both are repeated until nothing changes.
    """
    nu, nr, _ = X.shape
    L = X.shape[2] + 2 * nr
    Y = np.concatenate([pm.pad(X, L), pm.pad(np.eye(nr)[:, :, None], L)], axis=0)  # [X; U]
    scale = np.max(np.abs(Y))

    def dmat(Y):
        return -Y[ny:nu]

    for _ in range(max_pass):
        before = Y.copy()
        Dm = dmat(Y)
        deg = pm.col_degrees(Dm, tol * scale)
        order = np.argsort(deg, kind='stable')
        Y, deg = Y[:, order], deg[order]
        pivots: list[int] = []
        for j in range(nr):
            for i, p in zip(range(j), pivots):
                dj, di = deg[j], deg[i]
                lead = -Y[ny + p, j, L - 1 - dj] if dj >= 0 else 0.0
                if dj >= di and abs(lead) > tol * scale:
                    shift = np.zeros(dj - di + 1)
                    shift[0] = lead
                    for r in range(Y.shape[0]):
                        Y[r, j] -= pm.pad(np.polymul(shift, Y[r, i])[None, None], L)[0, 0]
            deg[j] = pm.col_degrees(dmat(Y)[:, j:j + 1], tol * scale)[0]
            lead_vec = -Y[ny:nu, j, L - 1 - deg[j]]
            rows = np.flatnonzero(np.abs(lead_vec) > tol * scale)
            p = int(rows[-1])
            Y[:, j] /= lead_vec[p]
            pivots.append(p)
        for j in range(nr):
            p = pivots[j]
            piv = np.trim_zeros(-Y[ny + p, j], 'f')
            for i in range(nr):
                if i == j:
                    continue
                entry = np.trim_zeros(-Y[ny + p, i], 'f')
                if len(entry) >= len(piv) and np.any(np.abs(entry) > tol * scale):
                    q, _ = np.polydiv(entry, piv)
                    for r in range(Y.shape[0]):
                        Y[r, i] -= pm.pad(np.polymul(q, Y[r, j])[None, None], L)[0, 0]
        Y[np.abs(Y) < 1e-14 * scale] = 0.0
        if np.allclose(Y, before, rtol=0, atol=1e-13 * scale):
            break
    Y = pm.trim(Y, 1e-13 * scale)
    return Y[:nu], Y[nu:]


def right_coprime_fraction(NG, n_y: int | None = None, rtol: float = 1e-9) -> CoprimeFraction:
    """``G_p⁻¹ G_r = N D⁻¹`` (eq. 4.10) from the numerator matrix ``N_G`` of ``G`` (the
    common denominator cancels). ``D`` is in column Popov form (see module docstring)."""
    NG = pm.as_polymat(NG)
    ny = NG.shape[0] if n_y is None else n_y
    X0 = minimal_null_basis(NG, rtol)
    ddet = pm.det(-X0[ny:])
    if np.max(np.abs(ddet)) <= 1e-10 * np.max(np.abs(X0)) ** max(1, X0.shape[1]):
        raise DesignError('G_p (the first n_y inputs) is singular: put n_y inputs that '
                          'control every output first (eq. 4.3)')
    X, U = _popov(X0, ny, tol=1e-10)
    return CoprimeFraction(N=X[:ny], D=-X[ny:], basis=X0, U=U)
