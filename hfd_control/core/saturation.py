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

from .choices import SaturationObjective
from .errors import ConfigError
from .forecast import PipelineForecaster
from .lti import DiscreteStateSpace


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
    return f.append(f)


@dataclass(frozen=True)
class RecedingHorizon:
    """The correction's decision structure [samples] and its cost."""

    blocks: Tuple[int, ...]            # lengths of the held moves of δ, first first
    period: int                        # samples between two solves
    grid_step: int                     # spacing of the forecast / bound / cost points
    margin: float = 1.5                # [N] the bounds are tightened by this much
    objective: str = SaturationObjective.BOUND.value
    penalty: float = 1e3               # per N² of bound violation, relative to the u2 heat
    hf_weight: float = 1.0             # weight of the correction's part above F
    lags: Tuple[int, ...] = (0,)       # input lags of the forecast's features

    def __post_init__(self):
        SaturationObjective.check(self.objective, 'saturation.objective')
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
                     margin: float = 1.5, objective: str = SaturationObjective.BOUND.value,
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


class RawForceGovernor:
    """Hard bound on the raw forces ``|u_i| ≤ L_i`` through the null space (a command governor).

    At sample k it adds to the wanted ``v[k]`` the smallest correction ``δ`` such that, were
    ``v[k] + δ`` held from now on, the forecast forces

    .. math:: u[k+j] = \\hat u_0[k+j] + C A^j x[k]
              + C \\Big(\\sum_{i<j} A^i\\Big) B\\, (v[k] + \\delta), \\qquad j \\in \\text{grid},

    over the map's settling time stay inside the limits; ``û0`` is the planned feedforward
    (``ff``, exact for the rigid-body FF of eq. 3.37) plus the current feedback part held. Each
    grid point bounds ``δ`` to an interval; their intersection is the admissible set, and a held
    forecast that was admissible stays so (recursive feasibility). Measured against a forecast in
    which the wish continues at its 16 Hz low-passed level: that one governed no sample on the
    reference but let harmonic cuts through to 1.4-1.9 kN clamps. When the set is empty — a
    near-term violation that no ``δ`` can reach through the strictly proper map — the earliest
    grid points are dropped until it is not, and the sample is counted
    (:attr:`infeasible_count`); the handler's final clamp is the last guard. A static map
    (``B⊥``, SMB) bounds ``w`` exactly at ``j = 0``.
    """

    def __init__(self, null: DiscreteStateSpace, limits: Tuple[float, float],
                 ff: Optional[np.ndarray] = None, horizon_s: Optional[float] = None,
                 aim_N: float = 0.01):
        self.limits = np.asarray(limits, dtype=float)
        self.infeasible_count = 0
        self.active_count = 0
        dt = null.dt
        self._static = null.n_states == 0
        if self._static:
            grid = np.array([0])
            M = np.zeros((2, 0))
            h = null.D[:, 0].copy()              # u = u0 + D (v + δ): w bounded exactly
            sv = np.zeros(2)
            g = h.copy()
        else:
            A, B, C = null.A, null.B[:, 0], null.C
            if horizon_s is None:       # the map's settling time: slowest mode down to 1 %
                rho = float(np.max(np.abs(np.linalg.eigvals(A))))
                H = int(np.ceil(np.log(0.01) / np.log(rho))) if 0 < rho < 1 else 1000
            else:
                H = int(round(horizon_s / dt))
            H = max(2, H)
            grid = np.unique(np.round(np.geomspace(1, H, 24)).astype(int))
            want = set(grid.tolist())
            Phi, hs, ss, gs = [], [], [], []
            Aj, Sj = np.eye(A.shape[0]), np.zeros(A.shape[0])   # A^(j-1), Σ_{i<j-1} A^i B
            for j in range(1, H + 1):
                if j in want:
                    Phi.append(C @ (A @ Aj))
                    hs.append(C @ (Aj @ B))
                    ss.append(C @ Sj)
                    gs.append(C @ (Sj + Aj @ B))
                Sj = Sj + Aj @ B
                Aj = A @ Aj
            Phi = np.array(Phi)
            M = np.vstack([Phi[:, 0], Phi[:, 1]])
            h = np.concatenate([np.array(hs)[:, 0], np.array(hs)[:, 1]])
            sv = np.concatenate([np.array(ss)[:, 0], np.array(ss)[:, 1]])
            g = np.concatenate([np.array(gs)[:, 0], np.array(gs)[:, 1]])
        n = len(grid)
        self._grid = grid
        # y = [x; v; v_f; fb1; fb2] -> forecast without δ (plus the planned feedforward)
        fb = np.zeros((2 * n, 2))
        fb[:n, 0] = fb[n:, 1] = 1.0
        self._M = np.hstack([M, h[:, None], sv[:, None], fb])
        self._g = g
        self._hi = np.repeat(self.limits - aim_N, n)   # aim just inside: the clamp stays idle
        self._nx = M.shape[1]
        self._y = np.zeros(self._nx + 4)
        if ff is None:
            ffg = np.zeros((1, 2 * n))
            self._ff = np.zeros((1, 2))
        else:
            ff = np.asarray(ff, dtype=float)
            idx = np.minimum(np.arange(len(ff))[:, None] + grid[None, :], len(ff) - 1)
            ffg = np.hstack([ff[idx, 0], ff[idx, 1]])             # ff at k + grid, per k
            self._ff = ff
        self._n_ff = len(self._ff)
        # the same, scaled by the limits: the common case is one product and two reductions
        self._Ms = self._M / self._hi[:, None]
        gs = self._g / self._hi
        with np.errstate(divide='ignore'):
            self._ig = np.where(gs != 0, 1.0 / np.where(gs != 0, gs, 1.0), 0.0)
            self._aig = np.where(gs != 0, np.abs(self._ig), np.inf)   # g = 0: no bound
        self._ffs = ffg / self._hi[None, :]
        self._free = np.zeros(2 * n)
        self._k = 0

    def govern(self, u0_1: float, u0_2: float, x: Optional[np.ndarray], v: float) -> float:
        """The applied ``v̂`` for the wanted ``v`` with the map's state ``x`` at sample k."""
        k = self._k
        if k >= self._n_ff:
            k = self._n_ff - 1
        self._k += 1
        now = self._ff[k]
        y = self._y
        nx = self._nx
        if nx:
            y[:nx] = x
        y[nx:] = (v, v, u0_1 - now[0], u0_2 - now[1])    # v[k] now and held from k+1 on
        free = np.dot(self._Ms, y, out=self._free)     # forecast / limit, per row
        free += self._ffs[k]
        if -1.0 <= free.min() and free.max() <= 1.0:
            return v                                  # nothing to correct
        # −1 ≤ f + g δ ≤ 1 per row (scaled): δ ∈ [−|1/g| − f/g, |1/g| − f/g]
        t = free * self._ig
        lo = -self._aig - t
        up = self._aig - t
        self.active_count += 1
        d_lo, d_hi = float(lo.max()), float(up.min())
        if d_lo <= d_hi:
            return v + min(max(0.0, d_lo), d_hi)
        # infeasible: drop the earliest grid points until the rest is admissible
        self.infeasible_count += 1
        n = len(self._grid)
        lo_t = np.maximum(lo[:n], lo[n:])[::-1]
        up_t = np.minimum(up[:n], up[n:])[::-1]
        run_lo = np.maximum.accumulate(lo_t)[::-1]    # max over grid points j..end
        run_hi = np.minimum.accumulate(up_t)[::-1]
        ok = np.flatnonzero(run_lo <= run_hi)
        if ok.size == 0:
            return v
        s = ok[0]
        return v + min(max(0.0, float(run_lo[s])), float(run_hi[s]))

    def reset(self) -> None:
        self._k = 0
        self.infeasible_count = 0
        self.active_count = 0


