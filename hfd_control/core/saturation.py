"""Saturation handler (thesis §3.3.3, eq. 3.22-3.27), re-designed to work in discrete time.

It owns the null-space map ``N(z)`` (``u = u0 + N(z) v̂``) and adds to the allocator's ``v`` a
correction ``δ`` (``v̂ = v + δ``) that keeps the low-frequency forces inside ``U⁻ ≤ u ≤ U⁺``.
As in the thesis (§3.3.3 end, §3.4.3.2) only the low-frequency part is bounded: the forces after
``F``, the 16 Hz Butterworth. The printed method bounds ``v`` one sample ahead through the first
Markov parameters of ``H_v G_i`` (eq. 3.24-3.26). At 10 kHz those are ~3e-6 for ``u2``, so the
one-step bound lets ``v`` jump by 1e5 N per sample and chatters (measured: 9-17 W at ±100 N),
and any bound that acts later than ~10 ms is too late for a force that ``F`` smooths over
~30 ms. What is done instead — a small receding-horizon problem every ``period`` samples:

* **Forecast** ``F(u0 + N v)`` at the points ``k + grid`` over the horizon
  (:class:`~hfd_control.core.forecast.PipelineForecaster`: exact free response of the ``N`` and
  ``F`` states plus a least-squares predictor of the inputs still to come, calibrated once on an
  unconstrained run with an independent noise seed).
* **Decide** ``δ`` as held moves of lengths ``blocks`` (short first, longer later) minimising
  the Joule heat of the correction ``N δ`` (``objective='bound'``; ``'energy'`` minimises the
  heat of the whole low-passed force, i.e. it also re-assigns when no bound is near) subject to
  ``U⁻ + margin ≤ F(u0 + N v) + F(N δ) ≤ U⁺ − margin`` at every grid point; the bounds are soft
  (quadratic penalty ``penalty`` per N²), so an infeasible forecast gives the least violation
  instead of no answer; such solves are counted (``infeasible_count``).
* **Apply** the first move, re-solve ``period`` samples later with the new forecast.

The cost weights are the motors' ``R = diag(K_m1⁻², K_m2⁻²)`` (eq. 3.31) and the correction's
high-frequency part (``N δ − F N δ``) is charged too, so the optimiser does not buy the bound with
broadband force. **Wind-up** is handled in the allocator (model recovery from ``v − v̂ = −δ``).
With ``'bound'``, ``δ = 0`` exactly while no forecast reaches a bound and no earlier correction
is still unwinding; without limits ``v̂ = v`` exactly.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from .errors import ConfigError
from .forecast import PipelineForecaster, null_and_lowpass
from .lti import DiscreteStateSpace

OBJECTIVES = ('bound', 'energy')


@dataclass(frozen=True)
class ForceLimits:
    """Bounds of eq. (3.22) [N]."""

    u1: Tuple[float, float]
    u2: Tuple[float, float]

    @classmethod
    def symmetric(cls, limit: float) -> 'ForceLimits':
        return cls((-limit, limit), (-limit, limit))


def diag2(f: DiscreteStateSpace) -> DiscreteStateSpace:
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


@dataclass(frozen=True)
class RecedingHorizon:
    """The correction's decision structure [samples] and its cost."""

    blocks: Tuple[int, ...]            # lengths of the held moves of δ, first first
    period: int                        # samples between two solves
    grid_step: int                     # spacing of the forecast / bound / cost points
    margin: float = 1.5                # [N] the bounds are tightened by this much
    objective: str = 'bound'
    penalty: float = 1e3               # per N² of bound violation, relative to the u2 heat
    hf_weight: float = 1.0             # weight of the correction's part above F
    lags: Tuple[int, ...] = (0,)       # input lags of the forecast's features

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise ConfigError(f'saturation.objective must be one of {OBJECTIVES}, '
                              f'got {self.objective!r}')
        if not self.blocks or min(self.blocks) < 1 or self.period < 1 or self.grid_step < 1:
            raise ConfigError('saturation horizon: blocks, period and grid step must be '
                              f'>= 1 sample, got {self.blocks}, {self.period}, {self.grid_step}')
        if not (np.isfinite(self.margin) and self.margin >= 0):
            raise ConfigError(f'saturation.margin_N must be >= 0 N, got {self.margin!r}')

    @property
    def length(self) -> int:
        return int(sum(self.blocks))

    @classmethod
    def from_seconds(cls, dt: float, horizon_s: float = 0.04, period_s: float = 1e-3,
                     margin: float = 1.5, objective: str = 'bound',
                     lags_s: Sequence[float] = (0.0,)) -> 'RecedingHorizon':
        """Moves of 2p, 2p, 4p, 8p, ... samples (p = solve period) up to the horizon."""
        p = max(1, int(round(period_s / dt)))
        total = max(2 * p, int(round(horizon_s / dt)))
        blocks, b = [], 2 * p
        while sum(blocks) < total:
            blocks.append(min(b, total - sum(blocks)))
            if len(blocks) > 1:
                b *= 2
        lags = tuple(sorted({int(round(x / dt)) for x in lags_s}))
        return cls(tuple(blocks), p, p, margin, objective, lags=lags)


