"""The platform's floor for a 1 kHz periodic thread, next to which the CiA 402 soak's figures
(docs/real_drives.md) are read: how late a thread that does nothing but sleep to absolute
1 ms deadlines wakes up, here and now.

    python test/bench/bench_platform_floor.py [--duration S] [--json]

Two loops, one after the other, each SCHED_FIFO 60 when granted (else normal, said so):
the interpreter's (``time.sleep`` to the next deadline, as the driver's cycle thread does) and,
when a C compiler is on PATH, ``cyclictest.c`` (``clock_nanosleep(TIMER_ABSTIME)``; a minimal
rt-tests cyclictest). Printed: wake-up latency p50 / p99 / p99.9 / max [µs], periods woken more
than one period late (a cycle loop that does no work would miss those), and the steal ticks of
/proc/stat during the Python loop (the hypervisor running another guest on our vCPU).
If the floor's p99 is above the issue's jitter target, no code in this process can meet it here.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PERIOD_S = 1e-3


def steal_ticks() -> int:
    with open('/proc/stat') as f:
        return int(f.readline().split()[8])


def python_floor(duration_s: float) -> dict:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(60))
        rt = 'SCHED_FIFO 60'
    except (OSError, AttributeError) as e:
        rt = f'normal (SCHED_FIFO refused: {e})'
    s0 = steal_ticks()
    lat = []
    t = time.monotonic()
    end = t + duration_s
    while t < end:
        t += PERIOD_S
        d = t - time.monotonic()
        if d > 0:
            time.sleep(d)
        lat.append((time.monotonic() - t) * 1e6)
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (OSError, AttributeError):
        pass
    return dict(summary(lat), rt=rt, steal_ticks=steal_ticks() - s0)


def summary(lat: list) -> dict:
    lat = sorted(lat)
    n = len(lat)
    return {'periods': n, 'p50_us': lat[n // 2], 'p99_us': lat[int(n * 0.99)],
            'p999_us': lat[int(n * 0.999)], 'max_us': lat[-1],
            'late_over_one_period': sum(1 for x in lat if x > PERIOD_S * 1e6)}


def c_floor() -> dict | None:
    cc = shutil.which('cc') or shutil.which('gcc')
    if cc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / 'cyclictest'
        subprocess.run([cc, '-O2', '-o', str(exe), str(HERE / 'cyclictest.c')], check=True)
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return {'line': out.strip()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--duration', type=float, default=15.0, help='Python loop length [s]')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    a = p.parse_args()
    if not a.duration > 0:
        p.error(f'--duration must be > 0, got {a.duration}')
    res = {'python': python_floor(a.duration), 'c': c_floor(), 'load': os.getloadavg()}
    if a.json:
        print(json.dumps(res))
        return
    py = res['python']
    print(f"python time.sleep loop ({py['rt']}): {py['periods']} periods, wake-up latency p50 "
          f"{py['p50_us']:.0f} / p99 {py['p99_us']:.0f} / p99.9 {py['p999_us']:.0f} / max "
          f"{py['max_us']:.0f} us, {py['late_over_one_period']} woken > 1 period late, "
          f"steal {py['steal_ticks']} ticks")
    print(res['c']['line'] if res['c'] else 'no C compiler on PATH: C loop skipped')
    print(f"load average {res['load'][0]:.2f}", file=sys.stderr)


if __name__ == '__main__':
    main()
