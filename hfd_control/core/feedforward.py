"""Feedforward controllers of thesis Ch. 2 (§2.4.1, §2.5): rigid-body (RB) and near-energy-optimal
(NEO) feedforward, with perfect tracking on the two-mass model.

* **RB FF** (eq. 2.46): ``u_ff = [m1 s² + b1 s; m2 s² + b2 s] y_d``, ``z_r1 = z_r2 = y_d``.
* **NEO FF** (eq. 2.26-2.29): ``u_ff1 = (K_ff + β) u_ff2``, ``u_ff2 = G_ff-neo⁻¹ y_d`` with
  ``G_ff-neo = G21 K_ff + β G21 + G22`` and ``β = γ G21/G22`` (eq. 2.15). Writing
  ``u_ff2 = G2n ξ`` gives, with ``P = K_ff G1n G2n + γ G1n² + G2n²`` (eq. 2.28),

  .. math:: ξ = \\frac{D_{ol}}{P} y_d = \\frac{D_{ol}/s}{P} v_d, \\qquad
            u_{ff2} = G_{2n}(s) ξ, \\qquad u_{ff1} = (K_{ff} G_{2n}(s) + γ G_{1n}(s)) ξ,

  so the only dynamics is the strictly proper, stable ``N(s) = (D_ol/s)/P(s)`` driven by the
  velocity (stable by construction when the roots of ``P`` are in the left half plane,
  ``K_ff ≥ K_ff,min``; :func:`neo_zeros`), and ``ξ'``, ``ξ''`` come from its state and from
  ``v_d``, ``a_d`` exactly. ``z_r`` (eq. 2.29) is the response of a copy of the plant to ``u_ff``.

Two evaluations of the same continuous system ("discretised exactly"):

* :func:`evaluate` — offline, exact: the snap of the reference (:mod:`.trajectory`) is piecewise
  constant, so on each piece between its breakpoints the whole chain ``snap → y_d → FF → plant``
  is integrated with one matrix exponential; the heat ``∫ (u_i/K_mi)² dt`` of each piece is
  Van Loan's integral and the ringing after the move is a Lyapunov integral to ``t = ∞``.
* :class:`FeedforwardBlock` — online, causal, one sample at a time from ``(v_d[k], a_d[k])``:
  over ``[k−1, k]`` the velocity is the cubic Hermite interpolant of ``v, a`` at both ends,
  which is exact on every sample interval without a snap breakpoint (the velocity is piecewise
  cubic).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Dict

import numpy as np
from scipy.linalg import expm, matrix_balance, solve_continuous_lyapunov

from .choices import FeedforwardKind
from .errors import ConfigError, DesignError
from .plant import MotorParams, PlantParams
from .trajectory import TrajectoryLimits


@dataclass(frozen=True)
class FeedforwardConfig:
    """``kind``: 'rb' (eq. 2.46) or 'neo' (eq. 2.26); ``k_ff`` the NEO gain (eq. 2.25)."""

    kind: str = FeedforwardKind.RB.value
    k_ff: float = 1000.0        # [-] NEO FF gain; stable inverse for K_ff >= K_ff,min (30.25)

    def __post_init__(self):
        object.__setattr__(self, 'kind', FeedforwardKind.check(self.kind,
                                                               'controller.feedforward'))
        if not (np.isfinite(self.k_ff) and self.k_ff >= 0):
            raise ConfigError(f'controller.k_ff must be a finite number >= 0, got {self.k_ff!r}')


def neo_polynomial(plant: PlantParams, motors: MotorParams, k_ff: float) -> np.ndarray:
    """``P(s) = K_ff G1n G2n + γ G1n² + G2n²`` (eq. 2.28): its roots are the zeros of G_ff-neo."""
    g1n, g2n = plant.g1n, plant.g2n
    p: np.ndarray = k_ff * np.polymul(g2n, g1n)
    p = np.polyadd(p, motors.gamma * np.polymul(g1n, g1n))
    return np.polyadd(p, np.polymul(g2n, g2n))


def neo_zeros(plant: PlantParams, motors: MotorParams, k_ff: float) -> np.ndarray:
    """Zeros of ``G_ff-neo`` = poles of its inverse [rad/s] (Fig. 2.7 root locus)."""
    return np.roots(neo_polynomial(plant, motors, k_ff))


def min_damping(poles: np.ndarray) -> float:
    """Smallest damping ratio ``−Re/|p|`` of the complex poles (1.0 if all are real)."""
    osc = poles[np.abs(poles.imag) > 1e-9 * np.abs(poles)]
    return float(np.min(-osc.real / np.abs(osc))) if len(osc) else 1.0


class FeedforwardDesign:
    """The continuous FF system: ``X' = A X + B_v v_d + B_a a_d``, ``u_ff = C_u X + D_v v_d +
    D_a a_d`` [N], ``X = [x_n; x_p]`` (NEO filter state, plant-copy state ``z1, z2, ż1, ż2``)."""

    def __init__(self, plant: PlantParams, motors: MotorParams, config: FeedforwardConfig):
        self.plant, self.motors, self.config = plant, motors, config
        p = plant
        if config.kind == FeedforwardKind.RB:
            An = np.zeros((0, 0))
            Bn = np.zeros((0, 1))
            Cu = np.zeros((2, 0))
            Dv = np.array([p.b1, p.b2])
            Da = np.array([p.m1, p.m2])
            self.poles = np.zeros(0, dtype=complex)
        else:
            P = neo_polynomial(p, motors, config.k_ff)
            self.poles = np.roots(P)
            if np.any(self.poles.real >= 0):
                raise DesignError(
                    f'controller.k_ff = {config.k_ff:g} gives an unstable G_ff-neo⁻¹ (poles '
                    + ', '.join(f'{z.real:.1f}{z.imag:+.1f}j' for z in self.poles
                                if z.real >= 0)
                    + '); K_ff must be >= K_ff,min (30.25 for Table 2.1, eq. 2.28)')
            An, Bn, Cu, Dv, Da = _neo_realisation(p, motors, config.k_ff, P)
        Ap, Bp = p.state_space()[:2]
        Bp = Bp[:, :2]
        n = An.shape[0]
        self.n_filter = n
        self.A = np.block([[An, np.zeros((n, 4))], [Bp @ Cu, Ap]])
        self.B_v = np.concatenate([Bn[:, 0], Bp @ Dv])
        self.B_a = np.concatenate([np.zeros(n), Bp @ Da])
        self.C_u = np.hstack([Cu, np.zeros((2, 4))])
        self.D_v, self.D_a = Dv, Da
        self.A_n, self.C_un = An, Cu

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def tail_gramians(self):
        """``W_i`` with ``∫_0^∞ u_i² dt = x_n' W_i x_n`` for the free filter (v = a = 0)."""
        if self.n_filter == 0:
            return [np.zeros((0, 0))] * 2
        return [solve_continuous_lyapunov(self.A_n.T, -np.outer(c, c)) for c in self.C_un]