def _exact_step(theta, d, H, q, A, lo, hi, rho) -> float:
    """The ``α ≥ 0`` minimising the penalised objective along ``θ + α d`` (exactly).

    Along the line the objective is a convex piecewise quadratic, so its derivative is
    continuous, piecewise linear and non-decreasing: evaluate it at the sorted breakpoints where
    a bound starts or stops being violated and interpolate linearly in the bracketing piece.
    """
    r, a = A @ theta, A @ d
    e, g = r - hi, lo - r                       # violation of each bound at α = 0 (if > 0)
    c0, c1 = d @ (H @ theta + q), d @ (H @ d)
    with np.errstate(divide='ignore', invalid='ignore'):
        br = np.concatenate([-e / a, g / a])
    br = np.unique(br[np.isfinite(br) & (br > 0)])
    cand = np.concatenate([[0.0], br])
    eu = np.maximum(e[:, None] + a[:, None] * cand[None, :], 0.0)
    ed = np.maximum(g[:, None] - a[:, None] * cand[None, :], 0.0)
    dphi = c0 + c1 * cand + 2 * rho * (a @ (eu - ed))
    k = int(np.argmax(dphi >= 0)) if np.any(dphi >= 0) else len(cand)
    if k == 0:
        return 0.0
    a0, f0 = cand[k - 1], dphi[k - 1]
    # slope of φ' just after a0: c1 + 2ρ Σ a_i² over the bounds violated there
    mid = a0 + (1e-9 if k == len(cand) else 0.5 * (cand[k] - a0))
    act = (e + a * mid > 0) | (g - a * mid > 0)
    slope = c1 + 2 * rho * float(a[act] @ a[act])
    return float(a0 - f0 / slope) if slope > 0 else float(a0)


