"""Discrete-time linear blocks with one interface: ``output``, ``update``, ``step``, ``reset``.

A block holds ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``. Matrices are built once
for a fixed sample time; the per-sample path does one matrix-vector product on a preallocated
buffer and checks nothing (inputs are validated where they enter the system).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy import signal
from scipy.linalg import matrix_balance

from .errors import DesignError


class DiscreteStateSpace:
    """Discrete-time state-space block ``(A, B, C, D)`` with sample time ``dt`` [s].

    The stacked matrix ``M = [[A, B], [C, D]]`` is applied to ``[x; u]`` in one product;
    ``step`` computes the output before it updates the state (python-control convention).
    """

    def __init__(self, A, B, C, D, dt: float):
        D = np.atleast_2d(np.asarray(D, dtype=float))
        A = np.asarray(A, dtype=float)
        n = int(round(np.sqrt(A.size)))
        A = A.reshape(n, n)
        B = np.asarray(B, dtype=float).reshape(n, D.shape[1])
        C = np.asarray(C, dtype=float).reshape(D.shape[0], n)
        self.A, self.B, self.C, self.D, self.dt = A, B, C, D, float(dt)
        self.n_states, self.n_inputs = B.shape
        self.n_outputs = C.shape[0]
        self._M = np.block([[A, B], [C, D]])
        self._xu = np.zeros(self.n_states + self.n_inputs)
        self._out = np.zeros(self.n_states + self.n_outputs)
        self.x = np.zeros(self.n_states)

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_continuous(cls, A, B, C, D, dt: float, method: str = 'zoh') -> 'DiscreteStateSpace':
        """Discretise a continuous state-space model (``method``: 'zoh', 'tustin', ...)."""
        Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), dt, method=method)
        return cls(Ad, Bd, Cd, Dd, dt)

    @classmethod
    def from_tf(cls, num: Sequence[float], den: Sequence[float], dt: float,
                method: str = 'zoh') -> 'DiscreteStateSpace':
        """Discretise a continuous SISO transfer function ``num(s)/den(s)`` (balanced first)."""
        A, B, C, D = tf_to_ss(num, den)
        return cls.from_continuous(A, B, C, D, dt, method)

    @classmethod
    def from_discrete_tf(cls, num: Sequence[float], den: Sequence[float],
                         dt: float) -> 'DiscreteStateSpace':
        """Realise a discrete SISO transfer function ``num(z)/den(z)``."""
        A, B, C, D = tf_to_ss(num, den)
        return cls(A, B, C, D, dt)

    def copy(self) -> 'DiscreteStateSpace':
        """A fresh block with the same matrices and a zero state."""
        return DiscreteStateSpace(self.A, self.B, self.C, self.D, self.dt)

    # -- per-sample interface -------------------------------------------------------------
    def output(self, u) -> np.ndarray:
        """Output ``y[k]`` for input ``u[k]``; the state does not change."""
        return self.C @ self.x + self.D @ np.asarray(u, dtype=float).reshape(-1)

    def update(self, u) -> None:
        """Advance the state to ``k+1`` with input ``u[k]``."""
        self.x = self.A @ self.x + self.B @ np.asarray(u, dtype=float).reshape(-1)

    def step(self, u) -> np.ndarray:
        """Output ``y[k]``, then advance the state (one stacked product)."""
        n = self.n_states
        xu = self._xu
        xu[:n] = self.x
        xu[n:] = u
        out = np.dot(self._M, xu, out=self._out)
        self.x = out[:n].copy()
        return out[n:]

    def reset(self, x0=None) -> None:
        """Reset the state to zero (or to ``x0``)."""
        self.x = np.zeros(self.n_states) if x0 is None else np.asarray(x0, dtype=float).copy()

    # -- analysis ---------------------------------------------------------------------------
    def markov(self, count: int) -> np.ndarray:
        """Markov parameters ``D, CB, CAB, ...`` (``count`` of them), shape (count, ny, nu)."""
        out = [self.D.copy()]
        Ak_B = self.B.copy()
        for _ in range(count - 1):
            out.append(self.C @ Ak_B)
            Ak_B = self.A @ Ak_B
        return np.array(out)

    def free_response(self, offsets: Sequence[int]) -> np.ndarray:
        """Rows ``C A^j`` for each ``j`` in ``offsets`` (≥ 0), stacked per output:
        ``(ny · len(offsets), nx)``, so ``free_response(js) @ x`` is the output ``j`` samples
        after state ``x`` with zero input, output 0 at every offset first."""
        offsets = np.asarray(offsets, dtype=int)
        rows = np.empty((len(offsets), self.n_outputs, self.n_states))
        Ak, k = np.eye(self.n_states), 0
        for i in np.argsort(offsets, kind='stable'):
            while k < offsets[i]:
                Ak, k = self.A @ Ak, k + 1
            rows[i] = self.C @ Ak
        return rows.transpose(1, 0, 2).reshape(self.n_outputs * len(offsets), self.n_states)

    def freqresp(self, w: np.ndarray) -> np.ndarray:
        """Frequency response at ``w`` [rad/s], shape (len(w), ny, nu)."""
        z = np.exp(1j * np.asarray(w) * self.dt)
        eye = np.eye(self.n_states)
        return np.array([self.C @ np.linalg.solve(zi * eye - self.A, self.B) + self.D
                         for zi in z])

    def dcgain(self) -> np.ndarray:
        """Gain at z = 1."""
        return self.C @ np.linalg.solve(np.eye(self.n_states) - self.A, self.B) + self.D


def tf_to_ss(num: Sequence[float], den: Sequence[float]):
    """Realise a proper SISO ``num/den`` and balance it (scipy's companion form is badly scaled
    for the coefficients of this machine, which span 1e-5 to 1e13)."""
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), 'f')
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), 'f')
    if len(num) > len(den):
        raise DesignError(f'transfer function is improper: numerator degree {len(num) - 1} > '
                          f'denominator degree {len(den) - 1}')
    A, B, C, D = signal.tf2ss(num, den)
    if A.size:
        T = _balance_transform(A, B, C)
        Ti = np.linalg.inv(T)
        A, B, C = Ti @ A @ T, Ti @ B, C @ T
    return A, B, C, D


def _balance_transform(A, B, C):
    """Diagonal similarity that equalises row/column norms of ``[[A, B], [C, 0]]``."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = np.abs(A)
    M[:n, n] = np.abs(B[:, 0])
    M[n, :n] = np.abs(C[0])
    _, (scale, _) = matrix_balance(M, permute=False, separate=True)
    return np.diag(scale[:n] / scale[n])


def poly_mirror(p: np.ndarray) -> np.ndarray:
    """Coefficients of ``p(-s)``."""
    p = np.asarray(p, dtype=float)
    n = len(p) - 1
    return p * np.array([(-1.0) ** (n - i) for i in range(n + 1)])
