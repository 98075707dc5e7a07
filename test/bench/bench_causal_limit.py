"""Benchmark: the causal limit (hfd_control/core/causal_limit.py) of the reference run.

Run: ``.venv/bin/python test/bench/bench_causal_limit.py``. Goal (issue 9): well under 1 s per
run at 10 kHz for 5.62 s, since it runs after every run. Figures, not a timed assertion.
"""
import time

from hfd_control.core.causal_limit import causal_limit
from hfd_control.core.plant import TwoMassPlant
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline


def bench_causal_limit_wall():
    sc = load_scenario(allocator='none')
    log = run_offline(sc).log
    plant = TwoMassPlant(sc.plant, sc.dt)
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        out = causal_limit(sc, log.u0, log.d, plant)
        walls.append(time.perf_counter() - t0)
    print(f'\ncausal limit, {sc.n_steps} samples at {sc.rate_hz:g} Hz: {min(walls):.3f} s '
          f'(best of 3, goal < 1 s); P_causal {out["P_causal_W"]:.4f} W, '
          f'P_floor {out["P_floor_W"]:.4f} W, noise share {out["P_noise_share_W"]:.4f} W')


if __name__ == '__main__':
    bench_causal_limit_wall()
