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

#: per call site: wall time summed [s], calls, worst wall time [s], worst CPU time of the
#: calling thread [s] (time.thread_time: what the sample path itself computed, without the
#: preemptions of a shared machine and without a worker thread's work)
_SPENT = {'output': [0.0, 0, 0.0, 0.0], 'update': [0.0, 0, 0.0, 0.0],
          'govern': [0.0, 0, 0.0, 0.0]}


def _timed(cls, name, key):
    inner = getattr(cls, name)

    def wrapper(self, *args, **kwargs):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        out = inner(self, *args, **kwargs)
        acc = _SPENT[key]
        spent = time.perf_counter() - t0
        cpu = time.thread_time() - c0
        if cpu > acc[3]:
            acc[3] = cpu
        acc[0] += spent
        acc[1] += 1
        if spent > acc[2]:
            acc[2] = spent
        return out
    setattr(cls, name, wrapper)
    return inner


def _per_sample(key):
    spent, calls = _SPENT[key][:2]
    return 1e6 * spent / max(calls, 1)


def _worst(key):
    return 1e6 * _SPENT[key][2]


def _worst_cpu(key):
    return 1e6 * _SPENT[key][3]


def _reset():
    for acc in _SPENT.values():
        acc[0], acc[1], acc[2], acc[3] = 0.0, 0, 0.0, 0.0


def _fit_modes(sc):
    """Agnostic forecast, offline: the controller fits computed inside ``update`` (``inline``,
    as before issue 19's follow-up) and on the worker thread joined D samples later
    (``lockstep``, as the allocator node runs them); mean and worst µs per sample."""
    from hfd_control.core.simulation import offline_loop, run_loop
    for mode in ('inline', 'lockstep'):
        _reset()
        loop = offline_loop(sc)
        loop.allocator.set_fit_mode(mode)
        run_loop(loop)
        print(f'offline, agnostic, fits {mode:8s} (D = {loop.allocator.fit_delay} samples): '
              f'output mean {_per_sample("output"):.1f} max {_worst("output"):.0f} '
              f'(CPU {_worst_cpu("output"):.0f}) µs, update mean {_per_sample("update"):.1f} '
              f'max {_worst("update"):.0f} (CPU {_worst_cpu("update"):.0f}) µs per sample; '
              f'{loop.allocator.controller_switches} switches, '
              f'{loop.allocator.late_fits} late fits')


def _free_running(sc, seconds=None):
    """Agnostic forecast, fits on the worker, free-running: each sample waits for its slot of
    the rate (as the 1 kHz hardware cycle does) and a fit not ready D samples after its start
    is applied late; prints the late fits and the worst sample."""
    from hfd_control.core.simulation import offline_loop, run_loop
    _reset()
    if seconds is not None:
        sc = sc.replace(duration_s=seconds)
    loop = offline_loop(sc)
    alloc = loop.allocator
    alloc.set_fit_mode('free')
    output, t0 = alloc.output, [None]

    def paced(z=None):
        now = time.perf_counter()
        if t0[0] is None:
            t0[0] = now
        slot = t0[0] + alloc._k * sc.dt
        if slot > now:
            time.sleep(slot - now)            # releases the interpreter lock, as a cycle's wait
        return output(z)
    alloc.output = paced
    run_loop(loop)
    print(f'free-running {sc.rate_hz:g} Hz, agnostic, fits on the worker (D = '
          f'{alloc.fit_delay} samples): {alloc.controller_fits} fits, '
          f'{alloc.controller_switches} switches, late_fits {alloc.late_fits}; update mean '
          f'{_per_sample("update"):.1f} max {_worst("update"):.0f} (CPU '
          f'{_worst_cpu("update"):.0f}) µs, output max {_worst("output"):.0f} (CPU '
          f'{_worst_cpu("output"):.0f}) µs')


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
                  f'RawForceGovernor.govern {_per_sample("govern"):.1f} µs/sample; worst '
                  f'output {_worst("output"):.0f} µs, update {_worst("update"):.0f} µs')
        _fit_modes(sc)
        from hfd_sim.run import preset_scenario
        _free_running(load_scenario(preset_scenario(1000.0), allocator='optimal'))
        _reset()
        from hfd_sim.graph import run_inprocess
        out = run_inprocess(sc.replace(duration_s=2.0), domain_id=91)
        print(f'in the graph (in-process, rtf {out["rtf"]:.2f}): OptimalAllocator.output + '
              f'update {_per_sample("output"):.1f} + {_per_sample("update"):.1f} µs/sample, '
              f'RawForceGovernor.govern {_per_sample("govern"):.1f} µs/sample; worst output '
              f'{_worst("output"):.0f} µs, update {_worst("update"):.0f} µs')
    finally:
        OptimalAllocator.output, OptimalAllocator.update, RawForceGovernor.govern = originals


if __name__ == '__main__':
    main()