def penalised_qp(H: np.ndarray, q: np.ndarray, A: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                 rho: float, max_iter: int = 50, H_inv: Optional[np.ndarray] = None):
    """``min ½θᵀHθ + qᵀθ + ρ Σ (max(0, Aθ − hi)² + max(0, lo − Aθ)²)``.

    Returns ``(θ, max violation, converged)``. The objective is convex and piecewise quadratic
    with a continuous gradient. Each iteration minimises the quadratic of the current violated
    set exactly (a generalised Newton step, always a descent direction); if that minimiser
    violates exactly the same set it is the global minimum; otherwise the full step is taken if
    it decreases the objective enough (Armijo), else the exact minimiser along it
    (:func:`_exact_step`). ``H`` must be positive definite; ``H_inv``, if
    given, is its inverse (the unconstrained step without a solve).
    """
    theta = -(H_inv @ q) if H_inv is not None else np.linalg.solve(H, -q)
    r = A @ theta
    if np.all(r <= hi) and np.all(r >= lo):
        return theta, 0.0, True              # the unconstrained minimiser violates nothing

    def value(theta, r):
        eu, ed = np.maximum(r - hi, 0.0), np.maximum(lo - r, 0.0)
        return 0.5 * theta @ H @ theta + q @ theta + rho * (eu @ eu + ed @ ed)

    converged = False
    f = value(theta, r)
    for _ in range(max_iter):
        up, dn = r > hi, r < lo
        Au, Ad = A[up], A[dn]
        M = H + 2 * rho * (Au.T @ Au + Ad.T @ Ad)
        rhs = -q + 2 * rho * (Au.T @ hi[up] + Ad.T @ lo[dn])
        new = np.linalg.solve(M, rhs)
        rn = A @ new
        if np.array_equal(rn > hi, up) and np.array_equal(rn < lo, dn):
            theta, r, converged = new, rn, True
            break
        step = new - theta
        slope = step @ (M @ theta - rhs)     # gradient · step (< 0: a descent direction)
        fn = value(new, rn)
        if fn <= f + 1e-4 * slope:           # the full step decreases enough: take it
            theta, r, f = new, rn, fn
            continue
        alpha = _exact_step(theta, step, H, q, A, lo, hi, rho)
        if alpha <= 0.0:
            converged = True                 # no descent left along the Newton direction
            break
        theta = theta + alpha * step
        r = A @ theta
        f = value(theta, r)
    r = A @ theta
    viol = float(max(0.0, np.max(r - hi, initial=0.0), np.max(lo - r, initial=0.0)))
    return theta, viol, converged


