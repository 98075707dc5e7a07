"""Checks of a scenario before anything runs: the file, its shape, its numbers, its design, its
size. Each failure is one :class:`~.errors.ConfigError` line naming the field, the value and what
is allowed (issue 13, "bad input").

* :func:`read_yaml_file` — a scenario path must be a UTF-8 text file (not a directory, not
  binary, at most :data:`MAX_FILE_BYTES`); YAML with a key twice in one mapping is refused (PyYAML
  keeps the last silently; a run went at 10 Hz that way).
* :func:`check_shapes` — sections are mappings, ``disturbance.harmonics`` a list of mappings.
* :func:`check_finite_tree` / :func:`check_finite_fields` — no NaN or inf anywhere, in the file
  (``.nan``, ``nan`` strings included) or in a scenario built in code.
* :func:`check_sampling` — every frequency the scenario asks the discrete blocks to realise is
  below the Nyquist frequency, and the run has at least one sample.
* the design checks (the nominal and the allocator loop stable at the scenario's rate) run where
  the designs are built: :func:`hfd_control.core.factory.check_design`.
* :func:`check_resources` — the memory a run needs, estimated from measured bytes per sample,
  against the memory available; a time estimate for long runs.
* :func:`check_graph_rate` — the node graph stamps sample k at ``k·dt`` in whole nanoseconds.

No ROS here (core package rule).
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

import yaml

from .choices import AllocatorKind, Backend
from .errors import ConfigError

#: Largest scenario file read [byte]: the shipped ones are < 5 KiB.
MAX_FILE_BYTES = 1 << 20

#: Sections of a scenario file that must be mappings, with the keys they allow (for the message).
SECTIONS = ('plant', 'motors', 'trajectory', 'disturbance', 'controller', 'allocator',
            'saturation')


# ---------------------------------------------------------------------------------------------
# the file
class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping."""


def _construct_mapping(loader, node, deep=False):
    seen: Dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise ConfigError(f'line {key_node.start_mark.line + 1}: a mapping key must be a '
                              f'scalar, got {key!r}') from None
        if key in seen:
            raise ConfigError(
                f'duplicate key {key!r} at line {key_node.start_mark.line + 1} (first at line '
                f'{seen[key].start_mark.line + 1}); a key may appear once per mapping')
        seen[key] = key_node
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


def read_yaml_file(path: Path) -> Any:
    """The YAML document of scenario file ``path`` (see module doc for what is refused)."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f'scenario {p} is a directory; give a YAML scenario file '
                          '(e.g. config/scenarios/thesis_table_3_2.yaml)')
    if not p.exists():
        raise ConfigError(f'scenario file not found: {p}')
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(f'scenario {p} has {size} bytes; a scenario file is a short YAML '
                              f'text (at most {MAX_FILE_BYTES} bytes)')
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f'scenario {p} cannot be read: {exc.strerror or exc}') from None
    if b'\x00' in raw:
        raise ConfigError(f'scenario {p} is a binary file (NUL byte at offset '
                          f'{raw.index(bytes(1))}); a scenario is a YAML text file')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError(f'scenario {p} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at '
                          f'offset {exc.start}); a scenario is a YAML text file') from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)   # noqa: S506 - a SafeLoader subclass
    except ConfigError as exc:
        raise ConfigError(f'{p}: {exc}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'{p}: not valid YAML: ' + ' '.join(str(exc).split())) from None


# ---------------------------------------------------------------------------------------------
# the mapping
def _kind(value: Any) -> str:
    if value is None:
        return 'null'
    return {dict: 'a mapping', list: 'a list', str: 'a string', bool: 'a boolean',
            int: 'an integer', float: 'a number'}.get(type(value), type(value).__name__)


def check_shapes(data: Any, source: str = '<dict>') -> None:
    """Sections are mappings (or absent/null), harmonics a list of mappings."""
    if not isinstance(data, dict):
        raise ConfigError(f'{source}: a scenario must be a mapping, got {_kind(data)} '
                          f'{data!r:.60}')
    for name in SECTIONS:
        value = data.get(name)
        if value is not None and not isinstance(value, dict):
            hint = (f' (write allocator: {{kind: {value}}})' if name == 'allocator'
                    and isinstance(value, str) else '')
            raise ConfigError(f'{name} must be a mapping of its fields, got {_kind(value)} '
                              f'{value!r:.60}{hint}')
    alloc = data.get('allocator') or {}
    for sub in (AllocatorKind.SMB, AllocatorKind.PB, AllocatorKind.OPTIMAL):
        value = alloc.get(sub)
        if value is not None and not isinstance(value, dict):
            raise ConfigError(f'allocator.{sub} must be a mapping of its fields, got '
                              f'{_kind(value)} {value!r:.60}')
    harmonics = (data.get('disturbance') or {}).get('harmonics')
    if harmonics is None:
        return
    if not isinstance(harmonics, list):
        raise ConfigError('disturbance.harmonics must be a list of {amplitude_N, frequency_hz, '
                          f'phase_rad}}, got {_kind(harmonics)} {harmonics!r:.60}')
    for i, h in enumerate(harmonics):
        if not isinstance(h, dict):
            raise ConfigError(f'disturbance.harmonics[{i}] must be a mapping {{amplitude_N, '
                              f'frequency_hz, phase_rad}}, got {_kind(h)}'
                              + ('' if h is None else f' {h!r:.60}'))
        missing = [k for k in ('amplitude_N', 'frequency_hz') if k not in h]
        if missing:
            raise ConfigError(f'disturbance.harmonics[{i}] needs {" and ".join(missing)} '
                              f'(phase_rad is optional), got {h!r:.80}')


def _non_finite(value: Any) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, float):
        return not math.isfinite(value)
    if isinstance(value, str):
        try:
            return not math.isfinite(float(value))
        except ValueError:
            return False
    return False


def check_finite_tree(data: Any, where: str = '') -> None:
    """No NaN or inf anywhere in a YAML tree (numbers, and strings that read as numbers)."""
    seen = set()

    def walk(node, path):
        if isinstance(node, (dict, list)):
            if id(node) in seen:           # YAML aliases: each container once
                return
            seen.add(id(node))
            items = node.items() if isinstance(node, dict) else enumerate(node)
            for key, value in items:
                if path == '' and key == 'description':
                    continue
                sub = f'{path}[{key}]' if isinstance(node, list) else \
                    (f'{path}.{key}' if path else str(key))
                walk(value, sub)
        elif _non_finite(node):
            raise ConfigError(f'{path or "value"} must be a finite number, got {node!r}')

    walk(data, where)


def check_finite_fields(obj: Any, where: str = '') -> None:
    """No NaN or inf in any float field of a (nested) dataclass, tuple or list."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            check_finite_fields(getattr(obj, f.name), f'{where}.{f.name}' if where else f.name)
    elif isinstance(obj, (tuple, list)):
        for i, item in enumerate(obj):
            check_finite_fields(item, f'{where}[{i}]')
    elif isinstance(obj, float) and not math.isfinite(obj):
        raise ConfigError(f'{where} must be a finite number, got {obj!r}')


