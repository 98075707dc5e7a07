"""Per-sample cost of the force bound in the optimal allocator's QP (``saturation.bound: qp``)
next to the current optimal allocator's (issue 19).

Runs the reference scenario (default 2.2 s: the cut's first 1.2 s) offline three times —
optimal without the ±100 N bound, with it held by the saturation handler, with it in the
allocator's QP — and prints per sample the allocator's (``output`` + ``update``) and the
handler's (``step``) wall time (mean, 99th percentile, max) [µs] and the run's figures.
Timing is noisy on a shared machine: compare the rows of one run.

    OPENBLAS_NUM_THREADS=1 python test/bench/bench_bound_qp.py [--duration S] [--rate HZ]
"""
import argparse
import dataclasses
import time

import numpy as np

from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import loop_metrics, offline_loop, run_loop


def timed(sc):
    loop = offline_loop(sc)
    alloc, sat = loop.allocator, loop.saturation
    ta, ts = [], []
    out0, upd0, step0 = alloc.output, alloc.update, sat.step

    def output(z=None):
        t0 = time.perf_counter()
        r = out0(z)
        ta.append(time.perf_counter() - t0)
        return r

    def update(*a):
        t0 = time.perf_counter()
        upd0(*a)
        ta[-1] += time.perf_counter() - t0

    def step(*a):
        t0 = time.perf_counter()
        r = step0(*a)
        ts.append(time.perf_counter() - t0)
        return r

    alloc.output, alloc.update, sat.step = output, update, step
    log = run_loop(loop)
    m = loop_metrics(loop, log, None)
    return m, np.array(ta) * 1e6, np.array(ts) * 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=2.2)
    ap.add_argument('--rate', type=float, choices=(1000.0, 2000.0, 10000.0), default=10000.0)
    args = ap.parse_args()
    scen = {1000.0: 'config/scenarios/cia402_1khz.yaml', 2000.0:
            'config/scenarios/cia402_2khz.yaml', 10000.0: None}[args.rate]
    base = load_scenario(scen, allocator='optimal', duration_s=args.duration)
    rows = [('optimal, no bound', base),
            ('optimal ±100 N, handler', base.with_force_limit(100.0))]
    qp = base.with_force_limit(100.0)
    rows.append(('optimal ±100 N, bound qp',
                 qp.replace(saturation=dataclasses.replace(qp.saturation, bound='qp'))))
    print(f'{args.rate:g} Hz, {args.duration:g} s; per sample [µs]: allocator (output + update)'
          ' mean / p99 / max, handler step mean / max; P_total [W], LP max [N], raw u1 [N]')
    for name, sc in rows:
        m, ta, ts = timed(sc)
        extra = ''
        if 'bound_qp_solves' in m:
            extra = (f', QP solves {m["bound_qp_solves"]}, infeasible '
                     f'{m["bound_infeasible_samples"]}')
        print(f'  {name:26s} alloc {ta.mean():7.1f} / {np.percentile(ta, 99):7.1f} / '
              f'{ta.max():8.1f}   sat {ts.mean():6.1f} / {ts.max():8.1f}   '
              f'P {m["P_total_W"]:.4f} W  LP {m["max_lowpass_force_N"]:.1f} N  '
              f'raw u1 {m["max_raw_force_N"][0]:.1f} N{extra}')


if __name__ == '__main__':
    main()