class SaturationHandler:
    """``step(u0_1, u0_2, v) -> (u1, u2, v̂)``: forces for sample k and the applied ``v̂[k]``.

    ``limits`` None: ``v̂ = v``. ``lowpass``: the SISO filter ``F`` whose output is bounded;
    ``horizon``: the receding-horizon settings (required with limits); ``weights``: the heat
    per N² of each motor (``R``'s diagonal). With limits, :attr:`forecaster` must be fitted on
    an unconstrained run before the first step (``simulation.build_saturation`` does it).
    """

    def __init__(self, null: DiscreteStateSpace, limits: Optional[ForceLimits] = None,
                 lowpass: Optional[DiscreteStateSpace] = None,
                 horizon: Optional[RecedingHorizon] = None, weights=(1.0, 1.0)):
        self.null = null
        self.limits = limits
        self.infeasible_count = 0
        self.delta = 0.0
        self._static = null.n_states == 0
        self._D = null.D[:, 0]
        if not self._static and np.any(self._D != 0):
            raise ConfigError('a dynamic null-space map must be strictly proper (D = 0): '
                              'u[k] = u0[k] + C x[k] uses no v[k]')
        self.forecaster: Optional[PipelineForecaster] = None
        if limits is not None:
            if horizon is None:
                raise ConfigError('force limits need a receding horizon (RecedingHorizon)')
            self._setup(lowpass, horizon, np.asarray(weights, dtype=float))

    def _setup(self, lowpass, hz: RecedingHorizon, weights):
        null, lim = self.null, self.limits
        self.horizon = hz
        if lowpass is None:
            F = DiscreteStateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)),
                                   np.eye(2), null.dt)
        else:
            F = diag2(lowpass)
        grid = np.arange(hz.grid_step, hz.length + 1, hz.grid_step)
        J = len(grid)
        self.forecaster = PipelineForecaster(null, F, grid, hz.lags)
        # δ -> [Δu1, Δu2, F Δu1, F Δu2]: the v column of the same structure
        A, B, C, D = null_and_lowpass(null, F)
        Z = DiscreteStateSpace(A, B[:, 2:], C, D[:, 2:], null.dt)
        self._Z = Z
        # free response at the grid points from the state at k (no new δ), flat per output
        self._Pz = Z.free_response(grid)
        # responses to each unit held move, from a zero state
        edges = np.concatenate([[0], np.cumsum(hz.blocks)])
        R = np.zeros((4 * J, len(hz.blocks)))
        for b in range(len(hz.blocks)):
            z = Z.copy()
            last = b == len(hz.blocks) - 1           # the last move is held on (receding)
            y = np.array([z.step((1.0 if edges[b] <= j and (last or j < edges[b + 1])
                                  else 0.0,)).copy()
                          for j in range(int(grid.max()) + 1)])
            R[:, b] = y[grid].T.ravel()
        Rdu, Rlp = R[:2 * J], R[2 * J:]
        Rhf = Rdu - Rlp
        w = np.repeat(weights / weights.max(), J)
        self._Qlp = 2 * Rlp.T * w
        self._Qhf = 2 * hz.hf_weight * Rhf.T * w
        H = self._Qlp @ Rlp + self._Qhf @ Rhf
        self._H = H + 1e-9 * np.max(np.diag(H)) * np.eye(len(hz.blocks))
        self._H_inv = np.linalg.inv(self._H)
        self._A = Rlp
        m = hz.margin
        if not (lim.u1[0] + m < lim.u1[1] - m and lim.u2[0] + m < lim.u2[1] - m):
            raise ConfigError(f'saturation.margin_N ({m} N) leaves no room inside the force '
                              f'limits {lim.u1}, {lim.u2}: it must be < half their width')
        self._lo = np.repeat([lim.u1[0] + m, lim.u2[0] + m], J)
        self._hi = np.repeat([lim.u1[1] - m, lim.u2[1] - m], J)
        self._J = J
        self._count = 0
        self._energy = hz.objective == 'energy'

    # -- per sample ------------------------------------------------------------------------------
    def step(self, u0_1: float, u0_2: float, v: float):
        if self._static:
            d = self._D
            u1, u2 = u0_1 + d[0] * v, u0_2 + d[1] * v
        else:
            out = self.null.step((v,))            # output before update: C x[k] (D = 0)
            u1, u2 = u0_1 + float(out[0]), u0_2 + float(out[1])
        if self.limits is None:
            return u1, u2, v
        self.forecaster.update((u0_1, u0_2, v))
        if self._count == 0:
            self.delta = self._solve()
        self._count = (self._count + 1) % self.horizon.period
        dz = self._Z.step((self.delta,))
        return u1 + float(dz[0]), u2 + float(dz[1]), v + self.delta

    def _solve(self) -> float:
        """First move of the receding-horizon correction for sample k [N]."""
        J2 = 2 * self._J
        fh = self.forecaster.forecast().ravel()
        if (not self._energy and not self._Z.x.any() and np.all(fh >= self._lo)
                and np.all(fh <= self._hi)):
            return 0.0                            # nothing to correct, nothing to unwind
        zf = self._Pz @ self._Z.x
        du_f, lp_f = zf[:J2], zf[J2:]
        base = lp_f + fh
        q = self._Qlp @ (base if self._energy else lp_f) + self._Qhf @ (du_f - lp_f)
        if not np.all(np.isfinite(q)) or not np.all(np.isfinite(base)):
            self.infeasible_count += 1            # non-finite forecast: no correction
            return 0.0
        theta, viol, converged = penalised_qp(self._H, q, self._A, self._lo - base,
                                              self._hi - base, self.horizon.penalty,
                                              H_inv=self._H_inv)
        if not converged or viol > self.horizon.margin + 0.1:   # the limits, 0.1 N tolerance
            self.infeasible_count += 1
        return float(theta[0])

    def reset(self) -> None:
        self.null.reset()
        self.delta = 0.0
        if self.limits is not None:
            self.forecaster.reset()
            self._Z.reset()
            self._count = 0
        self.infeasible_count = 0
