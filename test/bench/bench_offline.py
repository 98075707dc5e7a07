"""Benchmark: offline PB run of the reference scenario; prints wall time / simulated time.

Run: ``make bench`` (or ``.venv/bin/python test/bench/bench_offline.py``).
Goal (issue 2): ratio < 0.25. Figures, not a timed assertion: machines are shared and noisy.
"""
from hfd_control.core.scenario import load_scenario
from hfd_sim.run import run_offline_timed


def _report(label, sc, goal=''):
    walls = sorted(run_offline_timed(sc)['wall_s'] for _ in range(3))
    sim = sc.n_steps * sc.dt
    print(f'\noffline {label}, {sc.n_steps} samples at {sc.rate_hz:g} Hz: wall {walls[0]:.3f} s '
          f'(best of 3), simulated {sim:.2f} s, wall/simulated = {walls[0] / sim:.3f}{goal}, '
          f'{1e6 * walls[0] / sc.n_steps:.1f} µs/sample')


def bench_offline_pb_wall_ratio():
    _report('PB', load_scenario(allocator='pb'), ' (goal < 0.25)')
    # the constrained run: one receding-horizon solve per ms; the ~1 s forecast calibration
    # happens when the loop is built and is not in the loop's wall time
    _report('PB ±100 N', load_scenario(allocator='pb', force_limit=100.0))


if __name__ == '__main__':
    bench_offline_pb_wall_ratio()
