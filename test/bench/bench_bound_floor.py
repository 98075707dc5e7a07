"""Benchmark: the non-causal energy floor UNDER the ±100 N low-passed force bound (issue 19).

Run: ``.venv/bin/python test/bench/bench_bound_floor.py [--limit 100] [--move-ms 1]
[--rate 1000|2000] [--scenario FILE] [--controller full] [--no-raw] [--save NPZ]``.
Prints the figures; no assertion (test/test_bound_floor.py checks the QP on the 1 kHz preset).

**What it computes.** Through the exact null space ``u = u0 + N(z) v`` the table moves as with
``u = u0`` whatever ``v`` is, so the least heat of a run under the bound is a convex QP in ``v``
alone, ``u0`` the logged nominal forces (any allocator's run has the same ``u0``)::

    min  Σ_k (u0[k] + Δu[k])ᵀ R (u0[k] + Δu[k])              (eq. 3.31, R = diag(Km1⁻², Km2⁻²))
    s.t. |F16(u0 + Δu)_i[k]| ≤ limit   (i = 1, 2; every move boundary)
         |u1[k]| ≤ 444 N, |u2[k]| ≤ 1000 N                   (every sample)

with ``Δu = N v``, ``F16`` the same 3rd-order 16 Hz Butterworth the metrics apply
(:func:`~hfd_control.core.filters.lowpass_block`), ``v`` free and non-causal (it knows the whole
run). Tractable form: ``v`` held over moves of ``move_ms`` (1 ms: 10 samples at 10 kHz) with the
sampled dynamics evaluated **exactly** inside each move (the lifted system
``s[m+1] = A^L s[m] + Σ_{l<L} A^l B v[m]``, the forces at every sample of the move a linear map
of ``(s[m], v[m])``), the states of ``N`` and of ``F16(N v)`` as variables (banded KKT), solved by
Clarabel (interior point). The low-passed bound is imposed at every move boundary (at 1 ms the
16 Hz output moves by < 0.1 N between two points near its extremum) and checked afterwards at
every sample; the raw bounds are imposed at every sample where a solve without them crossed
them (constraint generation, repeated until none is crossed).

The causal analogue (:func:`causal_mpc`, ``--causal-horizon-ms``, default 100): a certainty-
equivalent MPC with only the information of :mod:`hfd_control.core.causal_limit` (the planned
reference and the cut's deterministic part previewed, the noise predicted by its own model). It
is a causal policy, so its heat is an upper bound on the least causal heat under the bound.

The same QP without the low-passed bound is the held-move version of the unconstrained floor
``P_opt`` (docs/design_basis.md §3; 0.081 W on the reference): printed as a check of the
parametrisation. Without ``--no-raw`` the raw rows are on, as in the run's figures.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp

from hfd_control.core.filters import lowpass_apply, lowpass_block
from hfd_control.core.lti import DiscreteStateSpace
from hfd_control.core.machine import scenario_machine_plant
from hfd_control.core.metrics import energy_floor
from hfd_control.core.nullspace import dynamic_null_space
from hfd_control.core.saturation import diag2
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline


def balanced(Z: DiscreteStateSpace) -> DiscreteStateSpace:
    """``Z`` in balanced coordinates (square-root method on the Gramians): the companion forms
    of ``N`` and ``F`` carry coefficients up to ~300 and make the interior point's KKT system
    numerically singular; the same input-output map, states of comparable scale."""
    import scipy.linalg as sla
    A, B, C = Z.A, Z.B, Z.C
    Wc = sla.solve_discrete_lyapunov(A, B @ B.T)
    Wo = sla.solve_discrete_lyapunov(A.T, C.T @ C)
    Lc = sla.cholesky(Wc + 1e-14 * np.trace(Wc) * np.eye(len(A)), lower=True)
    Lo = sla.cholesky(Wo + 1e-14 * np.trace(Wo) * np.eye(len(A)), lower=True)
    U, S, Vt = np.linalg.svd(Lo.T @ Lc)
    T = Lc @ Vt.T / np.sqrt(S)
    Ti = (U / np.sqrt(S)).T @ Lo.T
    return DiscreteStateSpace(Ti @ A @ T, Ti @ B, C @ T, Z.D, Z.dt)


def lifted(Z: DiscreteStateSpace, L: int):
    """``(A^L, S_L, Γ, Λ)``: the state after a held move and the outputs at its ``L`` samples,
    ``y[mL+i] = Γ_i s[m] + Λ_i v[m]`` (rows ``i·p .. i·p+p−1``, ``p`` outputs)."""
    A, B, C = Z.A, Z.B[:, 0], Z.C
    n, p = A.shape[0], C.shape[0]
    Gam, Lam = np.zeros((L * p, n)), np.zeros(L * p)
    Ai, Si = np.eye(n), np.zeros(n)
    for i in range(L):
        Gam[i * p:(i + 1) * p] = C @ Ai
        Lam[i * p:(i + 1) * p] = C @ Si
        Si = Si + Ai @ B
        Ai = A @ Ai
    return Ai, Si, Gam, Lam


def bounded_floor(u0: np.ndarray, null: DiscreteStateSpace, F: DiscreteStateSpace, R: np.ndarray,
                  L: int, limit, raw, verbose: bool = False):
    """``v`` per sample (held moves of ``L``) of the least-heat allocation under the bounds.

    ``limit``: low-passed bound [N] (None: none); ``raw``: (|u1|, |u2|) [N] (None: none)."""
    import clarabel
    Z = null.series(DiscreteStateSpace.static(np.eye(2), null.dt).stack_outputs(diag2(F)))
    if np.any(Z.D != 0):
        raise ValueError('the null-space map must be strictly proper')
    Z = balanced(Z)
    n_s = Z.n_states
    AL, SL, Gam, Lam = lifted(Z, L)
    n = len(u0)
    M = -(-n // L)
    up = np.zeros((M * L, 2))
    up[:n] = u0
    w = np.array([R[0, 0], R[1, 1]]) / R[1, 1]                 # heat weights, u2 = 1
    # per-move blocks: Δu rows of Γ/Λ (outputs 0, 1 of each sample), weighted
    idx_du = np.array([i * 4 + c for i in range(L) for c in (0, 1)])
    G_du, L_du = Gam[idx_du], Lam[idx_du]                      # (2L, n_s), (2L,)
    Wd = np.tile(w, L)
    Hm = np.column_stack([G_du, L_du])                         # [s; v] -> Δu over the move
    Pm = Hm.T @ (Wd[:, None] * Hm)                             # (n_s+1)²
    nb = n_s + 1
    nvar = M * nb + n_s                                        # [s_0, v_0, ..., s_M]
    # cost: Σ_m [s;v]ᵀ Pm [s;v] + 2 (Hmᵀ W u0_m)ᵀ [s;v]  (the last move's padding weighs 0)
    pad_w = np.ones(M * L)
    pad_w[n:] = 0.0
    P = sp.kron(sp.eye(M), sp.csc_matrix(Pm), format='csc')
    if n < M * L:                                              # last move: padded samples out
        wl = Wd * np.repeat(pad_w[(M - 1) * L:], 2)
        P = P.tolil()
        sl = slice((M - 1) * nb, M * nb)
        P[sl, sl] = Hm.T @ (wl[:, None] * Hm)
        P = P.tocsc()
    P = sp.block_diag([P, sp.csc_matrix((n_s, n_s))], format='csc')
    U = up.reshape(M, 2 * L) * (Wd * np.repeat(pad_w, 2).reshape(M, 2 * L))
    q = np.concatenate([(U @ Hm).ravel(), np.zeros(n_s)])
    # dynamics: s_{m+1} − A^L s_m − S_L v_m = 0, s_0 = 0
    Ablk = sp.hstack([sp.csc_matrix(-AL), sp.csc_matrix(-SL[:, None])])
    first = sp.hstack([sp.eye(n_s), sp.csc_matrix((n_s, nvar - n_s))])
    Eq = sp.kron(sp.eye(M), Ablk)                              # (M n_s, M nb)
    # +s_{m+1}: column of s_{m+1} is (m+1) nb
    I_next = sp.lil_matrix((M * n_s, nvar))
    for m in range(M):
        I_next[m * n_s:(m + 1) * n_s, (m + 1) * nb:(m + 1) * nb + n_s] = np.eye(n_s)
    Aeq = sp.vstack([first, sp.hstack([Eq, sp.csc_matrix((M * n_s, n_s))]) + I_next.tocsc()],
                    format='csc')
    beq = np.zeros(Aeq.shape[0])
    ineq_A, ineq_b = [], []
    if limit is not None:
        # F16(u0 + Δu)[mL] = F16(u0)[mL] + C_lp s_m   (D = 0)
        lpu0 = lowpass_of(up, F)
        C_lp = Z.C[2:4]
        for c in (0, 1):
            sel = sp.lil_matrix((M, nvar))
            for m in range(M):
                sel[m, m * nb:m * nb + n_s] = C_lp[c]
            sel = sel.tocsc()
            ineq_A += [sel, -sel]
            ineq_b += [limit - lpu0[::L, c][:M], limit + lpu0[::L, c][:M]]
    raw_rows: set = set()

    def solve():
        As = [Aeq] + ineq_A
        bs = [beq] + ineq_b
        if raw is not None and raw_rows:
            ks = np.array(sorted(raw_rows))
            rr, cc, vv, bb_hi, bb_lo = [], [], [], [], []
            for r_i, (k, c) in enumerate(ks):
                m, i = divmod(int(k), L)
                row = i * 4 + c
                cols = np.arange(m * nb, m * nb + n_s)
                rr += [r_i] * (n_s + 1)
                cc += list(cols) + [m * nb + n_s]
                vv += list(Gam[row]) + [Lam[row]]
                bb_hi.append(raw[c] - up[k, c])
                bb_lo.append(raw[c] + up[k, c])
            Ar = sp.csc_matrix((vv, (rr, cc)), shape=(len(ks), nvar))
            As += [Ar, -Ar]
            bs += [np.array(bb_hi), np.array(bb_lo)]
        A = sp.vstack(As, format='csc')
        b = np.concatenate(bs)
        cones = [clarabel.ZeroConeT(Aeq.shape[0])]
        if A.shape[0] > Aeq.shape[0]:
            cones.append(clarabel.NonnegativeConeT(A.shape[0] - Aeq.shape[0]))
        st = clarabel.DefaultSettings()
        st.verbose = verbose
        st.tol_gap_abs = st.tol_gap_rel = 1e-9
        st.max_iter = 200
        sol = clarabel.DefaultSolver(sp.triu(2 * P, format='csc'), 2 * q, A, b, cones,
                                     st).solve()
        x = np.asarray(sol.x)
        return np.repeat(x[:M * nb].reshape(M, nb)[:, n_s], L)[:n], str(sol.status)

    rounds = 0
    while True:
        v, status = solve()
        rounds += 1
        if raw is None:
            break
        du = simulate(null, v)
        u = u0 + du
        over = [(int(k), c) for c in (0, 1)
                for k in np.flatnonzero(np.abs(u[:, c]) > raw[c] + 1e-6)]
        new = set(over) - raw_rows
        if not new or rounds >= 8:
            break
        # the crossed samples and their neighbours in the move (the peak may move by a sample)
        for k, c in new:
            for kk in range(max(0, k - 3), min(n, k + 4)):
                raw_rows.add((kk, c))
    return v, status, rounds, len(raw_rows)


def lowpass_of(u: np.ndarray, F: DiscreteStateSpace) -> np.ndarray:
    """``F(u)`` per channel from rest (the block the bound is written with)."""
    from scipy import signal
    out = np.empty_like(u)
    for c in range(u.shape[1]):
        out[:, c] = signal.dlsim((F.A, F.B, F.C, F.D, F.dt), u[:, c])[1][:, 0]
    return out


def simulate(null: DiscreteStateSpace, v: np.ndarray) -> np.ndarray:
    """``N v`` from rest [N] (n×2)."""
    from scipy import signal
    return signal.dlsim((null.A, null.B, null.C, null.D, null.dt), v)[1]


def causal_mpc(sc, u0: np.ndarray, d: np.ndarray, null: DiscreteStateSpace, F: DiscreteStateSpace,
               limit: float, horizon_ms: int = 100, L: int = 10) -> np.ndarray:
    """``v`` per sample of a causal certainty-equivalent MPC under the low-passed bound.

    Every ``L`` samples (1 ms at 10 kHz) it chooses ``horizon_ms`` held 1 ms moves of ``v``
    (zero after them) minimising the heat of ``u = û0 + N v`` at every sample of the horizon,
    subject to ``|F16(u)| ≤ limit`` at every move boundary (hard; DAQP), and applies the first
    move. ``û0`` uses the information of :mod:`hfd_control.core.causal_limit`: the planned
    reference and the cut's deterministic part previewed (the ``u0`` of the noise-free cut: the
    nominal loop is linear), the loop's state driven by the noise so far (``d`` up to ``k − 1``)
    and the noise's own ``H_d`` predictor ``E[d_n[k+i]] = p^{i+1} d_n[k−1]``, never the future
    noise. A causal policy: an upper bound on the least causal heat under the bound."""
    import dataclasses

    import daqp
    from scipy import signal

    from hfd_control.core.disturbance import disturbance_sequence
    from hfd_control.core.nominal import NominalController
    from hfd_control.core.nominal_loop import NominalLoop
    dt, n = sc.dt, len(u0)
    R = sc.motors.R
    w = np.array([R[0, 0], R[1, 1]]) / R[1, 1]
    cfg = sc.disturbance
    quiet = dataclasses.replace(cfg, noise_sigma=0.0)
    dn = d - disturbance_sequence(quiet, dt, n, sc.seed)
    window = disturbance_sequence(dataclasses.replace(quiet, dc=1.0, harmonics=()), dt, n, 0)
    loop = NominalLoop.build(scenario_machine_plant(sc).model,
                             NominalController(sc.plant, sc.controller, dt))
    sysn = (loop.A, loop.B_d[:, None], loop.C, np.zeros((2, 1)), dt)
    _, u0n, xin = signal.dlsim(sysn, dn)               # the noise's part of u0, its loop state
    u0det = u0 - u0n
    p = float(np.exp(-2 * np.pi * cfg.noise_cutoff * dt))
    H, Hs = horizon_ms, horizon_ms * L
    Phi = np.zeros((Hs, 2, loop.n))                     # C A^j: the loop's free response
    Aj = np.eye(loop.n)
    for j in range(Hs):
        Phi[j] = loop.C @ Aj
        Aj = loop.A @ Aj
    _, Psi, _ = signal.dlsim(sysn, p ** (np.arange(Hs) + 1.0))   # to the predicted noise
    Z = balanced(null.series(DiscreteStateSpace.static(np.eye(2), dt).stack_outputs(diag2(F))))
    ns = Z.n_states
    AL, SL, _, _ = lifted(Z, L)
    Phz = np.zeros((Hs, 4, ns))                         # Z's free response
    Aj = np.eye(ns)
    for j in range(Hs):
        Phz[j] = Z.C @ Aj
        Aj = Z.A @ Aj
    zz = Z.copy()
    zz.reset()
    pulse = np.array([zz.step((1.0 if j < L else 0.0,)).copy() for j in range(Hs)])
    T = np.zeros((Hs, 4, H))                            # response to each unit move
    for b in range(H):
        T[b * L:, :, b] = pulse[:Hs - b * L]
    Tdu = T[:, :2].transpose(1, 0, 2).reshape(2 * Hs, H)          # channel-major rows
    Pdu = Phz[:, :2].transpose(1, 0, 2).reshape(2 * Hs, ns)
    Wv = np.repeat(w, Hs)
    Hq = Tdu.T @ (Wv[:, None] * Tdu)
    Hq += 1e-9 * np.max(np.diag(Hq)) * np.eye(H)
    pts = np.arange(L, Hs, L)                           # the bound at every move boundary
    Tlp = T[pts][:, 2:4].transpose(1, 0, 2).reshape(2 * len(pts), H)
    Plp = Phz[pts][:, 2:4].transpose(1, 0, 2).reshape(2 * len(pts), ns)
    F2 = diag2(F)
    PhF = np.zeros((len(pts), 2, F2.n_states))          # F's free response (u0's part)
    Aj = np.eye(F2.n_states)
    for j in range(Hs):
        hit = np.flatnonzero(pts == j)
        if hit.size:
            PhF[hit[0]] = F2.C @ Aj
        Aj = F2.A @ Aj
    _, hF, _ = signal.dlsim((F.A, F.B, F.C, F.D, dt), np.r_[1.0, np.zeros(Hs - 1)])
    Gf = np.zeros((len(pts), Hs))                       # F's Toeplitz at the boundaries
    for i, j in enumerate(pts):
        Gf[i, :j + 1] = hF[j::-1, 0]
    sense = np.zeros(2 * len(pts), dtype=np.int32)
    s, xF, v = np.zeros(ns), np.zeros(F2.n_states), np.zeros(n)
    for k in range(0, n, L):
        kk = np.minimum(k + np.arange(Hs), n - 1)
        u0f = u0det[kk] + np.einsum('jcn,n->jc', Phi, xin[k])
        if k > 0:
            u0f += window[k] * dn[k - 1] * Psi
        q = Tdu.T @ (Wv * (u0f.T.ravel() + Pdu @ s))
        lpb = (np.concatenate([Gf @ u0f[:, 0], Gf @ u0f[:, 1]])
               + np.einsum('jcn,n->cj', PhF, xF).ravel() + Plp @ s)
        x, _, flag, _ = daqp.solve(Hq, q, Tlp, limit - lpb, -limit - lpb, sense.copy())
        th = float(x[0]) if flag >= 1 else float(np.linalg.solve(Hq, -q)[0])
        v[k:k + L] = th
        s = AL @ s + SL * th
        for i in range(k, min(k + L, n)):
            xF = F2.A @ xF + F2.B @ u0[i]
    return v


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--scenario', default=None)
    ap.add_argument('--rate', type=float, default=None)
    ap.add_argument('--limit', type=float, default=100.0)
    ap.add_argument('--move-ms', type=float, default=1.0)
    ap.add_argument('--controller', default=None,
                    help='nominal feedback (as hfd_sim.run --controller)')
    ap.add_argument('--no-raw', action='store_true')
    ap.add_argument('--verbose', action='store_true')
    ap.add_argument('--save', metavar='NPZ', help='write u0 and the bounded floor\'s u here')
    ap.add_argument('--causal-horizon-ms', type=int, default=100,
                    help='horizon of the causal MPC (0: skip it)')
    a = ap.parse_args(argv)
    path = a.scenario
    if a.rate is not None:
        from hfd_sim.run import preset_scenario
        path = preset_scenario(a.rate)
    sc = load_scenario(path, allocator='none')
    if a.controller:
        from hfd_control.core.nominal_ch2 import with_controller
        sc = with_controller(sc, a.controller)
    log = run_offline(sc).log
    plant = scenario_machine_plant(sc)
    null = dynamic_null_space(plant)
    F = lowpass_block(sc.saturation.lowpass_hz, sc.dt)
    R = sc.motors.R
    L = max(1, int(round(a.move_ms * 1e-3 / sc.dt)))
    raw = None if a.no_raw else tuple(sc.saturation.raw_limit or (444.0, 1000.0))
    T = len(log.u0) * sc.dt
    print(f'scenario {path or "reference"}, controller {a.controller or "pid"}, '
          f'{sc.rate_hz:g} Hz, {len(log.u0)} samples, moves of {L} samples '
          f'({L * sc.dt * 1e3:g} ms), raw limits {raw}')
    print(f'P_opt (frequency-domain floor, no bound): '
          f'{energy_floor(log.u0, plant, sc.motors) / T:.4f} W')
    for limit in (None, a.limit):
        t0 = time.perf_counter()
        v, status, rounds, nraw = bounded_floor(log.u0, null, F, R, L, limit, raw, a.verbose)
        wall = time.perf_counter() - t0
        u = log.u0 + simulate(null, v)
        e = sc.dt * np.sum(u ** 2 * np.array([R[0, 0], R[1, 1]]), axis=0) / T
        lp = lowpass_apply(u, sc.saturation.lowpass_hz, sc.dt)
        name = 'no LP bound' if limit is None else f'|F16(u)| <= {limit:g} N'
        print(f'held-move floor, {name:18s}: P_total {e.sum():.4f} W (P1 {e[0]:.4f}, '
              f'P2 {e[1]:.4f}); max LP |u1| {np.max(np.abs(lp[:, 0])):.2f} N, '
              f'|u2| {np.max(np.abs(lp[:, 1])):.2f} N; raw |u1| {np.max(np.abs(u[:, 0])):.1f} N, '
              f'|u2| {np.max(np.abs(u[:, 1])):.1f} N; {status}, {rounds} solve(s), '
              f'{nraw} raw rows, {wall:.1f} s')
    if a.save:
        np.savez(a.save, u0=log.u0, u=u, v=v, d=log.d)
    if a.causal_horizon_ms > 0 and a.controller:
        print('causal MPC: skipped (its forecast of u0 models the Table 3.1 PID loop only)')
    elif a.causal_horizon_ms > 0:
        t0 = time.perf_counter()
        v = causal_mpc(sc, log.u0, log.d, null, F, a.limit, a.causal_horizon_ms, L)
        wall = time.perf_counter() - t0
        u = log.u0 + simulate(null, v)
        e = sc.dt * np.sum(u ** 2 * np.array([R[0, 0], R[1, 1]]), axis=0) / T
        lp = lowpass_apply(u, sc.saturation.lowpass_hz, sc.dt)
        print(f'causal MPC ({a.causal_horizon_ms} ms), |F16(u)| <= {a.limit:g} N: P_total '
              f'{e.sum():.4f} W (P1 {e[0]:.4f}, P2 {e[1]:.4f}); max LP |u1| '
              f'{np.max(np.abs(lp[:, 0])):.2f} N, |u2| {np.max(np.abs(lp[:, 1])):.2f} N; raw '
              f'|u1| {np.max(np.abs(u[:, 0])):.1f} N, |u2| {np.max(np.abs(u[:, 1])):.1f} N; '
              f'{wall:.1f} s')


if __name__ == '__main__':
    main()