# ---------------------------------------------------------------------------------------------
# sampling
def _frequencies(sc) -> Dict[str, float]:
    """Every frequency [Hz] a discrete block of ``sc`` realises (by the file's field names)."""
    out = {'disturbance.noise_cutoff_hz': sc.disturbance.noise_cutoff}
    for i, h in enumerate(sc.disturbance.harmonics):
        out[f'disturbance.harmonics[{i}].frequency_hz'] = h.frequency
    if sc.allocator == AllocatorKind.OPTIMAL:   # its null-space map is PB's (hv_cutoff_hz)
        out['allocator.pb.hv_cutoff_hz'] = sc.pb.hv_cutoff_hz
    if sc.allocator == AllocatorKind.PB:
        out.update({'allocator.pb.hv_cutoff_hz': sc.pb.hv_cutoff_hz,
                    'allocator.pb.omega0_hz': sc.pb.omega0_hz,
                    'allocator.pb.h0_cutoff_hz': sc.pb.h0_cutoff_hz})
    if sc.saturation.force_limit is not None:
        out['saturation.lowpass_hz'] = sc.saturation.lowpass_hz
    return out


def check_sampling(sc) -> None:
    """Every frequency below Nyquist (``rate_hz / 2``); at least one sample."""
    nyquist = sc.rate_hz / 2.0
    for name, f in _frequencies(sc).items():
        if f >= nyquist:
            raise ConfigError(
                f'{name} = {f:g} Hz is at or above the Nyquist frequency {nyquist:g} Hz of '
                f'rate_hz {sc.rate_hz:g} Hz; a sampled block cannot realise it (allowed: < '
                f'{nyquist:g} Hz, or raise rate_hz)')
    machine = getattr(sc, 'machine', None)
    if machine is not None:
        # a mode's resonance peak (not its anti-resonance frequency_hz) must be sampled; the
        # current loop has no such bound: its first-order lag is sampled exactly (ZOH) however
        # fast, and a drive's current loop runs faster than the position loop's rate
        for i, (mode, peak) in enumerate(zip(machine.modes, machine.mode_peaks_hz())):
            if peak >= nyquist:
                raise ConfigError(
                    f'machine.modes[{i}]: frequency_hz {mode.frequency_hz:g} Hz puts the '
                    f'resonance peak at {peak:g} Hz (frequency_hz sqrt(1 + m_r/m_host)), at or '
                    f'above the Nyquist frequency {nyquist:g} Hz of rate_hz {sc.rate_hz:g} Hz: '
                    'the sampled positions would show it at an alias; allowed: a peak below '
                    f'{nyquist:g} Hz, or raise rate_hz')
    if sc.n_steps < 1:
        raise ConfigError(f'duration {sc.duration:g} s is shorter than one sample (dt = '
                          f'{sc.dt:g} s at {sc.rate_hz:g} Hz); allowed: duration_s >= {sc.dt:g} s')


# ---------------------------------------------------------------------------------------------
# size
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


def check_graph_rate(sc) -> None:
    """The graph's stamps are whole nanoseconds: ``1e9 / rate_hz`` must be an integer."""
    dt_ns = 1e9 / sc.rate_hz
    if abs(dt_ns - round(dt_ns)) <= 1e-3:
        return
    lo = hi = int(sc.rate_hz)
    while lo > 1 and 10 ** 9 % lo:
        lo -= 1
    hi = max(hi, 1)
    while 10 ** 9 % hi:
        hi += 1
    raise ConfigError(
        f'rate_hz {sc.rate_hz:g} Hz: the node graph stamps sample k at k*dt in whole '
        f'nanoseconds, and dt = {dt_ns:.3f} ns is not whole; allowed: a rate that divides 1e9, '
        f'e.g. {lo} Hz or {hi} Hz')