def _scaled(poly: np.ndarray, w0: float) -> np.ndarray:
    """Coefficients of ``p(w0 σ)`` in σ (highest power first)."""
    n = len(poly) - 1
    return poly * w0 ** np.arange(n, -1, -1)


def _neo_realisation(p: PlantParams, motors: MotorParams, k_ff: float, P: np.ndarray):
    """``u_i = q_i1 a_d + q_i0 v_d + (r_i/P) v_d``: the polynomial division of the numerators
    ``G2n·D_ol/s`` and ``(K_ff G2n + γ G1n)·D_ol/s`` by ``P`` (done in ``σ = s/ω0`` for scale),
    and a balanced realisation of the strictly proper ``[r1; r2]/P``. Writing the forces from
    ``ξ, ξ', ξ''`` instead would multiply the filter state by ``A²`` (``|A| ≈ 9 K_ff`` rad/s) and
    lose the small linear-motor force to cancellation."""
    xi_num = p.d_ol[:-1]                                   # D_ol / s
    n2 = np.polymul(p.g2n, xi_num)
    n1 = np.polymul(np.polyadd(k_ff * p.g2n, motors.gamma * p.g1n), xi_num)
    w0 = float(abs(P[-1] / P[0]) ** 0.25)
    Ps = _scaled(P, w0)
    lead = Ps[0]
    Ps = Ps / lead
    qs, rs = [], []
    for num in (n1, n2):
        q, r = np.polydiv(_scaled(num, w0) / lead, Ps)
        q = np.concatenate([np.zeros(2 - len(q)), q])
        r = np.concatenate([np.zeros(4 - len(r)), r])
        qs.append(q)
        rs.append(r)
    # u(σ) = (q0 σ + q1) v + r(σ)/P(σ) v  with σ = s/ω0: q0 σ v = (q0/ω0) a
    Dv = np.array([q[1] for q in qs])
    Da = np.array([q[0] / w0 for q in qs])
    nn = len(Ps) - 1
    A = np.zeros((nn, nn))                                 # controllable canonical form in σ
    A[0, :] = -Ps[1:]
    A[1:, :-1] = np.eye(nn - 1)
    B = np.zeros((nn, 1))
    B[0, 0] = 1.0
    C = np.array(rs)
    A = A * w0                                             # d/dt = ω0 d/dσ
    B = B * w0
    M = np.zeros((nn + 2, nn + 1))
    M[:nn, :nn] = np.abs(A)
    M[:nn, nn] = np.abs(B[:, 0])
    M[nn:, :nn] = np.abs(C)
    _, (scale, _) = matrix_balance(np.pad(M, ((0, 0), (0, 1))), permute=False, separate=True)
    T = np.diag(scale[:nn])
    Ti = np.diag(1.0 / scale[:nn])
    return Ti @ A @ T, Ti @ B, C @ T, Dv, Da