class SaturationHandler:
    """``step(u0_1, u0_2, v) -> (u1, u2, v̂)``: forces for sample k and the applied ``v̂[k]``.

    ``limits`` None: ``v̂ = v``. ``lowpass``: the SISO filter ``F`` whose output is bounded;
    ``horizon``: the receding-horizon settings (required with limits); ``weights``: the heat
    per N² of each motor (``R``'s diagonal). With limits, :attr:`forecaster` must be fitted on
    an unconstrained run before the first step (``factory.build_saturation`` does it).
    """

    def __init__(self, null: DiscreteStateSpace, limits: Optional[ForceLimits] = None,
                 lowpass: Optional[DiscreteStateSpace] = None,
                 horizon: Optional[RecedingHorizon] = None, weights=(1.0, 1.0),
                 raw_limits: Optional[Tuple[float, float]] = None,
                 feedforward: Optional[np.ndarray] = None,
                 feedback_gain: Optional[np.ndarray] = None):
        self.null = null
        # an allocator that feeds its null-space state back (the optimal one: v = −K x + ...)
        # reacts to a correction δ; the correction's model is then the closed loop A − B K and
        # the wish without that reaction, v_free = v + K x_δ, drives the handler's copy of N
        self._K = None if feedback_gain is None or not np.any(feedback_gain) else \
            np.asarray(feedback_gain, dtype=float).reshape(-1)
        self.limits = limits
        self.infeasible_count = 0
        self.delta = 0.0
        self._static = null.n_states == 0
        self._D = null.D[:, 0]
        if not self._static and np.any(self._D != 0):
            raise ConfigError('a dynamic null-space map must be strictly proper (D = 0): '
                              'u[k] = u0[k] + C x[k] uses no v[k]')
        self.forecaster: Optional[PipelineForecaster] = None
        self._Z: Optional[DiscreteStateSpace] = None
        if limits is not None:
            if horizon is None:
                raise ConfigError('force limits need a receding horizon (RecedingHorizon)')
            self._setup(lowpass, horizon, np.asarray(weights, dtype=float))
        # raw limits: the governor where v can move force, the final clamp always
        self.raw_limits = None if raw_limits is None else np.asarray(raw_limits, dtype=float)
        self.raw_clamped_count = 0
        self.raw_clamp_max_N = 0.0
        self.governor: Optional[RawForceGovernor] = None
        if raw_limits is not None and (not self._static or np.any(null.D != 0)):
            self.governor = RawForceGovernor(null, raw_limits, feedforward)
            if self._Z is None and not self._static:      # the governor's correction δ -> Δu
                self._Z = DiscreteStateSpace(self._closed(null.A), null.B, null.C, null.D,
                                             null.dt)
        self._nN = null.n_states
        self._z_idle = True               # Z's state is exactly zero (no correction so far)

    def _closed(self, A: np.ndarray) -> np.ndarray:
        """``A`` (null-space states first) with the allocator's feedback ``−B K`` closed."""
        if self._K is None:
            return A
        A = A.copy()
        n = self.null.n_states
        A[:n, :n] -= np.outer(self.null.B[:, 0], self._K)
        return A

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
        # δ -> [Δu1, Δu2, F Δu1, F Δu2] (states [x_N; x_F], as in the forecast's pipeline)
        Z = null.series(DiscreteStateSpace.static(np.eye(2), null.dt).stack_outputs(F))
        Z = DiscreteStateSpace(self._closed(Z.A), Z.B, Z.C, Z.D, null.dt)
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
        self._energy = hz.objective == SaturationObjective.ENERGY

    # -- per sample ------------------------------------------------------------------------------
    def step(self, u0_1: float, u0_2: float, v: float):
        Z = self._Z
        if self._static:
            x_now = None
            d = self._D
            u1, u2 = u0_1 + d[0] * v, u0_2 + d[1] * v
        else:
            x_now = self.null.x
            v_free = v
            if self._K is not None and not self._z_idle:
                v_free = v + float(self._K @ Z.x[:self._nN])
            out = self.null.step((v_free,))       # output before update: C x[k] (D = 0)
            u1, u2 = u0_1 + float(out[0]), u0_2 + float(out[1])
        if self.limits is None and self.governor is None:
            return self._clamp(u1, u2) + (v,)
        delta = 0.0
        if self.limits is not None:
            self.forecaster.update((u0_1, u0_2, v if self._static else v_free))
            if self._count == 0:
                self.delta = self._solve()
            self._count = (self._count + 1) % self.horizon.period
            delta = self.delta
        idle = self._z_idle and delta == 0.0
        if self.governor is not None:
            x_tot = x_now if (idle or self._static) else x_now + Z.x[:self._nN]
            delta = self.governor.govern(u0_1, u0_2, x_tot, v + delta) - v
        if Z is None:                             # static map, governor only: u = u0 + D v̂
            d = self._D
            return self._clamp(u1 + d[0] * delta, u2 + d[1] * delta) + (v + delta,)
        if idle and delta == 0.0:
            return self._clamp(u1, u2) + (v,)        # no correction pending: Z stays at 0
        dz = Z.step((delta,))
        self._z_idle = False
        return self._clamp(u1 + float(dz[0]), u2 + float(dz[1])) + (v + delta,)

    def _clamp(self, u1: float, u2: float):
        """The last guard of the raw limits: clip, count, remember the largest excess [N]."""
        lim = self.raw_limits
        if lim is None or (-lim[0] <= u1 <= lim[0] and -lim[1] <= u2 <= lim[1]):
            return u1, u2
        c1, c2 = min(max(u1, -lim[0]), lim[0]), min(max(u2, -lim[1]), lim[1])
        self.raw_clamped_count += 1
        self.raw_clamp_max_N = max(self.raw_clamp_max_N, abs(u1 - c1), abs(u2 - c2))
        return c1, c2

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
            self._count = 0
        if self._Z is not None:
            self._Z.reset()
        self._z_idle = True
        if self.governor is not None:
            self.governor.reset()
        self.infeasible_count = 0
        self.raw_clamped_count = 0
        self.raw_clamp_max_N = 0.0
