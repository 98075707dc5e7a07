"""The memory and the wall time a run of a scenario needs, against the memory this machine has
(``MemAvailable`` of /proc/meminfo): the runner's check before it builds anything (moved out of
``core.input_checks`` in issue 20: loading and checking a scenario reads no machine state).

:func:`check_resources` refuses a run whose estimate exceeds :data:`MEMORY_FRACTION` of the
available memory, with one :class:`~hfd_control.core.errors.ConfigError` line naming the numbers.
"""
from __future__ import annotations

from typing import Optional, Tuple

from hfd_control.core.choices import Backend
from hfd_control.core.errors import ConfigError

#: Bytes per sample, measured with tracemalloc on this code (PB at 10 kHz): the whole offline run
#: (blocks, loop log, metrics with the energy floor over a zero-padded horizon) peaked at 940-967
#: B/sample for 0.5-4 s runs; with the causal limit and the floor's forces in the metrics (issue
#: 9) 1471 B (PB), 1584 B (optimal: its planned-move tables), 1103 B (none). Separately,
#: building the blocks (trajectory table, disturbance) takes 177 B, the metrics 574 B (before
#: issue 9), the graph runner's signal arrays 104 B.
BYTES_OFFLINE = 1600
BYTES_BUILD = 180
BYTES_METRICS = 580
BYTES_SIGNALS = 110
#: Wall time per sample [s] for the time estimate: offline PB ~10-25 µs (docs/benchmarks.md),
#: in-process graph ~100 µs at rtf ~1 at 10 kHz, five processes ~1.3 ms (rtf 0.07-0.08).
SECONDS_PER_SAMPLE = {'offline': 25e-6, 'ros': 150e-6, 'ros-processes': 1.4e-3}
#: Fraction of the available memory a run may plan to use.
MEMORY_FRACTION = 0.8


def available_memory() -> Optional[int]:
    """``MemAvailable`` of /proc/meminfo [byte], else ``None``."""
    try:
        with open('/proc/meminfo') as f:
            for line in f:
                if line.startswith('MemAvailable:'):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def estimate(sc, backend: str = 'offline') -> Tuple[int, float]:
    """``(bytes, seconds)`` a run of ``sc`` needs on ``backend`` (offline, ros, ros-processes)."""
    n = sc.n_steps
    if backend == Backend.OFFLINE:
        per = BYTES_OFFLINE
    elif backend == Backend.ROS:
        per = BYTES_BUILD + BYTES_SIGNALS + BYTES_METRICS
    else:   # runner + five node processes, each with its own blocks
        per = 6 * BYTES_BUILD + BYTES_SIGNALS + BYTES_METRICS
    return n * per, n * SECONDS_PER_SAMPLE.get(backend, SECONDS_PER_SAMPLE['ros'])


def human_bytes(n: float) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB', 'TiB', 'PiB', 'EiB'):
        if n < 1024 or unit == 'EiB':
            break
        n /= 1024.0
    if unit == 'B':
        return f'{int(n)} B'
    return f'{n:.1f} {unit}' if n < 1e6 else f'{n:.3g} {unit}'


def human_seconds(s: float) -> str:
    if s < 120:
        return f'{s:.0f} s'
    if s < 7200:
        return f'{s / 60:.0f} min'
    if s < 2 * 86400:
        return f'{s / 3600:.1f} h'
    return f'{s / 86400:.3g} days'


def check_resources(sc, backend: str = 'offline', available: Optional[int] = None) -> str:
    """Refuse a run whose memory estimate exceeds :data:`MEMORY_FRACTION` of ``available``
    (default: ``MemAvailable``); returns a one-line estimate (for long runs)."""
    need, seconds = estimate(sc, backend)
    avail = available_memory() if available is None else available
    count = f'{sc.n_steps:,}' if sc.n_steps < 1e15 else f'{float(sc.n_steps):.3g}'
    what = (f'{count} samples ({sc.duration:g} s at {sc.rate_hz:g} Hz, trajectory.start_s '
            f'{sc.trajectory.start:g} s)')
    if avail is not None and need > MEMORY_FRACTION * avail:
        raise ConfigError(
            f'the run is too large: {what} need about {human_bytes(need)} of memory on backend '
            f'{backend} ({need // max(sc.n_steps, 1)} B/sample), {human_bytes(avail)} available '
            f'(allowed: {MEMORY_FRACTION:.0%} of it); shorten duration_s or the move, or lower '
            'rate_hz')
    return f'{what}: about {human_bytes(need)} of memory, {human_seconds(seconds)} on {backend}'
