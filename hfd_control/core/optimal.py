"""Causal energy-optimal allocator: LQ preview through the exact null space (thesis Ch. 5 view).

The forces are ``u = u0 + N(z) v`` with ``N`` the exact discrete null space of the sampled plant
(:func:`~hfd_control.core.nullspace.dynamic_null_space`), so the table moves exactly as with
``u = u0`` whatever ``v`` is, and ``u0`` does not depend on ``v``. The heat
``J = Σ_k uᵀ R u`` (eq. 3.31) is then a linear-quadratic problem in ``v`` with ``u0`` an exogenous
signal (thesis Ch. 5: LQ control with a disturbance model is OCS allocation). With ``x_n`` the
state of ``N`` (``u − u0 = C_n x_n``, ``x_n⁺ = A_n x_n + B_n v``) and a small penalty
``ε v²`` the optimum is

.. math:: v[k] = -K x_n[k] - G^{-1} B_n^T \\hat b[k+1], \\qquad
          b[k] = \\sum_{j \\ge 0} (A_c^T)^j C_n^T R\\, u_0[k+j],

``K, G`` from the DARE of ``(A_n, B_n, C_nᵀRC_n, ε)``, ``A_c = A_n − B_n K``. With ``b`` from
the true future of ``u0`` it reaches the non-causal floor ``P_opt`` (checked in the tests); the
causal allocator uses the conditional mean ``b̂`` (certainty equivalence), so everything reduces
to forecasting ``u0`` over the decay time of ``A_c`` (the spectral-factor roots, ~5 ms here).

``u0``'s future is the nominal closed loop's response (plant model + the nominal controller, both
known) to the previewed reference and to the future table disturbance ``d``. ``d`` is measured
one sample late from the plant state (``d[k−1] = b_d⁺ (x[k] − A x[k−1] − B u[k−1])``, exact for
the ZOH plant) and forecast by a Kalman predictor whose structure is **identified from the
data** (:func:`identify_disturbance`): a DC level, the harmonics that stand out of a sliding
spectrum of the measured ``d`` (any frequency below 0.4 f_s), and a first-order coloured residual
whose pole and innovation come from the same window. Nothing of the scenario's disturbance is
read. Closed-form sums: ``b̂[k] = S ξ̂[k] + c[k]`` with ``S = CᵀRC_e + A_cᵀ S A_e`` (a Stein
equation) for the exogenous state ``ξ = [plant, controller, disturbance model]`` and ``c`` the
reference preview ``c[k] = A_cᵀ c[k+1] + W r[k]``, computed once for the planned trajectory
(``plan: scenario``, or the plan of ``/hfd/plan`` given by :meth:`OptimalAllocator.set_plan`,
``plan: topic``). Without a plan (``plan: hold``) the allocator takes ``r[k]`` with each sample
and previews its extrapolation (:func:`hold_preview`): ``c[k+1] = P r[k]``.

The LQ design and what follows from it for a loop and a disturbance model (Stein sums, reference
preview, per-sample maps) is :class:`NullSpacePreview`; the estimators (the disturbance model,
the controller fits, where they compute, their counters) are in :mod:`.optimal_identify`
(:class:`~.optimal_identify.OnlineIdentifier`), held by the :class:`OptimalAllocator`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
import scipy.linalg as sla
from scipy import signal

from .choices import AllocatorKind, ForecastKind, PlanSource
from .nominal_loop import NominalLoop
from .controller_id import ArxLayout, arx_loop, check_order, hold_theta
from .errors import ConfigError, DesignError
from .lti import DiscreteStateSpace
# the estimators (disturbance model, controller fits, where they compute) live in
# optimal_identify; their names stay importable from here
from .optimal_identify import (CUT_EXIT_SAMPLES, FIT_WAIT_S, NOT_READY,  # noqa: F401
                               DisturbanceModel, FitMode, Identified, OnlineIdentifier,
                               dare_doubling, disturbance_model, identify_disturbance)


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OptimalDesign:
    """Design knobs of the optimal allocator; none of them describes a disturbance.

    Defaults are chosen from the model (the LQ penalty relative to the heat weights, windows in
    periods of the identified content), documented in the scenario file, and the same for every
    cut and rate.
    """

    epsilon: float = 1e-4          # LQ penalty on v² relative to (r1 + r2) [-]
    window_s: float = 0.4          # identification window of the measured d [s]
    reidentify_s: float = 0.05     # time between two identifications [s]
    max_harmonics: int = 8         # harmonics kept per identification
    peak_ratio: float = 30.0       # a harmonic stands this far above the local spectrum [-]
    max_frequency_hz: float = 500.0  # upper end of the harmonic search (also <= 0.4 f_s) [Hz]
    dc_drift: float = 1e-3         # DC random-walk variance per sample, relative to the residual
    harmonic_drift_hz: float = 0.5  # bandwidth allowed to each harmonic's amplitude/phase [Hz]
    u0_tolerance_N: float = 1e-3   # [N] |u0 received − u0 of the model| counted as a mismatch
    min_force_N: float = 1e-3      # [N] a window whose |d| stays below this is not identified
    #: how u0's future is forecast: ``agnostic`` (the controller identified from the data,
    #: :mod:`.controller_id`) or ``model`` (the scenario's Table 3.1 controller)
    forecast: str = ForecastKind.AGNOSTIC.value
    controller_order: int = 3      # ARX order of the identified controller [samples]
    controller_memory_s: float = 1.0   # forgetting time of the controller identification [s]
    controller_reidentify_s: float = 0.05  # time between two controller identifications [s]
    #: a controller fit started at sample k takes effect at k + round(this / dt) (at least
    #: k + 1): the time a worker thread has to compute it off the sample path [s] (the
    #: CiA 402 presets: 5 ms, docs/optimal_allocator_agnostic.md)
    controller_fit_delay_s: float = 0.002
    #: a disturbance identification started at sample k takes effect at k + round(this / dt);
    #: 0 = within sample k itself, as the offline loop always did. A free-running allocator
    #: (hardware) computes every identification on the worker thread and applies it at
    #: k + max(1, that) at the earliest (later when not done by then: ``late_identifications``)
    reidentify_delay_s: float = 0.0
    #: where the planned move comes from: ``scenario`` (the scenario's ``trajectory:``),
    #: ``topic`` (the whole plan given once, :meth:`OptimalAllocator.set_plan`: /hfd/plan) or
    #: ``hold`` (no plan: ``r[k]`` with each sample, extrapolated by ``hold_order``)
    plan: str = PlanSource.SCENARIO.value
    #: ``plan: hold``: the future reference as ``r[k]`` held (0), at constant velocity (1,
    #: a_d = 0 ahead) or at constant acceleration (2) [-] (:func:`hold_preview`)
    hold_order: int = 2

    def __post_init__(self):
        def positive(name, lo=0.0):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > lo):
                raise ConfigError(f'allocator.optimal.{name} must be a finite number > {lo}, '
                                  f'got {v!r}')
        object.__setattr__(self, 'forecast',
                           ForecastKind.check(self.forecast, 'allocator.optimal.forecast'))
        check_order(self.controller_order)
        object.__setattr__(self, 'plan', PlanSource.check(self.plan, 'allocator.optimal.plan'))
        if not (isinstance(self.hold_order, int) and 0 <= self.hold_order <= 2):
            raise ConfigError('allocator.optimal.hold_order must be 0 (held), 1 (constant '
                              f'velocity) or 2 (constant acceleration), got {self.hold_order!r}')
        for name in ('epsilon', 'window_s', 'reidentify_s', 'max_frequency_hz', 'dc_drift',
                     'harmonic_drift_hz', 'u0_tolerance_N', 'min_force_N',
                     'controller_memory_s', 'controller_reidentify_s',
                     'controller_fit_delay_s'):
            positive(name)
        positive('peak_ratio', 1.0)
        if not (np.isfinite(self.reidentify_delay_s)
                and 0.0 <= self.reidentify_delay_s < self.reidentify_s):
            raise ConfigError('allocator.optimal.reidentify_delay_s must be >= 0 and < '
                              f'reidentify_s ({self.reidentify_s!r}), got '
                              f'{self.reidentify_delay_s!r}')
        if not (isinstance(self.max_harmonics, int) and 0 <= self.max_harmonics <= 32):
            raise ConfigError('allocator.optimal.max_harmonics must be an integer in 0..32, '
                              f'got {self.max_harmonics!r}')
        if self.reidentify_s > self.window_s:
            raise ConfigError('allocator.optimal.reidentify_s must be <= window_s, got '
                              f'{self.reidentify_s!r} > {self.window_s!r}')


# ---------------------------------------------------------------------------------------------
# LQ on the null-space state and its preview sums (shared with causal_limit.py)
# ---------------------------------------------------------------------------------------------
def null_space_lq(null: DiscreteStateSpace, R: np.ndarray, epsilon: float
                  ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(K, A_c, g)`` of the LQ problem ``min Σ uᵀRu + ε v²`` on ``x_n⁺ = A_n x_n + B_n v``,
    ``u − u0 = C_n x_n``, with ``ε = epsilon (r1 + r2)``: ``K = G⁻¹B_nᵀPA_n``,
    ``A_c = A_n − B_n K``, ``g = G⁻¹B_n`` (``G = ε + B_nᵀPB_n``, ``P`` from the DARE)."""
    A, B, C = null.A, null.B, null.C
    Rv = epsilon * float(R[0, 0] + R[1, 1])
    Q = C.T @ R @ C
    P = sla.solve_discrete_are(A, B, Q, np.array([[Rv]]))
    G = float((Rv + B.T @ P @ B)[0, 0])
    K = (B.T @ P @ A / G)[0]
    Ac = A - np.outer(B[:, 0], K)
    if np.max(np.abs(np.linalg.eigvals(Ac))) >= 1.0:
        raise DesignError('optimal allocator: the LQ loop on the null space is not stable')
    return K, Ac, B[:, 0] / G                      # g = G⁻¹ B_nᵀ