_GAUSS_NODES = 8     # per sample interval: exact for polynomials of degree 15


# -- exact offline evaluation -------------------------------------------------------------------

def _snap_pieces(limits: TrajectoryLimits):
    """Breakpoints [s] and the constant snap [m/s⁴] after each (``y_d⁽⁴⁾``, see trajectory)."""
    T = limits.windows
    gain = limits.stroke / np.prod(T)
    jumps: Dict[float, float] = {}
    for r in range(5):
        for subset in combinations(range(4), r):
            t = limits.start + sum(T[i] for i in subset)
            jumps[t] = jumps.get(t, 0.0) + gain * (-1.0) ** r
    times = np.array(sorted(jumps))
    snap = np.cumsum([jumps[t] for t in times])
    snap[-1] = 0.0                                     # exactly at rest after the move
    return times, snap


@dataclass
class FeedforwardRun:
    """Result of :func:`evaluate`: signals on the grid and exact energies."""

    t: np.ndarray            # [s]
    y_d: np.ndarray          # [m]
    u: np.ndarray            # (n, 2) [N]
    z: np.ndarray            # (n, 4) plant-copy states z1, z2, ż1, ż2 [m, m/s]
    E1_J: float              # screw-drive heat to t = ∞ [J]
    E2_J: float              # linear-motor heat to t = ∞ [J]
    max_err_nm: float        # max |z2 − y_d| on the grid and at the breakpoints [nm]
    e_cum: np.ndarray        # (n, 2) heat of each motor from 0 to t [J]

    @property
    def E_J(self) -> float:
        return self.E1_J + self.E2_J


