r"""The low-passed force bound inside the optimal allocator: a receding-horizon QP on ``v``.

``saturation.bound: qp`` with ``allocator.kind: optimal`` and a ``force_limit_N``. The optimal
allocator (:mod:`.optimal`) is an LQ in ``v`` with ``u0`` exogenous; its certainty-equivalent
plan ``v_LQ = −K x_n − G⁻¹B_nᵀ b̂`` minimises the forecast heat ``J(v) = Σ uᵀRu + ε v²``. This
module adds to it a correction ``c`` (``v = v_LQ + c``; the LQ's own state follows ``v_LQ``, its
model recovery, so the correction is this module's alone). ``J`` is quadratic in ``v`` and its
gradient at ``v_LQ`` is zero for the LQ's own forecast, so

.. math:: J(v_{LQ} + c) = J(v_{LQ}) + \sum_j (C_n x_c[j])^T R\, (C_n x_c[j]) + O(\varepsilon),

``x_c`` the state of ``N`` driven by the corrections: the energy-optimal correction under the
bound is the one of least own heat that keeps the forecast forces inside the limits. Each sample
this module solves

.. math:: \min_\theta\ \theta^T W \theta + 2\theta^T M x_c
          \quad\text{s.t.}\quad |F(\hat u)[k+j] + \Gamma_F\theta| \le U - m\ \text{(soft)},\
          |\hat u[k+j] + \Gamma_u\theta| \le U_{raw}\ \text{(hard)},

``θ`` the held moves of ``c``, ``û`` the forecast forces at the grid points ``k + j`` (every
``period_s``; the LQ's plan plus the free response of ``x_c``), ``F`` the 16 Hz Butterworth whose
output is bounded (the same discrete filter the metrics apply), ``m`` the margin, ``W, M`` the
heat of the moves over three plan lengths (until their response has decayed).

**Two forms.** The correction's low-passed effect lags it by ~30 ms (``N`` and ``F`` are both
16 Hz third-order), so a plan as long as that lag can only push the force down early and far
(the 40 ms form of the first version: median low-passed u1 79 N under a 98.5 N bound on the
reference, 1.505 W). Once the cut model has harmonics (``dmodel.frequencies``), its forecast
of the next ~100 ms is informative, and the plan is ``MOVE_S`` = 2 ms moves with rows over all
of it: it sees the next low-passed peak and shapes the correction for it (reference 0.789 W).
Its length follows from the model: the longer of the settling time of ``F N`` (a step of the
correction's low-passed forces within ``SETTLE_TOL`` of their final value: every effect of the
applied move lies in the plan; :func:`settling_time`, 118 ms on the presets here) and the
period of the slowest identified harmonic (at most the identification window), in whole moves.
Before that, the forecast beyond a few ms is a held random walk,
and a 100 ms plan on it spends on peaks that never come (measured: 6.3 W/s in the cut's first
100 ms against 2.7): the QP is then the first version's, the saturation handler's moves
(:meth:`~.saturation.RecedingHorizon.from_seconds` of ``horizon_s``) over rows up to
``horizon_s``. The low-passed rows are soft (DAQP's soft constraints: each
excess costs ``1/rho_soft`` per N², so a forecast that no null-space input can keep under the
bound is violated by the least amount in that sense); such solves are counted
(``bound_infeasible_samples``, the largest excess in ``bound_max_excess_N``). The raw rows are
hard; if they cannot be met either, they are softened too for that solve and counted
(``bound_raw_infeasible_samples``). On the machine the raw limits stay hard through the
saturation handler's governor and clamp, which run unchanged after this allocator. The first
move is applied and the problem is solved again at the next sample.

**Forecast.** State ``s = [x_n, ξ, x_F, x_c]``: the LQ's null-space state, its exogenous state
(nominal loop and disturbance model, as its LQ preview uses it), the low-pass state of the
applied forces and the correction's state (this module's copies, advanced with the applied ``u``
and ``v̂``). With ``w[m] = (r[m], c_ref[m+1])`` the planned reference and its preview,
``s[m+1] = A_s s[m] + B_s w[m]``, ``y[m] = C_s s[m] + D_s w[m]``, ``y = (F u1, F u2, u1, u2)``.
The reference's part is time varying; it is carried by one reference run ``s_ref`` of the same
dynamics started from zero and kept ``H`` samples ahead, so that ``y[k+j] = C_s A_s^j (s[k] −
s_ref[k]) + y_ref[k+j]`` exactly. It restarts when the allocator switches to a newly identified
controller. ``Γ, W, M`` are constant; a solve is the forecast (one product), a check (no solve
while the forecast is inside every limit: ``c = 0`` is then optimal) and one DAQP solve
(dual active set, warm-started from the last solution; daqp in requirements.txt). OSQP 1.1.3 was
tried first on the same problem with an exact-penalty slack: it stopped at its iteration limit
(4000) on most solves, median 31 ms.
"""
from __future__ import annotations

