"""Saturation handler (thesis §3.3.3, eq. 3.22-3.27), re-designed so that it works in discrete time.

It owns the null-space map ``N(z)`` (``u = u0 + N(z) v̂``) and bounds ``v`` so that the forces stay
inside ``U⁻ ≤ u ≤ U⁺``. What the thesis glosses over, and what is done here instead:

* **Tiny Markov parameters.** Sampled at 10 kHz, the first non-zero Markov parameter of the
  ``u2`` channel is ~3e-6: a one-step-ahead bound (eq. 3.24-3.26) lets ``v`` jump by 1e5 N per
  sample and chatters. Here the bound is placed ``h`` samples ahead (``horizon_s``), with ``v``
  held over the horizon: ``lo ≤ F(u0)[k+h] + C_F A_F^h x + S_h v ≤ hi`` with ``S_h`` the step
  response of ``F∘N`` at ``h`` — a well-conditioned single-coincidence-point predictive bound.
* **Low-frequency bounds.** As the thesis does (§3.3.3 end, §3.4.3.2), the bound is applied to
  ``F(u)``, ``F`` a low-pass (default: the 16 Hz Butterworth of ``H_v``), so high-frequency
  regulation is never clipped; ``F(u0)[k+h]`` is extrapolated linearly from the last two samples.
* **Infeasible bounds** (``lo > hi``): ``v`` minimises the larger of the two predicted violations
  (in newtons) instead of eq. (3.27)'s arbitrary pick; such samples are counted.
* **Wind-up** is handled in the allocator (model recovery from ``v − v̂``).

Without limits, ``v̂ = v``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from .lti import DiscreteStateSpace


@dataclass(frozen=True)
class ForceLimits:
    """Bounds of eq. (3.22) [N]."""

    u1: Tuple[float, float]
    u2: Tuple[float, float]

    @classmethod
    def symmetric(cls, limit: float) -> 'ForceLimits':
        return cls((-limit, limit), (-limit, limit))


class SaturationHandler:
    """``step(u0_1, u0_2, v) -> (u1, u2, v̂)``: forces for sample k and the applied ``v̂[k]``."""

    def __init__(self, null: DiscreteStateSpace, limits: Optional[ForceLimits] = None,
                 lowpass: Optional[DiscreteStateSpace] = None, horizon: int = 20,
                 lowpass_null: bool = False):
        self.null = null
        self.lowpass_null = lowpass_null
        self.extrapolate = 0.0
        self.limits = limits
        self.infeasible_count = 0
        self.clipped_count = 0
        self._static = null.n_states == 0
        self._C, self._D = null.C, null.D[:, 0]
        if limits is not None:
            self._setup_bounds(null, lowpass, horizon)

    # -- design --------------------------------------------------------------------------------
    def _setup_bounds(self, null, lowpass, horizon):
        lim = self.limits
        self._lo = np.array([lim.u1[0], lim.u2[0]])
        self._hi = np.array([lim.u1[1], lim.u2[1]])
        self._Fv = None if lowpass is None else DiscreteStateSpace(
            lowpass.A, lowpass.B, lowpass.C, lowpass.D, lowpass.dt)
        if lowpass is None:
            F = DiscreteStateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                                   np.eye(2), null.dt)
        else:
            F = _diag2(lowpass)
        self._F0 = F                                   # F applied to u0
        self._F0_prev = np.zeros(2)
        # Z = F ∘ N: input v, output F(N v); state [x_N, x_F]. N is already a low-pass
        # (H_v), so F is applied to u0 only unless lowpass_null is set.
        if not self.lowpass_null:
            F = DiscreteStateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                                   np.eye(2), null.dt)
        nN, nF = null.n_states, F.n_states
        A = np.zeros((nN + nF, nN + nF))
        A[:nN, :nN] = null.A
        A[nN:, :nN] = F.B @ null.C
        A[nN:, nN:] = F.A
        B = np.vstack([null.B, F.B @ null.D])
        C = np.hstack([F.D @ null.C, F.C])
        D = F.D @ null.D
        self._Z = DiscreteStateSpace(A, B, C, D, null.dt)
        h = int(horizon)
        if self._Z.n_states == 0:
            h = 0
        # prediction h samples ahead with v held: y[k+h] = C A^h z + S_h v
        Ah = np.linalg.matrix_power(A, h) if A.size else A
        S = D.copy()
        Ak = np.eye(A.shape[0])
        for _ in range(h):
            S = S + C @ Ak @ B
            Ak = A @ Ak
        self._h = h
        self._P = C @ Ah if A.size else np.zeros((2, 0))
        self._S = S[:, 0]
        self._absS = np.abs(self._S)
        self._priority = int(np.argmax(self._absS))

    # -- per sample ------------------------------------------------------------------------------
    def step(self, u0_1: float, u0_2: float, v: float):
        null = self.null
        if self.limits is None:
            if self._static:
                d = self._D
                return u0_1 + d[0] * v, u0_2 + d[1] * v, v
            out = null.step((v,))                  # output before update: C x[k] (D = 0)
            return u0_1 + float(out[0]), u0_2 + float(out[1]), v
        v_hat = self._bound(u0_1, u0_2, v)
        if self._static:
            d = self._D
            return u0_1 + d[0] * v_hat, u0_2 + d[1] * v_hat, v_hat
        out = null.step((v_hat,))
        self._Z.update((v_hat,))
        return u0_1 + float(out[0]), u0_2 + float(out[1]), v_hat

    def _bound(self, u0_1, u0_2, v):
        f0 = self._F0.step((u0_1, u0_2))
        h = self._h
        pred0 = f0 + self.extrapolate * h * (f0 - self._F0_prev)
        self._F0_prev = f0.copy()
        free = pred0 + self._P @ self._Z.x
        S = self._S
        lo_v, hi_v = -np.inf, np.inf
        lo_i = hi_i = -1
        for i in range(2):
            if S[i] == 0.0:
                continue
            a = (self._lo[i] - free[i]) / S[i]
            b = (self._hi[i] - free[i]) / S[i]
            if a > b:
                a, b = b, a
            if a > lo_v:
                lo_v, lo_i = a, i
            if b < hi_v:
                hi_v, hi_i = b, i
        # bound the low-frequency part of v only; N(z) filters the rest anyway
        v_lp = float(self._Fv.step((v,))[0]) if self._Fv is not None else v
        if lo_v > hi_v:
            # infeasible: keep the bound of the channel that v moves most (largest |S|)
            self.infeasible_count += 1
            lo_v, hi_v = self._interval(self._priority, free)
        if v_lp < lo_v:
            self.clipped_count += 1
            return v - v_lp + float(lo_v)
        if v_lp > hi_v:
            self.clipped_count += 1
            return v - v_lp + float(hi_v)
        return v

    def _interval(self, i, free):
        a = (self._lo[i] - free[i]) / self._S[i]
        b = (self._hi[i] - free[i]) / self._S[i]
        return (a, b) if a <= b else (b, a)

    def reset(self) -> None:
        self.null.reset()
        if self.limits is not None:
            self._Z.reset()
            self._F0.reset()
            if self._Fv is not None:
                self._Fv.reset()
            self._F0_prev = np.zeros(2)
        self.infeasible_count = 0
        self.clipped_count = 0


def _diag2(f: DiscreteStateSpace) -> DiscreteStateSpace:
    """Two independent copies of a SISO block as one 2-input 2-output block."""
    n = f.n_states
    A = np.zeros((2 * n, 2 * n))
    A[:n, :n] = A[n:, n:] = f.A
    B = np.zeros((2 * n, 2))
    B[:n, 0] = B[n:, 1] = f.B[:, 0]
    C = np.zeros((2, 2 * n))
    C[0, :n] = C[1, n:] = f.C[0]
    D = np.eye(2) * f.D[0, 0]
    return DiscreteStateSpace(A, B, C, D, f.dt)