def evaluate(design: FeedforwardDesign, limits: TrajectoryLimits, dt: float,
             settle_s: float = 0.1) -> FeedforwardRun:
    """Run the FF on the continuous model exactly, sampled every ``dt`` [s] until ``settle_s``
    after the move; heat integrated exactly to ``t = ∞``."""
    times, snap = _snap_pieces(limits)
    t_end = limits.start + limits.duration
    n = int(np.ceil((t_end + settle_s) / dt)) + 1
    grid = np.arange(n) * dt
    nx = design.n_states
    # Z = [X, y_d, v, a, j, snap]
    nz = nx + 5
    M = np.zeros((nz, nz))
    M[:nx, :nx] = design.A
    M[:nx, nx + 1] = design.B_v
    M[:nx, nx + 2] = design.B_a
    for i in range(4):
        M[nx + i, nx + i + 1] = 1.0
    Cz = np.zeros((2, nz))
    Cz[:, :nx] = design.C_u
    Cz[:, nx + 1] = design.D_v
    Cz[:, nx + 2] = design.D_a
    w = np.diag(design.motors.R)
    nodes, weights = np.polynomial.legendre.leggauss(_GAUSS_NODES)
    cache: Dict[float, tuple] = {}

    def step(Z, h):
        key = round(h, 15)
        if key not in cache:
            # u at the Gauss nodes of [0, h] from the state at 0: rows (2 · nodes, nz)
            rows = np.vstack([Cz @ expm(M * (h * (1 + x) / 2)) for x in nodes])
            cache[key] = (expm(M * h), rows, h / 2 * weights)
        Phi, rows, wq = cache[key]
        u = (rows @ Z).reshape(-1, 2)
        return Phi @ Z, float(wq @ u[:, 0] ** 2), float(wq @ u[:, 1] ** 2)

    events = sorted(set(np.round(times, 12).tolist()) | set(np.round(grid, 12).tolist()))
    snap_at = dict(zip(np.round(times, 12).tolist(), snap))
    Z = np.zeros(nz)
    e1 = e2 = 0.0
    out = {}
    err = 0.0
    t_prev = 0.0
    for t in events:
        if t > t_prev:
            Z, d1, d2 = step(Z, t - t_prev)
            e1, e2 = e1 + d1, e2 + d2
            t_prev = t
        if t in snap_at:
            Z[nx + 4] = snap_at[t]
        err = max(err, abs(Z[design.n_filter + 1] - Z[nx]))
        out[t] = (Z.copy(), e1, e2)
    rows = [out[t] for t in np.round(grid, 12).tolist()]
    Zg = np.array([r[0] for r in rows])
    e_cum = np.array([r[1:] for r in rows]) * w
    # ringing after the last grid point: Lyapunov integral of the free filter (v = a = 0 there)
    e1, e2 = w[0] * e1, w[1] * e2
    if design.n_filter:
        xn = Z[:design.n_filter]
        W1, W2 = design.tail_gramians()
        e1 += w[0] * float(xn @ W1 @ xn)
        e2 += w[1] * float(xn @ W2 @ xn)
    u = Zg @ Cz.T
    z = Zg[:, design.n_filter:design.n_filter + 4]
    return FeedforwardRun(t=grid, y_d=Zg[:, nx], u=u, z=z, E1_J=e1, E2_J=e2,
                          max_err_nm=err * 1e9, e_cum=e_cum)


# -- online block -------------------------------------------------------------------------------

