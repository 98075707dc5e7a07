"""Polynomial matrices as coefficient arrays (thesis §4.2: ``N``, ``D``, ``Π``, ``Ψ``).

A polynomial matrix ``P(s)`` with ``r`` rows and ``c`` columns is an array of shape
``(r, c, L)``: entry ``P[i, j]`` is a numpy coefficient vector, highest power first (as
``np.polyval``), all entries padded to the same length ``L``. ``P*`` (the adjoint of
eq. 4.11) is ``P(−s)ᵀ``.
"""
from __future__ import annotations

from typing import Any, List

import numpy as np


def as_polymat(P) -> np.ndarray:
    """A 3-D float array ``(rows, cols, L)``; a 2-D constant matrix gets ``L = 1``."""
    P = np.asarray(P, dtype=float)
    if P.ndim == 2:
        P = P[:, :, None]
    if P.ndim != 3:
        raise ValueError(f'a polynomial matrix must be a 3-D array (rows, cols, coefficients), '
                         f'got shape {P.shape}')
    return P


def trim(P, tol: float = 0.0) -> np.ndarray:
    """Drop leading coefficient slices whose entries are all ``<= tol`` in magnitude."""
    P = as_polymat(P)
    keep = 0
    while keep < P.shape[2] - 1 and np.all(np.abs(P[:, :, keep]) <= tol):
        keep += 1
    return P[:, :, keep:]


def pad(P, length: int) -> np.ndarray:
    """Left-pad with zero coefficients to ``length``."""
    P = as_polymat(P)
    if P.shape[2] >= length:
        return P
    out = np.zeros(P.shape[:2] + (length,))
    out[:, :, length - P.shape[2]:] = P
    return out


def mul(P, Q) -> np.ndarray:
    """Product ``P(s) Q(s)``."""
    P, Q = as_polymat(P), as_polymat(Q)
    if P.shape[1] != Q.shape[0]:
        raise ValueError(f'cannot multiply {P.shape[0]}x{P.shape[1]} by '
                         f'{Q.shape[0]}x{Q.shape[1]} polynomial matrices')
    out = np.zeros((P.shape[0], Q.shape[1], P.shape[2] + Q.shape[2] - 1))
    for a in range(P.shape[2]):
        for b in range(Q.shape[2]):
            out[:, :, a + b] += P[:, :, a] @ Q[:, :, b]
    return out


def mirror(P) -> np.ndarray:
    """``P(−s)``."""
    P = as_polymat(P)
    L = P.shape[2]
    signs = np.array([(-1.0) ** (L - 1 - i) for i in range(L)])
    return P * signs


def adjoint(P) -> np.ndarray:
    """``P*(s) = P(−s)ᵀ`` (eq. 4.11)."""
    return mirror(P).transpose(1, 0, 2)


def evaluate(P, s) -> np.ndarray:
    """``P(s)`` at a complex scalar ``s``."""
    P = as_polymat(P)
    powers = np.asarray(s, dtype=complex) ** np.arange(P.shape[2] - 1, -1, -1)
    return P @ powers


def entry_degree(p, tol: float = 0.0) -> int:
    """Degree of one coefficient vector (−1 for the zero polynomial)."""
    nz = np.flatnonzero(np.abs(p) > tol)
    return -1 if nz.size == 0 else len(p) - 1 - int(nz[0])


def col_degrees(P, tol: float = 0.0) -> np.ndarray:
    """Column degrees (−1 for a zero column)."""
    P = as_polymat(P)
    return np.array([max(entry_degree(P[i, j], tol) for i in range(P.shape[0]))
                     for j in range(P.shape[1])])


def col_leading(P, degrees=None) -> np.ndarray:
    """Leading column coefficient matrix: column ``j`` holds the coefficients of
    ``s^{d_j}``."""
    P = as_polymat(P)
    d = col_degrees(P) if degrees is None else degrees
    L = P.shape[2]
    return np.column_stack([P[:, j, L - 1 - d[j]] if d[j] >= 0 else np.zeros(P.shape[0])
                            for j in range(P.shape[1])])


def row_leading(P, degrees=None) -> np.ndarray:
    """Leading row coefficient matrix (row ``i`` holds the coefficients of ``s^{r_i}``)."""
    return col_leading(as_polymat(P).transpose(1, 0, 2), degrees).T


def det(P) -> np.ndarray:
    """Determinant of a square polynomial matrix (Laplace expansion; small sizes)."""
    P = as_polymat(P)
    n = P.shape[0]
    if P.shape[1] != n:
        raise ValueError(f'det needs a square matrix, got {P.shape[0]}x{P.shape[1]}')
    if n == 1:
        return np.trim_zeros(P[0, 0], 'f') if np.any(P[0, 0]) else np.zeros(1)
    out = np.zeros(1)
    for j in range(n):
        minor = np.delete(np.delete(P, 0, axis=0), j, axis=1)
        term = np.polymul(P[0, j], det(minor)) * (-1.0) ** j
        out = np.polyadd(out, term)
    return out


def adjugate(P) -> np.ndarray:
    """Adjugate ``adj(P)`` with ``P adj(P) = det(P) I``."""
    P = as_polymat(P)
    n = P.shape[0]
    if n == 1:
        return np.ones((1, 1, 1))
    entries: List[List[Any]] = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(n):
            minor = np.delete(np.delete(P, i, axis=0), j, axis=1)
            entries[j][i] = det(minor) * (-1.0) ** (i + j)
    L = max(len(e) for row in entries for e in row)
    out = np.zeros((n, n, L))
    for i in range(n):
        for j in range(n):
            out[i, j, L - len(entries[i][j]):] = entries[i][j]
    return out
