"""Benchmark: the §4.4 MIMO runs (design, then none/SMB/PB over 100 s at 10 kHz); prints the
design time and the per-sample cost of the composite loop.

Run: ``.venv/bin/python test/bench/bench_mimo.py``. Figures, not a timed assertion.
"""
import time
import warnings
from pathlib import Path

from hfd_control.core.mimo.scenario import load_scenario
from hfd_control.core.mimo.simulation import ALLOCATORS, build_system, simulate

STEP = Path(__file__).resolve().parents[2] / 'config' / 'scenarios' / 'thesis_4_4_step.yaml'


def bench_mimo_wall():
    sc = load_scenario(STEP)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        system = build_system(sc)
    t1 = time.perf_counter()
    print(f'\nmimo design (coprime fraction, Ψ, β, H∞, LQG, sampled null space): {t1 - t0:.2f} s')
    for kind in ALLOCATORS:
        t = time.perf_counter()
        simulate(system, kind)
        wall = time.perf_counter() - t
        print(f'mimo {kind}: {sc.n_steps} samples, wall {wall:.2f} s, '
              f'{1e6 * wall / sc.n_steps:.2f} µs/sample, wall/simulated = '
              f'{wall / sc.duration:.3f}')


if __name__ == '__main__':
    bench_mimo_wall()