from typing import Dict, NamedTuple, Optional, Tuple, Union

import daqp
import numpy as np

from .errors import ConfigError
from .filters import lowpass_block
from .lti import DiscreteStateSpace
from .optimal import OptimalAllocator
from .saturation import RecedingHorizon, diag2

#: penalty per N of the largest bound excess, relative to the correction's heat
#: ``Σ (L_b/H) θ_b²`` (an exact penalty: above the constraints' multipliers)
#: DAQP's soft-constraint parameter: an excess of the low-passed bound costs 1/RHO_SOFT per N²
#: against the correction's heat (normalised to its largest move's, ~1)
RHO_SOFT = 1e-8
#: DAQP's constraint sense of a soft constraint
SOFT = 8
#: the raw limits' slack costs this much more than the bound's: the raw limit wins
RAW_PRIORITY = 1e3
#: low-passed rows whose largest response to a move is below this fraction of the largest
#: row's are left unbounded (0: every row bounded; measured on the reference cut, 0-2.2 s:
#: 0.1 -> 1.07 W with the bound broken to 116 N, 0.3 -> 0.25 W at 137 N)
AUTHORITY = 0.01
#: the correction's amplitude costs this fraction of its held heat too (measured 0.01 / 0.1 /
#: 1: 1.44 / 1.56 / 1.57 W on the reference cut, 0-2.2 s)
REGULARISATION = 0.01
#: the correction's heat is counted over this many horizons (its response has decayed by then)
COST_SPAN = 3
#: the plan's length is the time the low-passed response ``F N`` of a step of the correction
#: takes to stay within this fraction of its final value (both channels): every effect of the
#: applied first move on the bounded forces lies inside the plan's rows (see the module docstring)
SETTLE_TOL = 0.02
#: [s] the longest plan (a null-space map that does not settle within it is refused)
PLAN_MAX_S = 1.0
#: plan over the slowest identified harmonic's period where it is longer than the settling
PERIOD_PLAN = True
#: [s] length of each held move of the plan
MOVE_S = 0.002
#: [N] a solve whose least excess is above this is counted as infeasible
EXCESS_TOL_N = 0.01


def settling_time(An: np.ndarray, Bn: np.ndarray, Cn: np.ndarray, F: DiscreteStateSpace,
                  dt: float, tol: float = SETTLE_TOL, longest_s: float = PLAN_MAX_S) -> float:
    """[s] Time after which the low-passed forces ``F N`` of a unit step of the correction stay
    within ``tol`` of their final value, on both channels (``N``: ``x+ = A_n x + B_n c``,
    ``Δu = C_n x``; ``F`` the two-channel low-pass). Raises ConfigError if the response has
    not settled within ``longest_s``."""
    nn, nF = len(An), F.n_states
    A = np.zeros((nn + nF, nn + nF))
    A[:nn, :nn] = An
    A[nn:, :nn] = F.B @ Cn
    A[nn:, nn:] = F.A
    B = np.concatenate([Bn, np.zeros(nF)])
    C = np.hstack([F.D @ Cn, F.C])
    n = max(2, int(np.ceil(longest_s / dt)))
    Y = np.empty((n, 2))
    x = np.zeros(nn + nF)
    for m in range(n):
        x = A @ x + B
        Y[m] = C @ x
    # the final value from the model's DC gain (an unsettled tail does not fake one)
    try:
        final = C @ np.linalg.solve(np.eye(nn + nF) - A, B)
    except np.linalg.LinAlgError:
        final = np.zeros(2)
    scale = np.abs(final)
    if not np.all(scale > 0):
        raise ConfigError('the bound QP derives its plan from the settling of the null-space '
                          'map: its DC gain must be non-zero on both channels')
    out = np.flatnonzero(np.any(np.abs(Y - final) > tol * scale, axis=1))
    if len(out) and out[-1] >= n - 1 - int(round(0.05 / dt)):
        raise ConfigError(f'the null-space map low-passed does not settle to {tol:g} within '
                          f'{longest_s} s: give the bound QP a plan_s')
    return (int(out[-1]) + 2 if len(out) else 1) * dt


