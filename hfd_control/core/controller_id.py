"""The nominal controller identified from its own data: an ARX map from (state, reference) to u0.

The controller-agnostic optimal allocator (:class:`~hfd_control.core.optimal.OptimalAllocator`
with ``forecast: agnostic``) needs ``u0``'s future over the ~5 ms decay of its LQ loop. ``u0`` is
the controller's answer to the plant state and the planned reference; a deterministic linear
controller of order ≤ ``n`` satisfies exactly

.. math:: u_0[k] = \\sum_{i=1}^{n} A_i u_0[k-i] + \\sum_{i=0}^{n} B_i e[k-i]
                   + \\sum_{i=0}^{n} C_i r[k-i],

with ``e = z_n − M r`` the error of the nominal plant state ``z_n = (z1, z2, ż1, ż2)`` [m, m/s]
against the reference ``r = (y_d, v_d, a_d)`` [m, m/s, m/s²] (``M r = (y_d, y_d, v_d, v_d)``: a
change of coordinates that keeps the regressors of a tracking loop well conditioned; ``e`` of
the *nominal* state, i.e. without the null-space motion, as a controller that tracks the
allocation sees it). The allocator measures every term, so the coefficients follow from least
squares on a window of its own data — nothing of the scenario's ``controller:`` section is read.
There is no noise on the regression's output (``u0`` is what the controller computed), so an
LTI controller of order ≤ n is found exactly once the window is exciting (the cut's noise is).

:func:`arx_loop` realises the identified map as a shift register
``x_c[k] = [u0[k−1..k−n], e[k−1..k−n], r[k−1..k−n]]`` and closes it with the plant model into
the :class:`~hfd_control.core.nominal_loop.NominalLoop` the LQ preview forecasts with; the
register itself advances from the measured ``u0``, ``e``, ``r`` (``register``), so the
forecast always starts from what the controller actually saw.
"""
from __future__ import annotations

from typing import NamedTuple, Optional, Tuple

import numpy as np

from .errors import ConfigError
from .nominal_loop import ControllerStateSpace, NominalLoop

#: e = z − M r: the reference part of the state (y_d, y_d, v_d, v_d) from r = (y_d, v_d, a_d)
REF_STATE = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
#: per-sample row of the identification data: u0 (2), e (4), r (3)
ROW = 9


class ArxLayout(NamedTuple):
    """Sizes of the ARX register of order ``n``."""

    n: int

    @property
    def n_states(self) -> int:
        """``2n + 4n + 3n``: u0, e and r lags."""
        return 9 * self.n

    @property
    def n_regressors(self) -> int:
        """The register and ``e[k]``, ``r[k]``."""
        return self.n_states + 7

    def slices(self) -> Tuple[slice, slice, slice]:
        """Register blocks of ``u0``, ``e``, ``r`` lags (lag 1 first, channels contiguous)."""
        n = self.n
        return slice(0, 2 * n), slice(2 * n, 6 * n), slice(6 * n, 9 * n)


class ArxFit(NamedTuple):
    """A least-squares fit: ``theta`` (2 × n_regressors), its RMS residual per channel [N] on
    the window and the RMS of ``u0`` there [N]."""

    theta: np.ndarray
    residual: np.ndarray
    scale: np.ndarray


def hold_theta(layout: ArxLayout) -> np.ndarray:
    """The predictor before any identification: ``u0[k] = u0[k−1]``."""
    theta = np.zeros((2, layout.n_regressors))
    theta[:, :2] = np.eye(2)
    return theta


def regressors(rows: np.ndarray, layout: ArxLayout) -> Tuple[np.ndarray, np.ndarray]:
    """``(Φ, U)`` for the targets ``k = n .. len(rows) − 1`` of the data ``rows`` (m × 9:
    u0, e, r per sample); ``Φ`` in the register order, then ``e[k]``, ``r[k]``."""
    n = layout.n
    m = len(rows)
    ks = np.arange(n, m)
    u0, e, r = rows[:, 0:2], rows[:, 2:6], rows[:, 6:9]
    cols = [u0[ks - i] for i in range(1, n + 1)]
    cols += [e[ks - i] for i in range(1, n + 1)]
    cols += [r[ks - i] for i in range(1, n + 1)]
    cols += [e[ks], r[ks]]
    return np.hstack(cols), u0[ks]


