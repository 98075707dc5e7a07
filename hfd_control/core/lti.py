"""Discrete-time linear blocks with one interface: ``output``, ``update``, ``step``, ``reset``.

A block holds ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``. Matrices are built once
for a fixed sample time; the per-sample path does one matrix-vector product on a preallocated
buffer and checks nothing (inputs are validated where they enter the system).

Blocks are joined into one block, with the conventions of python-control's ``bdalg`` (states
of the first block first; checked against ``control.series`` / ``parallel`` / ``feedback`` /
``append`` / ``interconnect`` in ``test/core/test_lti.py``):

* :meth:`~DiscreteStateSpace.series` — ``self`` then ``other`` (``control.series(self, other)``);
* :meth:`~DiscreteStateSpace.parallel` — one input, outputs added;
* :meth:`~DiscreteStateSpace.feedback` — ``other`` in the feedback path, sign −1 by default;
* :meth:`~DiscreteStateSpace.append` — inputs and outputs stacked (block diagonal);
* :meth:`~DiscreteStateSpace.stack_outputs` — one input, outputs stacked;
* :meth:`~DiscreteStateSpace.stack_inputs` — inputs stacked, outputs added;
* :meth:`~DiscreteStateSpace.static` — a gain ``y = D u`` (no state), e.g. a selector or a sum;
* :meth:`~DiscreteStateSpace.reorder_states` — the same block with its states permuted.

A join checks that the sample times are equal and that the signal counts fit, and raises
:class:`~.errors.ConfigError` (a ``ValueError``) naming the join, what did not match and what it
must be. The products are those of the block formulas (e.g. ``B2 C1`` of a series), nothing
else, so a join of blocks is bit-identical to the same formulas written out by hand.
"""
from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt
from scipy import signal
from scipy.linalg import matrix_balance