def stein(Ac: np.ndarray, A_e: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """``S`` with ``S = Q + A_cᵀ S A_e`` (``Q``: n_n × n_e)."""
    nn, ne = Q.shape
    M = np.eye(nn * ne) - np.kron(A_e.T, Ac.T)
    return np.linalg.solve(M, Q.reshape(-1, order='F')).reshape(nn, ne, order='F')


def stein_doubling(Ac: np.ndarray, A_e: np.ndarray, Q: np.ndarray, steps: int = 18
                   ) -> np.ndarray:
    """``S = Σ_j (A_cᵀ)^j Q A_e^j`` by doubling (``S ← S + (A_cᵀ)^m S A_e^m``, ``m = 2^i``):
    2·``steps`` small products instead of the Kronecker solve of :func:`stein` (n_n n_e
    unknowns), for an allocator that re-designs while it runs; converges while
    ``ρ(A_c) ρ(A_e) < 1`` (here ``ρ(A_c)^(2^18)`` is 0 to double precision)."""
    S = Q.copy()
    P, E = Ac.T.copy(), A_e.copy()
    for _ in range(steps):
        dS = P @ S @ E
        S = S + dS
        if np.max(np.abs(dS)) <= 1e-17 * np.max(np.abs(S)):
            break
        P = P @ P
        E = E @ E
    return S


def backward_preview(Ac: np.ndarray, r: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``c[k] = A_cᵀ c[k+1] + W r[k]`` backwards over the plan; after it, the rest value
    (``r`` held at ``r[-1]``); ``n + 3`` rows."""
    n = len(r)
    Act = Ac.T
    nn = Act.shape[0]
    tail = np.linalg.solve(np.eye(nn) - Act, W @ r[-1])
    lam, V = np.linalg.eig(Act)                 # modes of the backward recursion
    y_end = np.linalg.solve(V, tail)
    f = np.linalg.solve(V, (r @ W.T).T)         # (nn, n)
    y = np.empty((nn, n), dtype=complex)
    for i in range(nn):
        # y[k] = λ y[k+1] + f[k], run backwards from y[n] = y_end
        out, _ = signal.lfilter([1.0], [1.0, -lam[i]], f[i, ::-1], zi=[lam[i] * y_end[i]])
        y[i] = out[::-1]
    c = np.empty((n + 3, nn))
    c[:n] = np.real(V @ y).T
    c[n:] = tail
    return c


def hold_preview(Ac: np.ndarray, W: np.ndarray, dt: float, order: int) -> np.ndarray:
    """``P`` with ``c[k+1] = P r[k]`` when the reference ahead is ``r[k]`` extrapolated
    (``plan: hold``): ``c[k+1] = Σ_j M^j W T_{j+1} r[k]``, ``M = A_cᵀ``, ``T_m`` the move of
    ``r = (y_d, v_d, a_d)`` over ``m`` samples: the identity (``order`` 0: held),
    ``y_d + m dt v_d`` with ``a_d = 0`` ahead (1: constant velocity), or the constant-
    acceleration move (2). Closed forms with ``G = (I − M)⁻¹``: ``Σ_j M^j = G``,
    ``Σ_j (j+1) M^j = G²``, ``Σ_j (j+1)² M^j = (I + M) G³``."""
    M = Ac.T
    eye = np.eye(M.shape[0])
    G = np.linalg.inv(eye - M)
    if order == 0:
        return G @ W
    G2 = G @ G
    P = np.zeros_like(W)
    P[:, 0] = G @ W[:, 0]
    P[:, 1] = G @ W[:, 1] + dt * (G2 @ W[:, 0])
    if order == 2:
        G3 = (eye + M) @ G2 @ G                  # Σ_j (j+1)² M^j
        P[:, 2] = G @ W[:, 2] + dt * (G2 @ W[:, 1]) + 0.5 * dt ** 2 * (G3 @ W[:, 0])
    return P


# ---------------------------------------------------------------------------------------------
# the LQ design and its per-sample maps (pure)
# ---------------------------------------------------------------------------------------------
class NullSpacePreview:
    """What the LQ on the null space fixes once (``K``, ``A_c``, ``g``, ``CᵀR``) and the designs
    that follow from it for a nominal loop and a disturbance model: the Stein sum and reference
    preview (:meth:`redesign`), the per-sample maps (:meth:`maps`). Pure (reads only what the
    constructor fixed), so a worker thread may call it."""

    def __init__(self, null: DiscreteStateSpace, R: np.ndarray, loop: NominalLoop,
                 design: OptimalDesign):
        self.dt = null.dt
        self.An, self.Bn = null.A, null.B[:, 0]
        self.K, self.Ac, self.g = null_space_lq(null, R, design.epsilon)
        self.CtR = null.C.T @ R                   # (n_n, 2)
        self.bd_pinv = loop.b_d / float(loop.b_d @ loop.b_d)
        self.hold_order = design.hold_order
        #: the Kronecker solve for a fixed controller, doubling for one identified while it runs
        self.stein = stein if loop.register is None else stein_doubling

    def weight(self, loop: NominalLoop, S_cl: np.ndarray) -> np.ndarray:
        """``W`` of the reference preview ``c[k] = A_cᵀ c[k+1] + W r[k]``."""
        return self.CtR @ loop.D_r + self.Ac.T @ S_cl @ loop.B_r      # (n_n, 3)

    def redesign(self, loop: NominalLoop, hold: bool, ref: np.ndarray, E: np.ndarray,
                 k0: int) -> Tuple[np.ndarray, np.ndarray]:
        """``(S_cl, P)`` of ``loop`` (plan hold: :func:`hold_preview`), else ``(S_cl, E)`` with
        the preview of the plan ``ref`` from sample ``k0`` on written into ``E`` (in place;
        untouched without a plan)."""
        S_cl = stein_doubling(self.Ac, loop.A, self.CtR @ loop.C)
        W = self.weight(loop, S_cl)
        if hold:
            return S_cl, hold_preview(self.Ac, W, self.dt, self.hold_order)
        n_ref = len(ref)
        if n_ref:
            c = backward_preview(self.Ac, ref[k0:], W)
            E[k0:, 3:] = c[1:n_ref - k0 + 2]
        return S_cl, E

    def maps(self, loop: NominalLoop, model: DisturbanceModel) -> tuple:
        """The per-sample maps of ``loop`` with ``model``: ``output``
        ``[x̂_d'; v; d_meas] = M_o [X; z, r, c]`` and ``update``
        ``[X'; u0 residual] = M_u [X; u0, u, v̂, z, r]``."""
        nl, nn, nc, nd = loop.n, self.An.shape[0], loop.n - 4, model.n
        # exogenous ξ = [x_cl, x_d]: A_e = [[A_cl, B_d C_d], [0, A_d]]
        ne = nl + nd
        A_e = np.zeros((ne, ne))
        A_e[:nl, :nl] = loop.A
        A_e[:nl, nl:] = np.outer(loop.B_d, model.C)
        A_e[nl:, nl:] = model.A
        Q = np.zeros((nn, ne))
        Q[:, :nl] = self.CtR @ loop.C
        S = self.stein(self.Ac, A_e, Q)
        Br = np.vstack([loop.B_r, np.zeros((nd, 3))])
        # state X = [x_n, x_null, x_pid, x_d, x_prev, u_prev]
        sn, snull = slice(0, nn), slice(nn, nn + 4)
        sp = slice(snull.stop, snull.stop + nc)
        sd = slice(sp.stop, sp.stop + nd)
        sx, su = slice(sd.stop, sd.stop + 4), slice(sd.stop + 4, sd.stop + 6)
        nX = su.stop
        # output(z[k]): inputs [z, r[k], c[k+1]] -> [x̂_d[k|k−1]; v[k]; d[k−1]]
        iz, ir, ic = nX + np.arange(4), nX + 4 + np.arange(3), nX + 7 + np.arange(nn)
        Mo = np.zeros((nd + 2, nX + 7 + nn))
        # d[k−1] = b_d⁺ (z[k] − A_p x_prev − B_u u_prev)   (exact for the ZOH plant)
        Md = np.zeros(Mo.shape[1])
        Md[iz] = self.bd_pinv
        Md[sx] = -self.bd_pinv @ loop.A_p
        Md[su] = -self.bd_pinv @ loop.B_u
        Mo[nd + 1] = Md
        # x̂_d[k|k−1] = A_d (I − L C_d) x̂_d[k−1|k−2] + A_d L d[k−1]
        Mxd = np.zeros((nd, Mo.shape[1]))
        Mxd[:, sd] = model.A @ (np.eye(nd) - np.outer(model.L, model.C))
        Mxd += np.outer(model.A @ model.L, Md)
        Mo[:nd] = Mxd
        # ξ[k] = [z − x_null, x_pid, x̂_d[k|k−1]];  b̂[k+1] = S (A_e ξ + B_r r[k]) + c[k+1]
        Mxi = np.zeros((ne, Mo.shape[1]))
        Mxi[:4, iz] = np.eye(4)
        Mxi[:4, snull] = -np.eye(4)
        Mxi[4:nl, sp] = np.eye(nc)
        Mxi[nl:] = Mxd
        Mb = S @ A_e @ Mxi
        Mb[:, ir] += S @ Br
        Mb[:, ic] += np.eye(nn)
        # v[k] = −K x_n[k] − G⁻¹B_nᵀ b̂[k+1]
        Mo[nd] = -self.g @ Mb
        Mo[nd, sn] -= self.K
        # update(k): inputs [u0, u, v̂, z, r[k]] -> [X(k+1); u0 residual]
        ju0, ju, jv = nX + np.arange(2), nX + 2 + np.arange(2), nX + 4
        jz, jr = nX + 5 + np.arange(4), nX + 9 + np.arange(3)
        Mu = np.zeros((nX + 2, nX + 12))
        Mu[sn, sn] = self.An                        # x_n[k+1] = A_n x_n + B_n v̂
        Mu[sn, jv] = self.Bn
        Mu[snull, snull] = loop.A_p                  # x_null[k+1] = A_p x_null + B_u (u − u0)
        Mu[snull, ju] = loop.B_u
        Mu[snull, ju0] = -loop.B_u
        xi_cl = np.zeros((nl, nX + 12))              # ξ_cl[k] = [z − x_null, x_pid]
        xi_cl[:4, jz] = np.eye(4)
        xi_cl[:4, snull] = -np.eye(4)
        xi_cl[4:, sp] = np.eye(nc)
        if loop.register is None:
            Mu[sp] = loop.A[4:] @ xi_cl              # the PID copy
            Mu[sp, jr[0]:jr[-1] + 1] += loop.B_r[4:]
        else:                                        # the register, from the measured u0
            A_x, B_x, E_u = loop.register
            Mu[sp] = A_x @ xi_cl
            Mu[sp, jr[0]:jr[-1] + 1] += B_x
            Mu[sp, ju0[0]:ju0[-1] + 1] += E_u
        Mu[sd, sd] = np.eye(nd)                      # x̂_d is output()'s
        Mu[sx, jz] = np.eye(4)
        Mu[su, ju] = np.eye(2)
        Mr = loop.C @ xi_cl                          # u0 residual = C ξ_cl + D_r r − u0
        Mr[:, jr[0]:jr[-1] + 1] += loop.D_r
        Mr[:, ju0] -= np.eye(2)
        Mu[nX:] = Mr
        return Mo, Mu, S, Br, sd, nX, nd


# ---------------------------------------------------------------------------------------------
# the allocator
# ---------------------------------------------------------------------------------------------
def _counter(name: str, doc: str) -> property:
    """A counter of the allocator's :class:`~.optimal_identify.OnlineIdentifier`, read here."""
    return property(lambda self: getattr(self.identifier, name), doc=doc)


class OptimalAllocator:
    """Causal LQ-preview allocator (see the module docstring).

    ``output(z)`` gives ``v[k]`` from the state after sample ``k−1`` and the plant state
    ``z = (z1, z2, ż1, ż2)`` [m, m/s] of sample ``k`` (which reveals ``d[k−1]``);
    ``update(u0_1, u0_2, u1, u2, v_applied)`` then takes the rest of sample ``k``.
    ``reference`` is the planned ``(y_d, v_d, a_d)`` per sample, ``(n, 3)`` (the move is known
    before it starts, as the thesis' feedforward assumes); with ``design.plan`` topic it may be
    None until :meth:`set_plan`; with ``hold`` it is not used: ``output(z, r)`` takes ``r[k]``.
    The LQ design is :attr:`lq` (:class:`NullSpacePreview`); what it identifies while it runs
    (disturbance model, controller fits, their scheduling and counters) is :attr:`identifier`
    (:class:`~.optimal_identify.OnlineIdentifier`).
    """

    kind = AllocatorKind.OPTIMAL
    #: ``update`` needs the plant state ``z`` of the sample (the node subscribes to it)
    needs_state = True

    def __init__(self, null: DiscreteStateSpace, R: np.ndarray, loop: NominalLoop,
                 reference: np.ndarray, design: OptimalDesign = OptimalDesign(),
                 default_pole: Optional[float] = None, model_recovery: bool = False):
        self.design = design
        self.model_recovery = model_recovery
        self.dt = null.dt
        self.loop = loop
        self.lq = lq = NullSpacePreview(null, R, loop, design)
        # the LQ's matrices under the names the bounded allocator and the tests read
        self._An, self._Bn, self.K, self.Ac, self._g, self._CtR = \
            lq.An, lq.Bn, lq.K, lq.Ac, lq.g, lq.CtR
        # Stein equation for the closed-loop part: S_cl = CᵀR C_e + A_cᵀ S_cl A_e
        self._S_cl = lq.stein(self.Ac, loop.A, self._CtR @ loop.C)
        W = lq.weight(loop, self._S_cl)
        #: plan hold: r[k] comes with each sample (output(z, r)); c[k+1] = P r[k]
        self.needs_reference = design.plan == PlanSource.HOLD
        self._P: Optional[np.ndarray] = None
        self._r = np.zeros(3)
        # no plan yet (topic) or none (hold): no rows (_n_ref 0)
        self._ref, self._n_ref = np.empty((0, 3)), 0
        self._E = np.empty((0, 3 + self.Ac.shape[0]))
        if self.needs_reference:
            self._P = hold_preview(self.Ac, W, self.dt, design.hold_order)
        elif reference is not None:
            self._set_reference(reference, W)
        self._loop0 = loop
        self._k = 0
        self.dmodel: Optional[DisturbanceModel] = None
        self.identifier = OnlineIdentifier(self, design, self.dt, R, loop, default_pole)
        #: the identified controller (forecast agnostic): its ARX layout, else None
        self.layout = self.identifier.layout
        #: samples from an identification's start to the sample it takes effect (0: the same)
        self.identify_delay = self.identifier.identify_delay
        if self.layout is not None:
            #: samples from a fit's start to the sample it takes effect (>= 1; 1 = the next)
            self.fit_delay = self.identifier.fit_delay
        self.reset()

    identifications = _counter('identifications', 'disturbance identifications applied')
    redesigns = _counter('redesigns', 'identifications that changed the disturbance model')
    controller_fits = _counter('controller_fits', 'least-squares fits of the controller')
    controller_switches = _counter('controller_switches', 'switches to a fitted controller')
    late_fits = _counter('late_fits', 'samples a free-running fit was not ready when due')
    late_identifications = _counter('late_identifications',
                                    'samples a free-running identification was not ready')
    cut_exits = _counter('cut_exits', 'cuts ended (the measured force vanished)')

    @property
    def fit_mode(self) -> str:
        """Where fits and identifications compute (:meth:`set_fit_mode`)."""
        return self.identifier.fit_mode

    @property
    def last_frequencies(self) -> Tuple[float, ...]:
        """The harmonics [Hz] of the disturbance model used for the most samples so far (the
        empty model only if no harmonic was ever found)."""
        return self.identifier.last_frequencies

    def set_fit_mode(self, mode: str) -> None:
        """:meth:`~.optimal_identify.OnlineIdentifier.set_fit_mode`: ``inline``, ``lockstep``
        or ``free``."""
        self.identifier.set_fit_mode(mode)

    @classmethod
    def agnostic(cls, null: DiscreteStateSpace, R: np.ndarray, plant_model: DiscreteStateSpace,
                 reference: np.ndarray, design: OptimalDesign = OptimalDesign(),
                 model_recovery: bool = False) -> 'OptimalAllocator':
        """The allocator that knows the plant but not the nominal controller: it identifies the
        controller from the measured ``u0``, state and reference (:mod:`.controller_id`), and
        forecasts with the hold predictor ``u0[k] = u0[k−1]`` until the first fit."""
        loop = cls._hold_loop(plant_model, ArxLayout(design.controller_order))
        return cls(null, R, loop, reference, design, model_recovery=model_recovery)

    def _set_reference(self, reference, W: np.ndarray) -> None:
        """The plan ``reference`` ``(n, 3)`` and its preview ``c`` with ``W``."""
        self._c = backward_preview(self.Ac, np.asarray(reference, dtype=float), W)
        self._ref = np.asarray(reference, dtype=float)
        self._n_ref = n_ref = len(self._ref)
        # per-sample exogenous inputs of output(): [r[k], c[k+1]]; one row more after the plan
        ref_ext = np.vstack([self._ref, self._ref[-1:]])
        self._E = np.hstack([ref_ext[:n_ref + 1], self._c[1:n_ref + 2]])

    @property
    def needs_plan(self) -> bool:
        """``plan: topic`` and no plan given yet (:meth:`set_plan`)."""
        return self._n_ref == 0 and not self.needs_reference

    def set_plan(self, reference) -> None:
        """Take the whole planned move ``reference`` ``(n, 3)`` [m, m/s, m/s²] (``plan:
        topic``: from /hfd/plan) before sample 0: the same allocator as one built with it."""
        if self.needs_reference:
            raise ConfigError('the optimal allocator with allocator.optimal.plan hold takes no '
                              'plan (it reads r[k] of every sample); use plan topic')
        if self._k != 0:
            raise ConfigError(f'the optimal allocator takes its plan before sample 0, got it at '
                              f'sample {self._k}')
        ref = np.asarray(reference, dtype=float)
        if ref.ndim != 2 or ref.shape[1] != 3 or len(ref) < 1 or not np.all(np.isfinite(ref)):
            raise ConfigError('a plan must be finite (y_d, v_d, a_d) rows, shape (n >= 1, 3), '
                              f'got shape {ref.shape}')
        self._set_reference(ref, self.lq.weight(self.loop, self._S_cl))

    @staticmethod
    def _hold_loop(plant_model: DiscreteStateSpace, layout: ArxLayout) -> NominalLoop:
        B = plant_model.B
        return arx_loop(plant_model.A, B[:, :2], B[:, 2], hold_theta(layout), layout)

    # -- design helpers -------------------------------------------------------------------
    def _set_model(self, model: DisturbanceModel, xd: Optional[np.ndarray] = None) -> None:
        """Switch to ``model`` with the disturbance state ``xd`` (default zero) and its
        per-sample maps (:meth:`NullSpacePreview.maps`)."""
        self._install(self.lq.maps(self.loop, model), model, xd)

    def _maps(self, loop: NominalLoop, model: DisturbanceModel) -> tuple:
        """:meth:`NullSpacePreview.maps` (pure: a worker thread may call it)."""
        return self.lq.maps(loop, model)

    def _install(self, maps: tuple, model: DisturbanceModel,
                 xd: Optional[np.ndarray] = None) -> None:
        """Put the maps of :meth:`_maps` in place; the states are kept, ``x̂_d`` := ``xd``."""
        Mo, Mu, S, Br, sd, nX, nd = maps
        xd = np.zeros(model.n) if xd is None else xd
        X = self._X if self.dmodel is not None else np.zeros(nX)
        newX = np.zeros(nX)
        if self.dmodel is not None:
            os_ = self._sd
            newX[:os_.start] = X[:os_.start]
            newX[sd.stop:] = X[os_.stop:]
        newX[sd] = xd
        self._X, self._sd, self._nX, self._nd = newX, sd, nX, nd
        self._Mo, self._Mu, self._S, self._Br = Mo, Mu, S, Br
        self._XO = np.zeros(Mo.shape[1])
        self._XU = np.zeros(Mu.shape[1])
        self.dmodel = model

    def _redesign(self, loop: NominalLoop, k0: int, copy: bool = False):
        """``(S_cl, P or E)`` of ``loop`` with the preview from ``k0`` (:meth:`NullSpacePreview.
        redesign`), into a copy of ``E`` (``copy``: a worker's) or ``E`` itself."""
        E = self._E.copy() if copy and not self.needs_reference else self._E
        return self.lq.redesign(loop, self.needs_reference, self._ref, E, k0)

    def _preview(self, loop: NominalLoop) -> None:
        """``loop`` and its reference preview ``c`` (the per-sample maps not rebuilt)."""
        self.loop = loop
        S_cl, P_or_E = self._redesign(loop, min(self._k, self._n_ref - 1))
        self._S_cl = S_cl
        if self.needs_reference:
            self._P = P_or_E

    def _switch(self, fit) -> None:
        """Take a controller fit's design (:class:`~.optimal_identify._Fit`): its loop, Stein
        sum and preview, and its maps (made again if the disturbance model changed since)."""
        self.loop, self._S_cl = fit.loop, fit.S_cl
        if self.needs_reference:
            self._P = fit.E
        else:
            self._E = fit.E
        maps = fit.maps if fit.dmodel is self.dmodel else self.lq.maps(fit.loop, self.dmodel)
        self._install(maps, self.dmodel, self._X[self._sd].copy())

    # -- per-sample interface ---------------------------------------------------------------
    def output(self, z=None, r=None) -> float:
        """``v[k]`` from the state after sample ``k−1`` and the plant state ``z[k]``
        ``(z1, z2, ż1, ż2)`` [m, m/s] of this sample (it measures ``d[k−1]``); ``plan: hold``:
        and the reference ``r[k] = (y_d, v_d, a_d)`` [m, m/s, m/s²] of this sample."""
        if z is None:
            raise ConfigError('the optimal allocator needs the plant state z of every sample '
                              '(/hfd/joint_states)')
        if self._n_ref == 0:
            if not self.needs_reference:
                raise ConfigError('the optimal allocator with allocator.optimal.plan topic has '
                                  'no plan yet (set_plan: the plan of /hfd/plan)')
            if r is None:
                raise ConfigError('the optimal allocator with allocator.optimal.plan hold needs '
                                  'the reference r[k] = (y_d, v_d, a_d) of every sample '
                                  '(/hfd/reference)')
        k = self._k
        self.identifier.join_due(k)
        nX, nd = self._nX, self._nd
        XO = self._XO
        XO[:nX] = self._X
        z1, z2, dz1, dz2 = z
        XO[nX:nX + 4] = (z1, z2, dz1, dz2)
        if self._n_ref == 0:                     # plan hold: [r[k], P r[k]]
            rk = self._r
            rk[0], rk[1], rk[2] = r
            XO[nX + 4:nX + 7] = rk
            np.dot(self._P, rk, out=XO[nX + 7:])  # c[k+1] = P r[k], in place
        else:
            XO[nX + 4:] = self._E[k if k < self._n_ref else self._n_ref]
        out = self._Mo @ XO
        self._X[self._sd] = out[:nd]
        self._v = float(out[nd])
        self._z = (z1, z2, dz1, dz2)
        if k > 0:
            self.identifier.measured(out[nd + 1])
        return self._v

    def update(self, u0_1, u0_2, u1, u2, v_applied, z=None) -> None:
        """Advance with sample ``k`` (``z`` is the one :meth:`output` took; ignored here)."""
        k = self._k
        nX = self._nX
        XU = self._XU
        XU[:nX] = self._X
        # with model recovery the LQ state follows the allocator's own v, not the handler's v̂:
        # a low-pass correction v̂ − v is the handler's to plan and unwind over its horizon, and
        # the LQ would fight it (measured: 46.8 W at ±100 N without, 1.02 W with)
        XU[nX:nX + 5] = (u0_1, u0_2, u1, u2, self._v if self.model_recovery else v_applied)
        XU[nX + 5:nX + 9] = self._z
        XU[nX + 9:] = self._r if self._n_ref == 0 else \
            self._ref[k if k < self._n_ref else self._n_ref - 1]
        out = self._Mu @ XU
        self._X = out[:nX]
        r1, r2 = out[nX], out[nX + 1]
        tol = self.design.u0_tolerance_N
        miss = r1 > tol or r1 < -tol or r2 > tol or r2 < -tol
        if miss:
            self.mismatches += 1
        self._k = k + 1
        if self.layout is not None:
            self.identifier.updated(self._X, miss)

    def reset(self) -> None:
        ident = self.identifier
        ident._cancel_fit()
        self._k = 0
        if self.layout is not None and self.loop is not self._loop0:
            self._preview(self._loop0)              # back to the hold predictor
        ident.reset()
        self.dmodel = None
        self._set_model(ident.empty_model())
        self.mismatches = 0
        self.proxy = (0.0, 0.0)
        self._v = 0.0
        self._z = (0.0, 0.0, 0.0, 0.0)