class _View(NamedTuple):
    """One form of the QP: the forecast rows it bounds and the held moves it plans."""

    rows: np.ndarray          # indices into the forecast rows (F u1, F u2, u1, u2 at the grid)
    H: np.ndarray             # the moves' heat (and their amplitude's)
    M2: np.ndarray            # 2 M: the linear term per unit state of x_c
    A: np.ndarray             # the rows' response per unit move: low-passed, then raw
    nlp: int                  # low-passed rows (both channels)
    sense: np.ndarray         # DAQP senses: low-passed rows soft, raw rows hard
    all_soft: np.ndarray      # the fallback: every row soft
    free: np.ndarray          # low-passed rows left unbounded (no authority)
    raw: np.ndarray           # [N] raw limits of the raw rows
    x0: np.ndarray            # the warm start (the last solution)


class BoundedOptimalAllocator:
    """The optimal allocator with the low-passed force bound in its own optimisation.

    Wraps an :class:`~.optimal.OptimalAllocator` (built without model recovery: its LQ state
    follows the applied ``v̂``) and adds to its ``v[k]`` the first move of the QP above. Every
    other attribute (counters, fit mode, identified harmonics) is the wrapped allocator's.
    """

    def __init__(self, inner: OptimalAllocator, null: DiscreteStateSpace, limit: float,
                 raw_limits: Optional[Tuple[float, float]], lowpass_hz: float = 16.0,
                 horizon_s: float = 0.04, period_s: float = 1e-3, margin: float = 1.5,
                 resolve_every: int = 1, R_diag=(1.0, 1.0), plan_s: Optional[float] = None,
                 move_s: float = MOVE_S):
        if not inner.model_recovery:
            raise ConfigError('the bounded optimal allocator needs an LQ whose state follows '
                              'its own v (model_recovery True): the correction is its own')
        if not (np.isfinite(limit) and limit > margin >= 0):
            raise ConfigError(f'saturation.force_limit_N must be > margin_N ({margin} N), '
                              f'got {limit!r}')
        self.inner = inner
        self.limit = float(limit)
        self.raw_limits = None if raw_limits is None else np.asarray(raw_limits, float)
        dt = null.dt
        # the low-pass F on both channels; A_c, B_n, C_n of the LQ
        self.F = diag2(lowpass_block(lowpass_hz, dt))
        if plan_s is None:
            settle = settling_time(inner._An, inner._Bn, null.C, self.F, dt, SETTLE_TOL,
                                   PLAN_MAX_S)
            move_n = max(1, int(round(move_s / dt)))
            plan_s = int(np.ceil(round(settle / dt) / move_n)) * move_n * dt   # whole moves
        #: [s] the settling time the plan's length follows from (or the length asked for)
        self.plan_s = float(plan_s)
        if not (np.isfinite(plan_s) and np.isfinite(move_s) and 0 < move_s <= plan_s
                and plan_s >= horizon_s > 0):
            raise ConfigError('the bound QP needs 0 < move_s <= plan_s and 0 < horizon_s <= '
                              f'plan_s [s], got move {move_s!r}, plan {plan_s!r}, horizon '
                              f'{horizon_s!r}')
        # held moves of move_s over the plan (the last one shorter if it does not divide)
        move = max(1, int(round(move_s / dt)))
        self._move = move
        total = max(move, int(round(plan_s / dt)))
        tail = [total % move] if total % move else []
        self.blocks = np.array([move] * (total // move) + tail, dtype=int)
        #: [s] the rows bounded from the start; the rest of the plan's rows once the cut
        #: model has harmonics (before that its forecast beyond this is a random walk held)
        self.near_s = float(horizon_s)
        #: [samples] the longest plan: a harmonic's period is planned over whole (the slowest
        #: the identification can find has one period in its window)
        self._longest = max(int(self.blocks.sum()),
                            move * int(np.ceil(round(inner.design.window_s / dt) / move)))
        H = self.H = self._longest
        step = max(1, int(round(period_s / dt)))
        self.grid = np.arange(1, H + 1, step) if step > 1 else np.arange(1, H + 1)
        if self.grid[-1] != H:
            self.grid = np.append(self.grid, H)
        self.margin = float(margin)
        self.resolve_every = max(1, int(resolve_every))
        self._Cn = null.C
        self._nn = null.n_states
        self._R = np.asarray(R_diag, dtype=float)
        # per-sample state and counters (reset() sets them again)
        self._k = self._count = 0
        self._delta = self._v = self._vlq = 0.0
        self._xc = np.zeros(self._nn)
        self.solves = self.plan_solves = self.iterations = self.qp_failures = 0
        self.bound_infeasible = self.raw_infeasible = 0
        self.bound_max_excess = 0.0
        self._loop_key: Optional[int] = None
        self._design_key: Optional[tuple] = None
        self._keep = np.zeros(0, dtype=int)
        self._Phi = np.zeros((0, 0))
        self._Phi_rows: dict = {}
        self._ns = self._ne = self._nl = self._nd = self._nr = 0
        #: the held moves before the cut model has harmonics: those of the saturation
        #: handler's horizon (2, 2, 4, 8, 16, 8 ms for 40 ms), over its rows only
        self.near_blocks = np.asarray(
            RecedingHorizon.from_seconds(dt, horizon_s, period_s, margin).blocks, dtype=int)
        self._setup_qp()
        self.reset()

    # -- design -------------------------------------------------------------------------------
    def _delta_response(self, blocks: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Γ, W, M)`` of the held moves ``blocks`` [samples]. ``Γ``: the outputs
        ``(F u1, F u2, u1, u2)`` at the grid points per unit held move of the correction ``c``
        (open loop through ``N``: the LQ does not see it), rows output-major; and the
        correction's heat ``θᵀWθ + 2 θᵀ M x_c`` over the moves and the decay after them
        (``x_c`` the state of ``N`` driven by the corrections so far), scaled by the largest
        diagonal entry of ``W``. Each held move is the difference of two shifted step
        responses of ``F N``."""
        inner, F = self.inner, self.F
        nn, nF = self._nn, F.n_states
        An, Bn, Cn = inner._An, inner._Bn, self._Cn
        A = np.zeros((nn + nF, nn + nF))
        A[:nn, :nn] = An
        A[nn:, :nn] = F.B @ Cn
        A[nn:, nn:] = F.A
        C = np.vstack([np.hstack([F.D @ Cn, F.C]), np.hstack([Cn, np.zeros((2, nF))])])
        B = np.concatenate([Bn, np.zeros(nF)])
        J, nb = len(self.grid), len(blocks)
        edges = np.concatenate([[0], np.cumsum(blocks)])
        # heat counted until the response decayed; every grid row within the response
        L = max(int(COST_SPAN * edges[-1]), int(self.grid[-1]) + 1)
        # step response S[m] (m samples after the step's first sample; S[0] = 0, D = 0); a held
        # move over [e_b, e_b+1) is S[j − e_b] − S[j − e_b+1]
        S = np.zeros((L + 1, 4))
        x = np.zeros(nn + nF)
        for m in range(1, L + 1):
            x = A @ x + B
            S[m] = C @ x

        def shifted(e):
            idx = np.arange(L) - e
            out = np.zeros((L, 4))
            ok = idx >= 0
            out[ok] = S[idx[ok]]
            return out
        Y = np.stack([shifted(edges[b]) - shifted(edges[b + 1]) for b in range(nb)], axis=2)
        U = Y[:, 2:, :]                            # Δu[k+j] per unit move, j = 0..L−1
        G = Y[self.grid].transpose(1, 0, 2).reshape(4 * J, nb)   # rows output-major
        # free response of x_c: Δu[k+j] = C_n A_n^j x_c
        Fc = np.zeros((L, 2, nn))
        Aj = np.eye(nn)
        for j in range(L):
            Fc[j] = Cn @ Aj
            Aj = An @ Aj
        Rd = self._R
        W = np.einsum('jib,ji,jic->bc', U, np.broadcast_to(Rd, (L, 2)), U)
        M = np.einsum('jib,ji,jic->bc', U, np.broadcast_to(Rd, (L, 2)), Fc)
        scale = float(np.max(np.diag(W)))
        return G, W / scale, M / scale

    def _setup_qp(self) -> None:
        J = len(self.grid)
        self._J = J
        self._lp_hi = self.limit - self.margin
        self._raw = (np.repeat(self.raw_limits, J) if self.raw_limits is not None
                     else np.full(2 * J, 1e12))
        # forms of the problem: the whole plan (once the cut model has harmonics; as long as
        # the settling of F N or the slowest harmonic's period, whichever is longer), and
        # before that the rows up to near_s with the handler's moves
        # keys: False (near form), True (the settling-time plan), ('plan', n) (a longer one)
        self._views: Dict[Union[bool, Tuple[str, int]], _View] = {}
        near = self.grid * self.inner.dt <= self.near_s + 1e-12
        self._views[False] = self._make_view(near, self.near_blocks)
        self._views[True] = self._make_view(self.grid <= int(self.blocks.sum()), self.blocks)

    def _make_view(self, rows_j: np.ndarray, blocks: np.ndarray) -> _View:
        J = self._J
        sense = np.zeros(4 * J, dtype=np.int32)
        sense[:2 * J] = SOFT                         # the low-passed rows soft, the raw hard
        G, W, M = self._delta_response(blocks)
        rows = np.flatnonzero(np.tile(rows_j, 4))
        nlp = 2 * int(rows_j.sum())
        A = np.ascontiguousarray(G[rows])           # rows: F u1, F u2, u1, u2 at the grid
        # the correction's amplitude costs REGULARISATION × its held heat too: a plan's
        # near-null directions (a doublet of short moves that N filters out) are
        # otherwise free, and only the first move of each plan is applied
        Hq = 2 * (W + REGULARISATION * np.diag(np.diag(W)))
        # the low-passed rows the plan can move: a force k + j ahead that no move of it
        # changes by AUTHORITY of the largest effect is the past's (F and N lag ~30 ms);
        # bounding it would buy micro-newtons with hundreds of newtons of v
        auth = np.max(np.abs(A[:nlp]), axis=1)
        return _View(rows, Hq, 2 * M, A, nlp, sense[rows],
                     np.full(len(rows), SOFT, dtype=np.int32),
                     auth < AUTHORITY * float(np.max(auth)),
                     self._raw[rows[nlp:] - 2 * J], np.zeros(len(blocks)))

    def _whole_view(self, frequencies) -> _View:
        """The whole plan's form for the cut model's harmonics: its length the settling
        time of ``F N`` or the slowest harmonic's period, whichever is longer (whole moves,
        at most the identification window); built once per length."""
        dt, move = self.inner.dt, self._move
        base = int(self.blocks.sum())
        if PERIOD_PLAN:
            period = int(np.ceil(round(1.0 / (min(frequencies) * dt), 6) / move)) * move
            n = min(max(base, period), self._longest)
        else:
            n = base
        key = ('plan', n)
        view = self._views.get(key)
        if view is None:
            if n == base:
                view = self._views[True]
            else:
                blocks = np.full(n // move, move, dtype=int)
                view = self._make_view(self.grid <= n, blocks)
            self._views[key] = view
        return view

    def _design(self) -> None:
        """The forecast maps for the allocator's current loop and disturbance model."""
        inner, F = self.inner, self.F
        loop, dm = inner.loop, inner.dmodel
        assert dm is not None                      # reset() installs the empty model first
        nn, nl, nd, nF = self._nn, loop.n, dm.n, F.n_states
        ne = nl + nd
        A_e = np.zeros((ne, ne))
        A_e[:nl, :nl] = loop.A
        A_e[:nl, nl:] = np.outer(loop.B_d, dm.C)
        A_e[nl:, nl:] = dm.A
        S = inner._S                                # b̂ = S ξ + c (this model's Stein sum)
        B_re = np.vstack([loop.B_r, np.zeros((nd, 3))])
        C_e = np.hstack([loop.C, np.zeros((2, nd))])
        g, Bn = inner._g, inner._Bn
        ns = nn + ne + nF + nn                     # ..., x_c (the correction's N state)
        A = np.zeros((ns, ns))
        xc = slice(nn + ne + nF, ns)
        A[xc, xc] = inner._An
        A[nn + ne:nn + ne + nF, xc] = F.B @ self._Cn
        A[:nn, :nn] = inner.Ac
        A[:nn, nn:nn + ne] = -np.outer(Bn, g @ S @ A_e)
        A[nn:nn + ne, nn:nn + ne] = A_e
        xf = slice(nn + ne, nn + ne + nF)
        A[xf, :nn] = F.B @ self._Cn
        A[xf, nn:nn + ne] = F.B @ C_e
        A[xf, xf] = F.A
        C = np.zeros((4, ns))
        C[:2, :nn] = F.D @ self._Cn
        C[:2, nn:nn + ne] = F.D @ C_e
        C[:2, xf] = F.C
        C[:2, xc] = F.D @ self._Cn
        C[2:, :nn] = self._Cn
        C[2:, nn:nn + ne] = C_e
        C[2:, xc] = self._Cn
        sys_ = DiscreteStateSpace(A, np.zeros((ns, 1)), C, np.zeros((4, 1)), inner.dt)
        self._Phi = sys_.free_response(self.grid)   # (4J, ns), output-major
        self._Phi_rows = {}                          # its rows per form, built when used
        self._ns, self._ne, self._nl, self._nd = ns, ne, nl, nd
        self._design_key = (id(loop), id(dm), id(S))
        # the reference run's states (x_n, the loop, x_F) within s: they move with nd
        self._keep = np.r_[0:nn + nl, nn + ne:nn + ne + nF]
        if self._loop_key != id(loop):
            self._restart_reference(loop, A, C, S, B_re, g, Bn)

    def _restart_reference(self, loop, A, C, S, B_re, g, Bn) -> None:
        """Reference run of the loop's dynamics from zero at the current sample, ``H`` ahead
        (states without the disturbance model's, which the reference does not drive)."""
        nn, nl = self._nn, self._nl
        keep = self._keep
        Ar = A[np.ix_(keep, keep)]
        Cr = C[:, keep]
        nr = len(keep)
        nw = 3 + nn
        Br = np.zeros((nr, nw))
        Br[:nn, :3] = -np.outer(Bn, g @ S[:, :nl] @ B_re[:nl])   # −B_n G⁻¹B_nᵀ S B_r r
        Br[:nn, 3:] = -np.outer(Bn, g)                          # −B_n G⁻¹B_nᵀ c[m+1]
        Br[nn:nn + nl, :3] = loop.B_r
        F = self.F
        Br[nn + nl:, :3] = F.B @ loop.D_r
        Dr = np.zeros((4, nw))
        Dr[:2, :3] = F.D @ loop.D_r
        Dr[2:, :3] = loop.D_r
        self._Mr = np.block([[Ar, Br], [Cr, Dr]])
        self._nr = nr
        Hb = self.H + 1
        self._sbuf = np.zeros((Hb, nr))
        self._ybuf = np.zeros((Hb, 4))
        k = self._k
        s = np.zeros(nr)
        for m in range(k, k + Hb):
            self._sbuf[m % Hb] = s
            s = self._ref_step(m, s)
        self._s_lead = s                           # s_ref[k + H + 1]
        self._loop_key = id(loop)

    def _ref_step(self, m: int, s: np.ndarray) -> np.ndarray:
        """``y_ref[m]`` into the ring buffer; returns ``s_ref[m + 1]``."""
        E = self.inner._E
        w = E[m if m < len(E) else len(E) - 1]
        out = self._Mr @ np.concatenate([s, w])
        self._ybuf[m % (self.H + 1)] = out[self._nr:]
        return out[:self._nr]

    # -- per sample ---------------------------------------------------------------------------
    def output(self, z=None) -> float:
        inner = self.inner
        v = inner.output(z)
        k = self._k
        if (id(inner.loop), id(inner.dmodel), id(inner._S)) != self._design_key:
            self._design()
        if self._count % self.resolve_every == 0:
            self._delta = self._solve(k)
        self._count += 1
        self._vlq = v
        self._v = v + self._delta
        return self._v

    def _state(self) -> np.ndarray:
        inner = self.inner
        X = inner._X
        nn, nl = self._nn, self._nl
        s = np.empty(self._ns)
        s[:nn] = X[:nn]
        s[nn:nn + 4] = np.asarray(inner._z) - X[nn:nn + 4]       # z − x_null
        s[nn + 4:nn + nl] = X[nn + 4:nn + nl]                      # controller state
        s[nn + nl:nn + self._ne] = X[inner._sd]                    # x̂_d[k|k−1]
        s[nn + self._ne:nn + self._ne + self.F.n_states] = self.F.x
        s[nn + self._ne + self.F.n_states:] = self._xc
        return s

    def _solve(self, k: int) -> float:
        Hb = self.H + 1
        s = self._state()
        s[self._keep] -= self._sbuf[k % Hb]
        dm = self.inner.dmodel
        assert dm is not None                      # reset() installs the empty model first
        whole = bool(dm.frequencies)
        view = self._whole_view(dm.frequencies) if whole else self._views[False]
        # the forecast on the view's rows only (its grid points are a prefix of the grid)
        Phi = self._Phi_rows.get(id(view))
        if Phi is None:
            Phi = self._Phi_rows[id(view)] = np.ascontiguousarray(self._Phi[view.rows])
        jv = view.nlp // 2
        f = Phi @ s + self._ybuf[(k + self.grid[:jv]) % Hb].T.ravel()
        nlp = view.nlp
        fF, fu = f[:nlp], f[nlp:]
        hi = self._lp_hi
        if np.all((np.abs(fF) <= hi) | view.free) and np.all(np.abs(fu) <= view.raw):
            return 0.0                                # nothing to correct: δ = 0 is optimal
        self.solves += 1
        self.plan_solves += whole
        bu = np.concatenate([hi - fF, view.raw - fu])
        bl = np.concatenate([-hi - fF, -view.raw - fu])
        bu[:nlp][view.free] = np.inf
        bl[:nlp][view.free] = -np.inf
        fq = view.M2 @ self._xc
        x, _, flag, info = daqp.solve(view.H, fq, view.A, bu, bl, view.sense.copy(),
                                      primal_start=view.x0, rho_soft=RHO_SOFT)
        self.iterations += int(info['iterations'])
        if flag < 1:                      # the raw rows infeasible: least excess of them too
            self.raw_infeasible += 1
            x, _, flag, info = daqp.solve(view.H, fq, view.A, bu, bl, view.all_soft.copy(),
                                          rho_soft=RHO_SOFT)
        if flag < 1 or not np.all(np.isfinite(x)):
            self.qp_failures += 1
            return 0.0
        view.x0[:] = x                                # the next solve's warm start
        r = view.A[:nlp] @ x
        t = float(max(0.0, np.max(r - bu[:nlp], initial=0.0),
                      np.max(bl[:nlp] - r, initial=0.0)))
        if t > EXCESS_TOL_N:
            self.bound_infeasible += 1
            self.bound_max_excess = max(self.bound_max_excess, t)
        return float(x[0])

    def update(self, u0_1, u0_2, u1, u2, v_applied, z=None) -> None:
        self.inner.update(u0_1, u0_2, u1, u2, v_applied, z)
        self.F.update((u1, u2))
        # the correction's N state: everything applied beyond the LQ's own v (ours, the governor's)
        self._xc = self.inner._An @ self._xc + self.inner._Bn * (v_applied - self._vlq)
        k = self._k
        Hb = self.H + 1
        # the reference run one sample on: s_ref[k + H + 1] into the buffer, y_ref[k + H + 1]
        m = k + Hb
        self._sbuf[m % Hb] = self._s_lead
        self._s_lead = self._ref_step(m, self._s_lead)
        self._k = k + 1

    def reset(self) -> None:
        self.inner.reset()
        self.F.reset()
        self._k = 0
        self._count = 0
        self._delta = 0.0
        self._v = 0.0
        self._vlq = 0.0
        self._xc = np.zeros(self._nn)
        self.solves = 0
        self.plan_solves = 0
        self.iterations = 0
        self.qp_failures = 0
        self.bound_infeasible = 0
        self.bound_max_excess = 0.0
        self.raw_infeasible = 0
        self._loop_key = None
        self._design_key = None
        for view in self._views.values():
            view[-1][:] = 0.0                         # the warm starts
        self._design()

    def counters(self) -> dict:
        """The QP's counters (JSON keys of a run, ``hfd_control.core.simulation``)."""
        return {'bound_qp_solves': int(self.solves),
                'bound_qp_failures': int(self.qp_failures),
                'bound_infeasible_samples': int(self.bound_infeasible),
                'bound_max_excess_N': float(self.bound_max_excess),
                'bound_raw_infeasible_samples': int(self.raw_infeasible)}

    # -- the wrapped allocator's interface ----------------------------------------------------
    @property
    def kind(self):
        return self.inner.kind

    needs_state = True

    @property
    def proxy(self):
        return self.inner.proxy

    def __getattr__(self, name):
        # counters, fit mode, identified harmonics, design: the wrapped allocator's
        if name == 'inner':
            raise AttributeError(name)
        return getattr(self.inner, name)
