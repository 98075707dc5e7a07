"""The least heat under the ±L low-passed bound in the reference cut's periodic steady state
(noise-free; docs/optimal_allocator_agnostic.md, "The force bound in the allocator's own
optimisation").

One 10 Hz period of the nominal ``u0`` (no allocator, cut noise σ 0, the cruise 2-4 s), its
harmonics ``U0_k`` (k·10 Hz, k = 0..K); the allocation ``U_k = U0_k + n_k w_k`` with the exact
null-space direction ``n = [−G2n; G1n] / k`` (eq. 3.30 numerators; the table does not move);
heat per second ``Σ_k c_k U_kᴴ R U_k`` (``c_0 = 1``, else ``1/2``: one-sided amplitudes);
``|F u_i(t)| ≤ L`` for both motors and ``|u1(t)| ≤ 444 N`` on a 0.2 ms grid of the period,
``F`` the 16 Hz third-order Butterworth (analog); a QP in the ``2K + 1`` real coefficients of
``w``, solved by DAQP. Prints the heat [W per second of cut] and the first harmonics of the
optimum per limit.

    python test/bench/bench_bound_periodic.py [--limits 100 102 98.5 95] [--harmonics 40]
"""
import argparse
import dataclasses

import daqp
import numpy as np
from scipy import signal

from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline

RAW_U1_N = 444.0


def periodic_u0(K: int):
    sc = load_scenario(None, allocator='none')
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, noise_sigma=0.0))
    run = run_offline(sc)
    t, u0 = run.log.t, run.log.u0
    s = (t >= 2.0) & (t < 4.0)                     # 20 periods of the 10 Hz cut, cruising
    U = np.fft.rfft(u0[s], axis=0) / s.sum()
    df = 1.0 / (s.sum() * sc.dt)
    idx = [int(round(k * 10.0 / df)) for k in range(K + 1)]
    return U[idx] * np.r_[1.0, 2.0 * np.ones(K)][:, None], sc


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--limits', type=float, nargs='+', default=[100.0, 102.0, 98.5, 95.0])
    ap.add_argument('--harmonics', type=int, default=40)
    args = ap.parse_args()
    K = args.harmonics
    U0, sc = periodic_u0(K)
    p = sc.plant
    w = 2 * np.pi * 10.0 * np.arange(K + 1)
    s = 1j * w
    n = np.stack([-(p.m1 * s ** 2 + (p.c + p.b1) * s + p.k), p.c * s + p.k], axis=1) / p.k
    b, a = signal.butter(3, 2 * np.pi * 16.0, analog=True)
    Fw = signal.freqs(b, a, w)[1]
    R = np.diag(sc.motors.R)
    nv = 2 * K + 1                                 # w_0, then Re/Im of w_k

    def lin(k):                                    # U_k = U0_k + M x (M: 2 channels × nv)
        M = np.zeros((2, nv), complex)
        if k == 0:
            M[:, 0] = n[0]
        else:
            M[:, 2 * k - 1], M[:, 2 * k] = n[k], 1j * n[k]
        return U0[k], M

    H, q, c0 = np.zeros((nv, nv)), np.zeros(nv), 0.0
    for k in range(K + 1):
        u, M = lin(k)
        wt = 1.0 if k == 0 else 0.5
        for ch in range(2):
            Mr = np.vstack([M[ch].real, M[ch].imag])
            ur = np.array([u[ch].real, u[ch].imag])
            H += 2 * wt * R[ch] * Mr.T @ Mr
            q += 2 * wt * R[ch] * Mr.T @ ur
            c0 += wt * R[ch] * ur @ ur
    tm = np.arange(0.0, 0.1, 2e-4)

    def rows(filtered, ch):
        A, base = np.zeros((len(tm), nv)), np.zeros(len(tm))
        for k in range(K + 1):
            u, M = lin(k)
            g = Fw[k] if filtered else 1.0
            e = np.exp(1j * w[k] * tm)
            base += (g * u[ch] * e).real
            A += np.real(np.outer(e * g, M[ch]))
        return A, base

    x = np.linalg.solve(H, -q)
    print(f'no bound: {0.5 * x @ H @ x + q @ x + c0:.4f} W per second of cut')
    for L in args.limits:
        blocks = [(rows(True, 0), L), (rows(True, 1), L), (rows(False, 0), RAW_U1_N)]
        A = np.vstack([blk[0][0] for blk in blocks])
        bu = np.concatenate([lim - base for (_, base), lim in blocks])
        bl = np.concatenate([-lim - base for (_, base), lim in blocks])
        x, _, flag, _ = daqp.solve(H, q, A, bu, bl, np.zeros(len(bu), dtype=np.int32))
        Uo = np.array([lin(k)[0] + lin(k)[1] @ x for k in range(K + 1)])
        print(f'|F u| <= {L:g} N: {0.5 * x @ H @ x + q @ x + c0:.4f} W per second of cut '
              f'(DAQP flag {flag}); |U1| at 0..40 Hz {np.round(np.abs(Uo[:5, 0]), 1)} N, '
              f'|U2| {np.round(np.abs(Uo[:5, 1]), 1)} N')


if __name__ == '__main__':
    main()