from .errors import ConfigError, DesignError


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
    def from_tf(cls, num: npt.ArrayLike, den: npt.ArrayLike, dt: float,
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

    @classmethod
    def static(cls, D, dt: float) -> 'DiscreteStateSpace':
        """A gain ``y[k] = D u[k]`` without state (``D``: ny × nu)."""
        D = np.atleast_2d(np.asarray(D, dtype=float))
        ny, nu = D.shape
        return cls(np.zeros((0, 0)), np.zeros((0, nu)), np.zeros((ny, 0)), D, dt)

    def copy(self) -> 'DiscreteStateSpace':
        """A fresh block with the same matrices and a zero state."""
        return DiscreteStateSpace(self.A, self.B, self.C, self.D, self.dt)

    # -- joins (python-control's bdalg conventions; states of ``self`` first) --------------------
    def series(self, other: 'DiscreteStateSpace') -> 'DiscreteStateSpace':
        """``self`` then ``other``: ``y = other(self(u))`` (``control.series(self, other)``).

        .. math:: A = \\begin{bmatrix} A_1 & 0 \\\\ B_2 C_1 & A_2 \\end{bmatrix},\\;
                  B = \\begin{bmatrix} B_1 \\\\ B_2 D_1 \\end{bmatrix},\\;
                  C = [D_2 C_1,\\; C_2],\\; D = D_2 D_1
        """
        _check_join('series', self, other, (0, 'outputs', 1, 'inputs'))
        n1 = self.n_states
        A = _block_diagonal(self.A, other.A)
        A[n1:, :n1] = other.B @ self.C
        B = np.vstack([self.B, other.B @ self.D])
        C = np.hstack([other.D @ self.C, other.C])
        return DiscreteStateSpace(A, B, C, other.D @ self.D, self.dt)

    def parallel(self, other: 'DiscreteStateSpace') -> 'DiscreteStateSpace':
        """One input to both, outputs added: ``y = self(u) + other(u)`` (``control.parallel``)."""
        _check_join('parallel', self, other, (0, 'inputs', 1, 'inputs'),
                    (0, 'outputs', 1, 'outputs'))
        return DiscreteStateSpace(_block_diagonal(self.A, other.A), np.vstack([self.B, other.B]),
                                  np.hstack([self.C, other.C]), self.D + other.D, self.dt)

    def feedback(self, other: Optional['DiscreteStateSpace'] = None,
                 sign: float = -1.0) -> 'DiscreteStateSpace':
        """``y = self(u + sign · other(y))`` (``control.feedback(self, other, sign)``);
        ``other`` None: unit feedback ``y → u`` (``self`` square).

        With feedthrough the loop is solved algebraically, ``E = (I − sign D2 D1)⁻¹``; a singular
        ``I − sign D2 D1`` (an ill-posed algebraic loop) raises :class:`~.errors.DesignError`.
        """
        if other is None:
            other = DiscreteStateSpace.static(np.eye(self.n_outputs), self.dt)
        _check_join('feedback', self, other, (0, 'outputs', 1, 'inputs'),
                    (1, 'outputs', 0, 'inputs'), names=('forward', 'feedback'))
        A1, B1, C1, D1 = self.A, self.B, self.C, self.D
        A2, B2, C2, D2 = other.A, other.B, other.C, other.D
        F = np.eye(self.n_inputs) - sign * D2 @ D1
        if np.linalg.matrix_rank(F) < self.n_inputs:
            raise DesignError('feedback: I - sign D2 D1 is singular (an algebraic loop without '
                              'a solution); the loop needs a strictly proper block or '
                              'feedthroughs whose product is not the identity')
        E_D2, E_C2 = np.hsplit(np.linalg.solve(F, np.hstack([D2, C2])), [other.n_inputs])
        T1 = np.eye(self.n_outputs) + sign * D1 @ E_D2
        T2 = np.eye(self.n_inputs) + sign * E_D2 @ D1
        A = np.block([[A1 + sign * B1 @ E_D2 @ C1, sign * B1 @ E_C2],
                      [B2 @ T1 @ C1, A2 + sign * B2 @ D1 @ E_C2]])
        B = np.vstack([B1 @ T2, B2 @ D1 @ T2])
        C = np.hstack([T1 @ C1, sign * D1 @ E_C2])
        return DiscreteStateSpace(A, B, C, D1 @ T2, self.dt)

    def append(self, other: 'DiscreteStateSpace') -> 'DiscreteStateSpace':
        """Side by side: inputs ``[u1; u2]``, outputs ``[y1; y2]`` (``control.append``)."""
        _check_join('append', self, other)
        return DiscreteStateSpace(_block_diagonal(self.A, other.A),
                                  _block_diagonal(self.B, other.B),
                                  _block_diagonal(self.C, other.C),
                                  _block_diagonal(self.D, other.D), self.dt)

    def stack_outputs(self, other: 'DiscreteStateSpace') -> 'DiscreteStateSpace':
        """One input to both, outputs stacked: ``[self(u); other(u)]``."""
        _check_join('stack_outputs', self, other, (0, 'inputs', 1, 'inputs'))
        return DiscreteStateSpace(_block_diagonal(self.A, other.A), np.vstack([self.B, other.B]),
                                  _block_diagonal(self.C, other.C),
                                  np.vstack([self.D, other.D]), self.dt)

    def stack_inputs(self, other: 'DiscreteStateSpace') -> 'DiscreteStateSpace':
        """Inputs stacked, outputs added: ``self(u1) + other(u2)`` for ``[u1; u2]``."""
        _check_join('stack_inputs', self, other, (0, 'outputs', 1, 'outputs'))
        return DiscreteStateSpace(_block_diagonal(self.A, other.A),
                                  _block_diagonal(self.B, other.B),
                                  np.hstack([self.C, other.C]), np.hstack([self.D, other.D]),
                                  self.dt)

    def reorder_states(self, order: npt.ArrayLike) -> 'DiscreteStateSpace':
        """The same block with the states ``x_new = x[order]`` (a permutation; exact)."""
        idx = np.asarray(order, dtype=int)
        if sorted(idx.tolist()) != list(range(self.n_states)):
            raise ConfigError(f'reorder_states: order must be a permutation of 0..'
                              f'{self.n_states - 1}, got {idx.tolist()}')
        return DiscreteStateSpace(self.A[np.ix_(idx, idx)], self.B[idx], self.C[:, idx],
                                  self.D, self.dt)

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

    def free_response(self, offsets: npt.ArrayLike) -> np.ndarray:
        """Rows ``C A^j`` for each ``j`` in ``offsets`` (≥ 0), stacked per output:
        ``(ny · len(offsets), nx)``, so ``free_response(js) @ x`` is the output ``j`` samples
        after state ``x`` with zero input, output 0 at every offset first."""
        js = np.asarray(offsets, dtype=int)
        rows = np.empty((len(js), self.n_outputs, self.n_states))
        Ak, k = np.eye(self.n_states), 0
        for i in np.argsort(js, kind='stable'):
            while k < js[i]:
                Ak, k = self.A @ Ak, k + 1
            rows[i] = self.C @ Ak
        return rows.transpose(1, 0, 2).reshape(self.n_outputs * len(js), self.n_states)

    def freqresp(self, w: np.ndarray) -> np.ndarray:
        """Frequency response at ``w`` [rad/s], shape (len(w), ny, nu)."""
        z = np.exp(1j * np.asarray(w) * self.dt)
        eye = np.eye(self.n_states)
        return np.array([self.C @ np.linalg.solve(zi * eye - self.A, self.B) + self.D
                         for zi in z])

    def dcgain(self) -> np.ndarray:
        """Gain at z = 1."""
        return self.C @ np.linalg.solve(np.eye(self.n_states) - self.A, self.B) + self.D


def _check_join(op: str, first: DiscreteStateSpace, second: DiscreteStateSpace,
                *pairs: Tuple[int, str, int, str], names: Tuple[str, str] = ('first', 'second')
                ) -> None:
    """Raise :class:`ConfigError` unless both blocks share one sample time and each pair
    ``(i, 'inputs' | 'outputs', j, ...)`` of signal counts of block ``i`` and ``j`` (0: first,
    1: second) match."""
    if not isinstance(second, DiscreteStateSpace):
        raise ConfigError(f'{op}: the {names[1]} block must be a DiscreteStateSpace, got '
                          f'{type(second).__name__}')
    if first.dt != second.dt:
        raise ConfigError(f'{op}: sample times differ ({first.dt!r} s and {second.dt!r} s); '
                          'blocks joined must share one dt')
    blocks = (first, second)
    for i, what_i, j, what_j in pairs:
        n_i, n_j = getattr(blocks[i], 'n_' + what_i), getattr(blocks[j], 'n_' + what_j)
        if n_i != n_j:
            raise ConfigError(f"{op}: the {names[i]} block's {what_i} ({n_i}) must match the "
                              f"{names[j]} block's {what_j} ({n_j})")


def _block_diagonal(M1: np.ndarray, M2: np.ndarray) -> np.ndarray:
    """``[[M1, 0], [0, M2]]`` (any shapes, empty ones included)."""
    out = np.zeros((M1.shape[0] + M2.shape[0], M1.shape[1] + M2.shape[1]))
    out[:M1.shape[0], :M1.shape[1]] = M1
    out[M1.shape[0]:, M1.shape[1]:] = M2
    return out


def tf_to_ss(num_in: npt.ArrayLike, den_in: npt.ArrayLike):
    """Realise a proper SISO ``num/den`` and balance it (scipy's companion form is badly scaled
    for the coefficients of this machine, which span 1e-5 to 1e13)."""
    num = np.trim_zeros(np.atleast_1d(np.asarray(num_in, dtype=float)), 'f')
    den = np.trim_zeros(np.atleast_1d(np.asarray(den_in, dtype=float)), 'f')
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
