"""Benchmark: the optimal allocator's step, offline and inside the ROS graph (issue 9).

Prints µs per sample of ``OptimalAllocator.output`` (disturbance measurement, Kalman step, LQ
preview, and the identifications every 50 ms amortised) and ``update`` (the bookkeeping; with
``forecast: agnostic``, issue 19's default, also the controller identification and re-designs),
agnostic next to ``forecast: model`` in the same run, and of
the raw-force governor, timed around the calls themselves, offline and in the in-process
lock-step graph, plus the whole offline loop's simulated/wall ratio (issue 9: >= 4) next to
PB's in the same run. Figures, not assertions: machines are shared and noisy.

Run: ``make bench`` (or ``.venv/bin/python test/bench/bench_optimal.py``).
"""
import dataclasses
import time

from hfd_control.core.optimal import OptimalAllocator
from hfd_control.core.saturation import RawForceGovernor
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline
from hfd_sim.run import run_offline_timed

_SPENT = {'output': [0.0, 0], 'update': [0.0, 0], 'govern': [0.0, 0]}


def _timed(cls, name, key):
    inner = getattr(cls, name)

    def wrapper(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = inner(self, *args, **kwargs)
        acc = _SPENT[key]
        acc[0] += time.perf_counter() - t0
        acc[1] += 1
        return out
    setattr(cls, name, wrapper)
    return inner


def _per_sample(key):
    spent, calls = _SPENT[key]
    return 1e6 * spent / max(calls, 1)


def _reset():
    for acc in _SPENT.values():
        acc[0], acc[1] = 0.0, 0


def main():
    sc = load_scenario(allocator='optimal')
    sim = sc.n_steps * sc.dt
    walls = {a: min(run_offline_timed(load_scenario(allocator=a))['wall_s'] for _ in range(3))
             for a in ('optimal', 'pb')}
    for a, w in walls.items():
        print(f'offline {a:7s} loop, {sc.n_steps} samples at {sc.rate_hz:g} Hz: wall {w:.3f} s '
              f'(best of 3), simulated/wall = {sim / w:.2f} (issue 9: optimal >= 4), '
              f'{1e6 * w / sc.n_steps:.1f} µs/sample')
    print(f'optimal / PB loop time: {walls["optimal"] / walls["pb"]:.2f}')
    originals = (_timed(OptimalAllocator, 'output', 'output'),
                 _timed(OptimalAllocator, 'update', 'update'),
                 _timed(RawForceGovernor, 'govern', 'govern'))
    try:
        for forecast in ('agnostic', 'model'):
            _reset()
            run_offline(sc.replace(optimal=dataclasses.replace(sc.optimal, forecast=forecast)))
            print(f'offline, forecast {forecast:8s}: OptimalAllocator.output + update '
                  f'{_per_sample("output"):.1f} + {_per_sample("update"):.1f} µs/sample '
                  f'(agnostic: the controller identifications and re-designs amortised), '
                  f'RawForceGovernor.govern {_per_sample("govern"):.1f} µs/sample')
        _reset()
        from hfd_sim.graph import run_inprocess
        out = run_inprocess(sc.replace(duration_s=2.0), domain_id=91)
        print(f'in the graph (in-process, rtf {out["rtf"]:.2f}): OptimalAllocator.output + '
              f'update {_per_sample("output"):.1f} + {_per_sample("update"):.1f} µs/sample, '
              f'RawForceGovernor.govern {_per_sample("govern"):.1f} µs/sample')
    finally:
        OptimalAllocator.output, OptimalAllocator.update, RawForceGovernor.govern = originals


if __name__ == '__main__':
    main()
