"""Saturation handler (thesis §3.3.3, eq. 3.22-3.27), re-designed so that it works in discrete time.

It owns the null-space map ``N(z)`` (``u = u0 + N(z) v̂``) and adds to the allocator's ``v`` a
correction ``δ`` (``v̂ = v + δ``) that keeps the low-frequency forces inside
``U⁻ ≤ F(u) ≤ U⁺`` (``F``: the 16 Hz Butterworth; the thesis, too, bounds only the
low-frequency part, §3.3.3 end and §3.4.3.2). What the printed method glosses over, and what is
done here instead:

* **Tiny Markov parameters.** At 10 kHz the first non-zero Markov parameter of the ``u2``
  channel is ~3e-6, so a one-step-ahead bound (eq. 3.24-3.26) lets ``v`` jump by 1e5 N per
  sample and chatters. Here the bound is placed ``h`` samples ahead (``horizon_s``) where the
  step response ``S_h`` of ``F∘N`` is of order one: a single-coincidence-point predictive bound.
* **Noisy v.** ``v`` carries broadband feedforward that ``N`` filters out; bounding ``v`` itself
  clips that noise and biases the low-frequency forces. So only ``δ`` is bounded and held over
  the horizon; the unconstrained forces ``F(u0 + N v)`` are predicted by extrapolating their
  last samples (quadratic through the last three, ``extrapolation``).
* **Infeasible bounds** (no ``δ`` satisfies both channels): the channel that ``δ`` moves most
  (largest ``|S_h|``, the screw drive here) keeps its bound; such samples are counted.
* **Wind-up** is handled in the allocator (model recovery from ``v − v̂ = −δ``).

Known limit (README "Known gaps"): the bound holds ``F(u0 + N v) + N δ``, not ``F(u)`` itself.
Through ``F ∘ N`` a held ``δ`` reaches half its effect on the low-passed screw force only after
~30 ms, a quarter period of the 10 Hz disturbance, so individual 10 Hz peaks of ``F(u)`` cannot
be clipped causally; at ±100 N the low-passed screw force still reaches ~130 N at the onset of
the disturbance.

``δ = 0`` whenever the prediction is inside the limits, so without limits ``v̂ = v`` exactly.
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


def _copy(b: DiscreteStateSpace) -> DiscreteStateSpace:
    return DiscreteStateSpace(b.A, b.B, b.C, b.D, b.dt)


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


class SaturationHandler:
    """``step(u0_1, u0_2, v) -> (u1, u2, v̂)``: forces for sample k and the applied ``v̂[k]``."""

    def __init__(self, null: DiscreteStateSpace, limits: Optional[ForceLimits] = None,
                 lowpass: Optional[DiscreteStateSpace] = None, horizon: int = 50,
                 extrapolation: int = 2):
        self.null = null
        self.limits = limits
        self.infeasible_count = 0
        self.clipped_count = 0
        self.delta = 0.0
        self._static = null.n_states == 0
        self._D = null.D[:, 0]
        if limits is not None:
            self._setup_bounds(null, lowpass, horizon, extrapolation)

    # -- design --------------------------------------------------------------------------------
    def _setup_bounds(self, null, lowpass, horizon, extrapolation):
        lim = self.limits
        self._lo = np.array([lim.u1[0], lim.u2[0]])
        self._hi = np.array([lim.u1[1], lim.u2[1]])
        if lowpass is None:
            F = DiscreteStateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                                   np.eye(2), null.dt)
        else:
            F = _diag2(lowpass)
        self._unc = _copy(null)               # N driven by the unconstrained v
        self._F = F                           # F(u0 + N v)
        # δ -> N δ. N is itself the 16 Hz low-pass H_v; passing it through F again would add
        # F's lag and make the near coincidence point uncontrollable (S_h ~ 3e-3 at 5 ms)
        self._Z = _copy(null)
        Z = self._Z
        h = 0 if Z.n_states == 0 else max(1, int(horizon))
        # coincidence points: h (extrapolated prediction), 4h and steady state (held prediction);
        # one point alone lets the slow u2 channel drift out of bounds after the horizon
        self._h = h
        points = [h, 4 * h] if h else [0]
        P, S = [], []
        for p in points:
            Sp = Z.D[:, 0].copy()
            Ak = np.eye(Z.n_states)
            for _ in range(p):
                Sp = Sp + (Z.C @ Ak @ Z.B)[:, 0]
                Ak = Z.A @ Ak
            P.append(Z.C @ Ak)
            S.append(Sp)
        if h:
            P.append(np.zeros_like(P[0]))
            S.append(Z.dcgain()[:, 0])
        self._Ps, self._Ss = P, S
        self._S = S[0]
        self._priority = int(np.argmax(np.abs(S[0])))
        # extrapolation to k+h from y[k], y[k-h], y[k-2h] (spaced h apart: a difference of
        # neighbouring samples would amplify the noise by ~h²)
        self._w = {2: np.array([3.0, -3.0, 1.0]), 1: np.array([2.0, -1.0, 0.0]),
                   0: np.array([1.0, 0.0, 0.0])}[extrapolation]
        self._ring = np.zeros((2 * max(h, 1) + 1, 2))
        self._pos = 0

    # -- per sample ------------------------------------------------------------------------------
    def step(self, u0_1: float, u0_2: float, v: float):
        if self.limits is not None:
            v_hat = v + self._correction(u0_1, u0_2, v)
        else:
            v_hat = v
        if self._static:
            d = self._D
            return u0_1 + d[0] * v_hat, u0_2 + d[1] * v_hat, v_hat
        out = self.null.step((v_hat,))        # output before update: C x[k] (D = 0)
        return u0_1 + float(out[0]), u0_2 + float(out[1]), v_hat

    def _correction(self, u0_1, u0_2, v):
        du = self._unc.step((v,))
        f = self._F.step((u0_1 + du[0], u0_2 + du[1]))
        ring, h = self._ring, self._h
        n = len(ring)
        self._pos = p = (self._pos + 1) % n
        ring[p] = f
        hist = ring[[p, (p - h) % n, (p - 2 * h) % n]]
        x = self._Z.x
        lo_d, hi_d = -np.inf, np.inf
        prio = (-np.inf, np.inf)
        for j, (P, S) in enumerate(zip(self._Ps, self._Ss)):
            base = (self._w @ hist if j == 0 else f) + P @ x
            for i in range(2):
                if S[i] == 0.0:
                    continue
                a = (self._lo[i] - base[i]) / S[i]
                b = (self._hi[i] - base[i]) / S[i]
                if a > b:
                    a, b = b, a
                lo_d, hi_d = max(lo_d, a), min(hi_d, b)
                if i == self._priority:
                    prio = (max(prio[0], a), min(prio[1], b))
        if lo_d > hi_d:
            self.infeasible_count += 1
            lo_d, hi_d = prio if prio[0] <= prio[1] else (prio[0], prio[0])
        delta = min(max(0.0, lo_d), hi_d)
        if delta != 0.0:
            self.clipped_count += 1
        self._Z.update((delta,))
        self.delta = delta
        return delta

    def reset(self) -> None:
        self.null.reset()
        self.delta = 0.0
        if self.limits is not None:
            self._unc.reset()
            self._F.reset()
            self._Z.reset()
            self._ring[:] = 0.0
            self._pos = 0
        self.infeasible_count = 0
        self.clipped_count = 0
