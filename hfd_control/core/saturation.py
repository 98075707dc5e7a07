"""Saturation handler (thesis §3.3.3, eq. 3.22-3.27), re-designed to work in discrete time.

It owns the null-space map ``N(z)`` (``u = u0 + N(z) v̂``) and adds to the allocator's ``v`` a
correction ``δ`` (``v̂ = v + δ``) that keeps the low-frequency forces inside ``U⁻ ≤ u ≤ U⁺``.
As in the thesis (§3.3.3 end, §3.4.3.2) only the low-frequency part is bounded: the forces after
``F``, the 16 Hz Butterworth. What the printed method glosses over, and what is done instead:

* **Tiny Markov parameters.** At 10 kHz the first non-zero Markov parameter of the ``u2``
  channel is ~3e-6, so a one-step-ahead bound (eq. 3.24-3.26) lets ``v`` jump by 1e5 N per
  sample and chatters (measured: 9-17 W at ±100 N). Here a held ``δ`` is bounded at coincidence
  points ``horizons`` samples ahead (20 ms and 40 ms by default), where its step response through
  ``N`` is of order one, and at steady state — a receding-horizon bound with one decision.
* **Noisy v.** ``v`` carries broadband feedforward that ``N`` filters out; bounding ``v`` itself
  clips that noise and biases the low-frequency forces. So only ``δ`` is bounded.
* **Prediction.** The low-passed unconstrained forces ``F(u0 + N v)`` are forecast with an
  internal model of the disturbance the allocator is designed for (DC + ramp + the ω0 harmonic
  of ``W_d``), tracked by a steady-state Kalman observer (:class:`HarmonicPredictor`). At steady
  state the bound uses the model's envelope (level ± harmonic amplitude): shifting the mean
  re-assignment costs far less than clipping each 10 Hz peak — at 10 Hz, 1 N less on the screw
  drive needs ~4 N more on the linear motor (|G1/G2|), at DC only 1 N.
* **Infeasible bounds**: the screw drive's bounds win; such samples are counted.
* **Wind-up** is handled in the allocator (model recovery from ``v − v̂ = −δ``).

``δ = 0`` whenever every forecast is inside the limits, so without limits ``v̂ = v`` exactly.
Known limit: the broadband part of the forces (30 Hz noise leaking below 16 Hz) is not
predictable, so the bound is exceeded by about that amplitude (~14 N at ±100 N; README).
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


class HarmonicPredictor:
    """Observer of ``f = level + slope·t + a cos ω0 t + b sin ω0 t`` per channel (the internal
    model W_d already assumes: DC plus the dominant harmonic ω0), used to forecast the
    low-passed unconstrained forces ``p`` samples ahead and their steady-state envelope.

    A steady-state Kalman gain (process noise ``q``, measurement noise 1) fixes how fast the
    model follows; forecasts are ``C A^p x̂``.
    """

    def __init__(self, omega0: float, dt: float, q: float = 1e-4):
        from scipy.linalg import solve_discrete_are
        c, s_ = np.cos(omega0 * dt), np.sin(omega0 * dt)
        A = np.array([[1.0, dt, 0, 0], [0, 1.0, 0, 0], [0, 0, c, s_], [0, 0, -s_, c]])
        C = np.array([[1.0, 0, 1.0, 0]])
        Q = np.diag([q, q / dt ** 2 * 1e-4, q, q])
        P = solve_discrete_are(A.T, C.T, Q, np.eye(1))
        self.L = (A @ P @ C.T @ np.linalg.inv(C @ P @ C.T + 1.0))[:, 0]
        self.A, self.C = A, C[0]
        self.x = np.zeros((2, 4))

    def update(self, f) -> None:
        """One observer step for both channels (rows of ``x``) with the measurement ``f``."""
        x = self.x
        self.x = x @ self.A.T + np.outer(f - x @ self.C, self.L)

    def forecast(self, Ap: np.ndarray) -> np.ndarray:
        """``C A^p x̂`` for both channels; ``Ap = A^p`` precomputed."""
        return self.x @ Ap.T @ self.C

    def envelope(self):
        """Steady state ``(low, high)`` per channel: level ∓ harmonic amplitude (slope ignored)."""
        amp = np.hypot(self.x[:, 2], self.x[:, 3])
        return self.x[:, 0] - amp, self.x[:, 0] + amp

    def reset(self) -> None:
        self.x[:] = 0.0


class SaturationHandler:
    """``step(u0_1, u0_2, v) -> (u1, u2, v̂)``: forces for sample k and the applied ``v̂[k]``.

    ``limits`` None: ``v̂ = v``. ``lowpass``: the SISO filter ``F`` whose output is bounded;
    ``horizons``: coincidence points [samples]; ``omega0``: harmonic of the internal model
    [rad/s]; ``q``: its process noise (how fast the forecast follows).
    """

    def __init__(self, null: DiscreteStateSpace, limits: Optional[ForceLimits] = None,
                 lowpass: Optional[DiscreteStateSpace] = None, horizons=(200, 400),
                 omega0: float = 20 * np.pi, q: float = 1e-4):
        self.null = null
        self.limits = limits
        self.infeasible_count = 0
        self.clipped_count = 0
        self.delta = 0.0
        self._static = null.n_states == 0
        self._D = null.D[:, 0]
        if limits is not None:
            self._setup_bounds(null, lowpass, horizons, omega0, q)

    def _setup_bounds(self, null, lowpass, horizons, omega0, q):
        lim = self.limits
        self._lo = np.array([lim.u1[0], lim.u2[0]])
        self._hi = np.array([lim.u1[1], lim.u2[1]])
        if lowpass is None:
            F = DiscreteStateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                                   np.eye(2), null.dt)
        else:
            F = _diag2(lowpass)
        # u = u0 + N v + N δ: ``null`` carries the unconstrained v, ``_Z`` the correction δ
        self._F = F                      # F(u0 + N v)
        self._Z = null.copy()            # N driven by δ (N is itself the 16 Hz H_v)
        self._pred = HarmonicPredictor(omega0, null.dt, q)
        Z = self._Z
        self._points = []                # (C A^p, S_p, A_model^p)
        for p in ([] if self._static else horizons):
            S = Z.D[:, 0].copy()
            Ak = np.eye(Z.n_states)
            for _ in range(int(p)):
                S = S + (Z.C @ Ak @ Z.B)[:, 0]
                Ak = Z.A @ Ak
            self._points.append((Z.C @ Ak, S, np.linalg.matrix_power(self._pred.A, int(p))))
        self._S_dc = Z.dcgain()[:, 0]
        self._priority = 0               # the screw drive's bounds win when infeasible

    # -- per sample ------------------------------------------------------------------------------
    def step(self, u0_1: float, u0_2: float, v: float):
        if self._static:
            d = self._D
            v_hat = v if self.limits is None else \
                v + self._correction(u0_1 + d[0] * v, u0_2 + d[1] * v)
            return u0_1 + d[0] * v_hat, u0_2 + d[1] * v_hat, v_hat
        out = self.null.step((v,))            # output before update: C x[k] (D = 0)
        u1, u2 = u0_1 + float(out[0]), u0_2 + float(out[1])
        if self.limits is None:
            return u1, u2, v
        dz = self._Z.C @ self._Z.x            # N δ of the past corrections, sample k
        delta = self._correction(u1, u2)
        return u1 + float(dz[0]), u2 + float(dz[1]), v + delta

    def _correction(self, uu_1, uu_2):
        """``δ[k]`` from the unconstrained forces ``uu = u0 + N v`` [N]; advances ``_Z``."""
        f = self._F.step((uu_1, uu_2))
        pred = self._pred
        pred.update(f)
        x = self._Z.x
        cons = [(b, b, S) for b, S in
                ((pred.forecast(Am) + P @ x, S) for P, S, Am in self._points)]
        env_lo, env_hi = pred.envelope()
        cons.append((env_lo, env_hi, self._S_dc))
        lo_d, hi_d = -np.inf, np.inf
        prio_lo, prio_hi = -np.inf, np.inf
        lo, hi = self._lo, self._hi
        for base_lo, base_hi, S in cons:
            for i in (0, 1):
                s = S[i]
                if s > 0:
                    a, b = (lo[i] - base_lo[i]) / s, (hi[i] - base_hi[i]) / s
                elif s < 0:
                    a, b = (hi[i] - base_hi[i]) / s, (lo[i] - base_lo[i]) / s
                else:
                    continue
                lo_d, hi_d = max(lo_d, a), min(hi_d, b)
                if i == self._priority:
                    prio_lo, prio_hi = max(prio_lo, a), min(prio_hi, b)
        if lo_d > hi_d:
            self.infeasible_count += 1
            lo_d, hi_d = (prio_lo, prio_hi) if prio_lo <= prio_hi else (prio_lo, prio_lo)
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
            self._F.reset()
            self._Z.reset()
            self._pred.reset()
        self.infeasible_count = 0
        self.clipped_count = 0