def fit_arx(rows: np.ndarray, layout: ArxLayout, rcond: float = 1e-10) -> ArxFit:
    """Least squares of ``u0[k]`` on its regressors over ``rows`` (columns scaled to unit RMS,
    singular values below ``rcond`` × the largest dropped: the minimum-norm fit where the data
    do not excite a direction)."""
    Phi, U = regressors(rows, layout)
    if len(U) < 4 * layout.n_regressors:
        raise ConfigError(f'controller identification needs >= {4 * layout.n_regressors} '
                          f'samples, got {len(U)}')
    s = np.sqrt(np.mean(Phi ** 2, axis=0))
    s[s == 0.0] = 1.0
    coef, *_ = np.linalg.lstsq(Phi / s, U, rcond=rcond)
    theta = (coef / s[:, None]).T
    res = U - Phi @ theta.T
    return ArxFit(theta, np.sqrt(np.mean(res ** 2, axis=0)),
                  np.sqrt(np.mean((U - U.mean(axis=0)) ** 2, axis=0)))


class ArxEstimator:
    """Recursive least squares of the ARX coefficients in square-root information form:
    the upper triangle ``R`` of ``[Φ | U]`` over all batches so far (each older batch weighted
    by ``forget`` per batch), updated by one QR of ``[√forget R; Φ_new | U_new]``; the fit is a
    truncated-SVD solve of ``R`` (columns scaled to unit norm, directions below ``rcond``
    dropped: the minimum-norm fit where the data do not excite a direction). Noise-free
    stretches (before and after a cut) add little information and do not erase the cut's."""

    def __init__(self, layout: ArxLayout, forget: float, rcond: float = 1e-10):
        self.layout, self.forget, self.rcond = layout, float(forget), float(rcond)
        self.reset()

    def reset(self) -> None:
        self.R: Optional[np.ndarray] = None
        self.weight = 0.0                       # effective number of samples

    def add(self, rows: np.ndarray) -> None:
        """The targets ``k = n ..`` of ``rows`` (m × 9: u0, e, r per sample)."""
        Phi, U = regressors(rows, self.layout)
        M = np.hstack([Phi, U])
        if self.R is not None:
            M = np.vstack([np.sqrt(self.forget) * self.R, M])
        self.R = np.asarray(np.linalg.qr(M, mode='r'))
        self.weight = self.forget * self.weight + len(U)

    def _information(self) -> np.ndarray:
        if self.R is None:
            raise ConfigError('controller identification: no data added yet')
        return self.R

    def fit(self) -> np.ndarray:
        """``theta`` (2 × n_regressors) of the data so far."""
        p = self.layout.n_regressors
        R = self._information()
        Rp, Ry = R[:p, :p], R[:p, p:]
        s = np.sqrt(np.sum(Rp ** 2, axis=0))
        s[s == 0.0] = 1.0
        coef, *_ = np.linalg.lstsq(Rp / s, Ry, rcond=self.rcond)
        return (coef / s[:, None]).T

    def rms(self, theta: np.ndarray) -> np.ndarray:
        """RMS one-step error [N] per channel of ``theta`` over the (weighted) data so far."""
        p = self.layout.n_regressors
        R = self._information()
        E = R[:, :p] @ theta.T - R[:, p:]
        return np.sqrt(np.sum(E ** 2, axis=0) / max(self.weight, 1.0))


def residual(rows: np.ndarray, layout: ArxLayout, theta: np.ndarray) -> np.ndarray:
    """RMS one-step prediction error [N] per channel of ``theta`` on ``rows``."""
    Phi, U = regressors(rows, layout)
    return np.sqrt(np.mean((U - Phi @ theta.T) ** 2, axis=0))