class FeedforwardBlock:
    """Causal per-sample FF: ``step(v_d, a_d) -> (u_ff1, u_ff2)`` [N] and the reference state
    ``z_r = (z_r1, z_r2, ż_r1, ż_r2)`` of the plant copy (:attr:`z_ref`).

    The state advances over ``[(k−1) dt, k dt]`` with the cubic Hermite interpolant of
    ``(v_d, a_d)`` at both ends (exact where the velocity is one cubic), so it needs the
    sample k before it outputs sample k; the first sample starts from rest.
    """

    def __init__(self, design: FeedforwardDesign, dt: float):
        self.design = design
        self.dt = h = float(dt)
        nx = design.n_states
        # chain: X' = A X + B_v w + B_a w', w'''' = 0; state [X, w, w', w'', w''']
        M = np.zeros((nx + 4, nx + 4))
        M[:nx, :nx] = design.A
        M[:nx, nx] = design.B_v
        M[:nx, nx + 1] = design.B_a
        for i in range(3):
            M[nx + i, nx + i + 1] = 1.0
        F = expm(M * h)
        Phi, G = F[:nx, :nx], F[:nx, nx:]           # G maps (w, w', w'', w''') at τ = 0
        # Hermite: w''(0) = 2 (3 (v1 − v0)/h − 2 a0 − a1)/h,
        #          w'''(0) = 6 (2 (v0 − v1)/h + a0 + a1)/h²
        H = np.array([[1.0, 0.0, 0.0, 0.0],
                      [0.0, 1.0, 0.0, 0.0],
                      [-6 / h ** 2, -4 / h, 6 / h ** 2, -2 / h],
                      [12 / h ** 3, 6 / h ** 2, -12 / h ** 3, 6 / h ** 2]])
        self._M = np.hstack([Phi, G @ H])              # X[k] = M [X[k−1]; v0, a0, v1, a1]
        self._C = np.hstack([design.C_u, design.D_v[:, None], design.D_a[:, None]])
        self._buf = np.zeros(nx + 4)
        self._out = np.zeros(nx + 2)
        self.x = np.zeros(nx)
        self._prev = (0.0, 0.0)
        self._started = False
        self._p = design.n_filter

    def step(self, v_d: float, a_d: float):
        """Advance to sample k with ``v_d[k]`` [m/s], ``a_d[k]`` [m/s²]; return ``u_ff[k]``."""
        nx = self.x.shape[0]
        if self._started:
            b = self._buf
            b[:nx] = self.x
            b[nx], b[nx + 1] = self._prev
            b[nx + 2], b[nx + 3] = v_d, a_d
            self.x = self._M @ b
        self._started = True
        self._prev = (v_d, a_d)
        o = self._out
        o[:nx] = self.x
        o[nx], o[nx + 1] = v_d, a_d
        u = self._C @ o
        return float(u[0]), float(u[1])

    def state_space(self):
        """``(A, B, C, D)`` of this block as ``s⁺ = A s + B r``, ``y = C s + D r`` with
        ``r = (y_d, v_d, a_d)`` of the sample, ``s = [x[k−1], v_d[k−1], a_d[k−1]]`` and
        ``y = [u_ff1, u_ff2, z_ref (4)]`` [N, m, m/s] at sample k: the per-sample map of
        :meth:`step` (from rest; its first sample, which only stores ``(v_d, a_d)``, is the same
        map when the move starts at rest, ``v_d[0] = a_d[0] = 0``)."""
        nx = self.x.shape[0]
        M, Cm, p = self._M, self._C, self._p
        Fs = M[:, :nx + 2]                                   # x[k] = Fs s + Fr r
        Fr = np.hstack([np.zeros((nx, 1)), M[:, nx + 2:]])
        A = np.vstack([Fs, np.zeros((2, nx + 2))])
        B = np.vstack([Fr, np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])])
        Cx, Cva = Cm[:, :nx], Cm[:, nx:]
        sel = np.eye(nx)[p:p + 4]
        C = np.vstack([Cx @ Fs, sel @ Fs])
        D = np.vstack([Cx @ Fr + np.hstack([np.zeros((2, 1)), Cva]), sel @ Fr])
        return A, B, C, D

    @property
    def z_ref(self):
        """Plant-copy state ``(z1, z2, ż1, ż2)`` at the last sample [m, m/s] (eq. 2.29)."""
        p = self._p
        return self.x[p:p + 4]

    def reset(self) -> None:
        self.x = np.zeros(self.x.shape[0])
        self._prev = (0.0, 0.0)
        self._started = False


def table_2_2_limits() -> TrajectoryLimits:
    """Reference of Table 2.2 / Fig. 2.8-2.9: 15 mm, 100 mm/s, 1e4, 1.5e6, 5e8 (mm/s^n)."""
    return TrajectoryLimits(stroke=0.015, velocity=0.1, acceleration=10.0, jerk=1500.0,
                            snap=5e5)


def fig_2_10_limits() -> TrajectoryLimits:
    """Less aggressive reference of Fig. 2.10: 15 mm, 100 mm/s, 1e3, 5e4, 1e7 (mm/s^n)."""
    return TrajectoryLimits(stroke=0.015, velocity=0.1, acceleration=1.0, jerk=50.0, snap=1e4)
