"""Forecast of the low-passed unconstrained forces ``F(u0 + N v)`` over a receding horizon.

The saturation handler's correction reaches ``F(u)`` through ``N`` and ``F`` (both 16 Hz, third
order), so it must act before a low-passed force crosses its limit. Over the next milliseconds
most of ``F(u0 + N v)`` is already *in the pipeline*: the states of the null-space
map ``N`` (driven by ``v``) and of ``F`` (driven by ``u0 + N v``) are known exactly, and their free
response is computed from the model. What is left — the response to the inputs still to come —
is estimated by a linear least-squares (Wiener) predictor from the newest inputs::

    F(u)[k+j] ≈ Φ_j x_S[k+1] + c_jᵀ [w[k], w[k−l1], ..., 1],   w = (u0_1, u0_2, v),

``x_S[k+1]`` the pipeline state after sample k. The coefficients ``c_j`` are fitted once, at
design time, on an unconstrained calibration run of the same loop with an *independent* noise
seed. Measured at 10 kHz on the reference scenario (disturbance window, seed 0), the error of
the low-passed screw force is 1.3 N (std) 5 ms ahead, 14 N at 10 ms, 38 N at 20 ms, against
8.5 N at 5 ms for a DC + ramp + 10 Hz Kalman forecast of the low-passed force itself: ``v``
carries a broadband 50-100 Hz component whose continuation dominates the response to future
inputs, and it is predictable from its newest samples, not from a harmonic model. The handler
re-plans every millisecond, so the first milliseconds are what count.
"""
from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np

from .errors import DesignError
from .lti import DiscreteStateSpace


def applied_forces(null: DiscreteStateSpace) -> DiscreteStateSpace:
    """``w = (u0_1, u0_2, v) → u = u0 + N v`` (states ``x_N``)."""
    return DiscreteStateSpace.static(np.eye(2), null.dt).stack_inputs(null)


def pipeline(null: DiscreteStateSpace, lowpass2: DiscreteStateSpace) -> DiscreteStateSpace:
    """``w = (u0_1, u0_2, v) → F(u0 + N v)`` as one block (states ``[x_N; x_F]``);
    ``lowpass2`` is ``F`` on both channels (2 in, 2 out)."""
    return applied_forces(null).series(lowpass2)


class PipelineForecaster:
    """``forecast() -> (2, J)``: ``F(u0 + N v)`` at ``k + grid`` for the newest sample ``k``.

    ``grid``: forecast offsets [samples, ≥ 1]; ``lags``: input lags used as features
    [samples, ≥ 0]. Call :meth:`fit` with a calibration run before :meth:`forecast`.
    """

    def __init__(self, null: DiscreteStateSpace, lowpass2: DiscreteStateSpace,
                 grid: Sequence[int], lags: Sequence[int] = (0,)):
        self.grid = np.asarray(grid, dtype=int)
        if self.grid.size == 0 or self.grid.min() < 1:
            raise DesignError('forecast offsets must be >= 1 sample')
        self.lags = np.array(sorted(set(int(x) for x in lags)), dtype=int)
        if self.lags.size and self.lags.min() < 0:
            raise DesignError('forecast input lags must be >= 0 samples')
        self.S = pipeline(null, lowpass2)
        S = self.S
        # Φ_j = C A^(j−1): the free response from the state after sample k
        self._Phi = S.free_response(self.grid - 1)
        self.n_features = 3 * len(self.lags) + 1
        self._coef = None                               # (2J, n_features) once fitted
        self._hist = np.zeros((int(self.lags.max()) + 1 if self.lags.size else 1, 3))
        self._pos = 0
        # training residual per channel [N]
        self.fit_rms: Optional[Tuple[float, float]] = None

    @property
    def fitted(self) -> bool:
        return self._coef is not None

    # -- per sample -----------------------------------------------------------------------------
    def update(self, w) -> None:
        """Advance with the inputs ``w = (u0_1, u0_2, v)`` of sample k."""
        self._pos = (self._pos + 1) % len(self._hist)
        self._hist[self._pos] = w
        self.S.update(w)

    def features(self) -> np.ndarray:
        idx = (self._pos - self.lags) % len(self._hist)
        return np.concatenate([self._hist[idx].ravel(order='F'), [1.0]])

    def forecast(self) -> np.ndarray:
        """``(2, J)`` forecast after :meth:`update` of sample k."""
        if self._coef is None:
            raise DesignError('the force forecast is not calibrated: call fit() with an '
                              'unconstrained run of the same loop first')
        f = self._Phi @ self.S.x + self._coef @ self.features()
        return f.reshape(2, -1)

    def reset(self) -> None:
        self.S.reset()
        self._hist[:] = 0.0
        self._pos = 0

    # -- calibration ----------------------------------------------------------------------------
    def fit(self, u0: np.ndarray, v: np.ndarray, limit: Optional[float] = None,
            train_fraction: float = 0.0) -> None:
        """Least-squares fit of the input terms on a calibration run (``u0``: n×2, ``v``: n).

        ``train_fraction > 0`` (with ``limit``) keeps only the samples where
        ``max |F(u)| ≥ train_fraction × limit``. Measured on the reference scenario, a fit on
        the samples above half the limit forecasts 100 N at the start of the move where the
        force is 4 N (the fit extrapolates outside its samples), so the default uses them all.
        """
        w = np.column_stack([np.asarray(u0, float), np.asarray(v, float)])
        n = len(w)
        jmax = int(self.grid.max())
        if n <= jmax + len(self._hist) + 10:
            raise DesignError(f'calibration run too short: {n} samples for a '
                              f'{jmax}-sample forecast horizon')
        S = self.S.copy()
        x_after = np.empty((n, S.n_states))
        y = np.empty((n, 2))
        for k in range(n):
            y[k] = S.step(w[k])
            x_after[k] = S.x
        ks = np.arange(len(self._hist), n - jmax)
        if limit is not None:
            ks = ks[np.max(np.abs(y[ks]), axis=1) >= train_fraction * limit]
        if len(ks) < 10 * self.n_features:
            raise DesignError(f'calibration run has {len(ks)} samples with |F(u)| >= '
                              f'{train_fraction} x limit; need >= {10 * self.n_features}')
        X = np.column_stack([w[ks[:, None] - self.lags[None, :], i] for i in range(3)]
                            + [np.ones(len(ks))])
        target = np.hstack([y[ks[:, None] + self.grid[None, :], c] for c in (0, 1)])
        Y = target - x_after[ks] @ self._Phi.T
        coef, *_ = np.linalg.lstsq(X, Y, rcond=None)
        self._coef = coef.T
        resid = Y - X @ coef
        J = len(self.grid)
        self.fit_rms = (float(np.sqrt(np.mean(resid[:, :J] ** 2))),
                        float(np.sqrt(np.mean(resid[:, J:] ** 2))))