def _shift(layout: ArxLayout) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(Sh, E_u, E_e, E_r)``: ``x_c⁺ = Sh x_c + E_u u0 + E_e e + E_r r``."""
    n, nc = layout.n, layout.n_states
    Sh = np.zeros((nc, nc))
    E_u, E_e, E_r = np.zeros((nc, 2)), np.zeros((nc, 4)), np.zeros((nc, 3))
    for block, (w, E) in zip(layout.slices(), ((2, E_u), (4, E_e), (3, E_r))):
        o = block.start
        E[o:o + w] = np.eye(w)
        Sh[o + w:o + n * w, o:o + (n - 1) * w] = np.eye((n - 1) * w)
    return Sh, E_u, E_e, E_r


def arx_loop(A_p: np.ndarray, B_u: np.ndarray, b_d: np.ndarray, theta: np.ndarray,
             layout: ArxLayout):
    """The identified controller closed with the plant model ``x⁺ = A_p x + B_u u + b_d d`` as
    a :class:`~hfd_control.core.nominal_loop.NominalLoop` (``ξ = [x_plant, x_c]``), with its
    ``register`` (the shift by the *measured* ``u0``)."""
    nc = layout.n_states
    Th_c, Th_e, Th_r = theta[:, :nc], theta[:, nc:nc + 4], theta[:, nc + 4:]
    Sh, E_u, E_e, E_r = _shift(layout)
    M = REF_STATE
    C = np.hstack([Th_e, Th_c])                        # u0 = C ξ + D_r r
    D_r = Th_r - Th_e @ M
    n = 4 + nc
    A = np.zeros((n, n))
    A[:4, :4] = A_p + B_u @ Th_e
    A[:4, 4:] = B_u @ Th_c
    A[4:, :4] = E_u @ Th_e + E_e
    A[4:, 4:] = Sh + E_u @ Th_c
    B_r = np.vstack([B_u @ D_r, E_u @ D_r - E_e @ M + E_r])
    B_d = np.concatenate([b_d, np.zeros(nc)])
    register = (np.hstack([E_e, Sh]), E_r - E_e @ M, E_u)
    return NominalLoop(A, B_r, B_d, C, D_r, A_p, B_u, b_d, register)


def arx_state_space(theta: np.ndarray, layout: ArxLayout) -> ControllerStateSpace:
    """The identified map as a controller of its own: the register ``q`` advanced by its own
    output, ``q⁺ = (Sh + E_u Θ_c) q + (E_u Θ_e + E_e) z + ...``, ``u0 = Θ_c q + Θ_e z + (Θ_r −
    Θ_e M) r`` (``e = z − M r``): what :func:`arx_loop` closes with the plant, here for any plant
    model (:meth:`.NominalLoop.close`) and for a replay on logged data."""
    nc = layout.n_states
    Th_c, Th_e, Th_r = theta[:, :nc], theta[:, nc:nc + 4], theta[:, nc + 4:]
    Sh, E_u, E_e, E_r = _shift(layout)
    M = REF_STATE
    D_r = Th_r - Th_e @ M
    return ControllerStateSpace(Sh + E_u @ Th_c, E_u @ Th_e + E_e, E_u @ D_r - E_e @ M + E_r,
                                Th_c, Th_e, D_r)


def stable(loop, margin: float = 1e-6) -> bool:
    """Whether the closed loop's forecast decays (spectral radius ≤ 1 + margin; the plant's
    rigid-body pole and a held u0 sit at 1)."""
    return bool(np.max(np.abs(np.linalg.eigvals(loop.A))) <= 1.0 + margin)


def check_order(order: Optional[int]) -> int:
    if not (isinstance(order, int) and not isinstance(order, bool) and 1 <= order <= 8):
        raise ConfigError(f'allocator.optimal.controller_order must be an integer in 1..8, '
                          f'got {order!r}')
    return order
