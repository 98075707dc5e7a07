"""The one sampled-bag reader: the signals of a lock-step run, read back by sample index.

Every plant kind's read-back (:mod:`hfd_control.runs.feed_drive`, :mod:`hfd_control.runs.lti`)
reads its bag through :func:`read_samples`: each message of a signal topic is decoded by the
contract's codec of that topic (no message objects), its stamp gives the sample
``k = stamp / dt`` (messages off the sample grid or outside the run are skipped), its values go
into a row of the kind's arrays, and every required topic must hold every sample exactly once.
A message the codec does not take as is (other channel names, say) goes to the kind's
``fallback`` (which decodes it otherwise) or is refused; topics that are not signals
(``/hfd/diagnostics``) go to ``others``.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple, TextIO

import numpy as np

from hfd_control.bag.errors import BagReadError


class Signal(NamedTuple):
    """Where one topic's values go: ``arrays[array][k, col:col + len(values)]`` (a 1-D array
    takes the first value), decoded by ``codec`` (a contract codec: ``decode(bytes) ->
    (reason, stamp_ns, values)``)."""

    codec: Any
    array: str
    col: int = 0


class Samples(NamedTuple):
    """What :func:`read_samples` counted: messages per sample of every signal topic read, and the
    receive times [ns] of ``times_of``'s messages."""

    counts: dict[str, np.ndarray]
    times: list[int]


class Progress:
    """A one-line progress bar on stderr, shown only once a task runs longer than ``after_s``."""

    def __init__(self, total: int, label: str, stream: TextIO = sys.stderr,
                 after_s: float = 2.0, every_s: float = 0.5) -> None:
        self.total, self.label, self.stream = max(total, 1), label, stream
        self.t0 = time.monotonic()
        self.after_s, self.every_s = after_s, every_s
        self._next = self.t0 + after_s
        self._shown = False

    def update(self, done: int) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + self.every_s
        frac = min(done / self.total, 1.0)
        bar = '#' * int(30 * frac)
        self.stream.write(f'\r{self.label} [{bar:<30}] {100 * frac:5.1f} % '
                          f'({now - self.t0:.0f} s)')
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            self.stream.write(f'\r{self.label} [{"#" * 30}] 100.0 % '
                              f'({time.monotonic() - self.t0:.0f} s)\n')
            self.stream.flush()


def read_samples(bag: Any, path: str | Path, n: int, dt_ns: int,
                 signals: Mapping[str, Signal], arrays: Mapping[str, np.ndarray],
                 required: Sequence[str], *,
                 fallback: Callable[[Any], tuple[int, Sequence[float]]] | None = None,
                 others: Mapping[str, Callable[[Any], None]] | None = None,
                 times_of: str | None = None, progress: bool = False) -> Samples:
    """Fill ``arrays`` (pre-filled with NaN by the caller) from the signal topics of the open
    :class:`~hfd_control.bag.reader.BagReader` ``bag`` of a run of ``n`` samples of
    ``dt_ns`` [ns].

    ``fallback(raw) -> (stamp_ns, values)`` decodes a message its topic's codec refuses (None:
    such a message is an error); ``others`` maps further topics to a handler of their raw
    messages; ``times_of``: the topic whose receive times are returned; ``progress``: a
    :class:`Progress` bar for long reads.

    Raises:
        BagReadError: a required topic missing, a message no decoder takes, or a sample of a
            required topic missing or recorded twice.
    """
    others = others or {}
    present = set(bag.topics())
    missing = [t for t in required if t not in present]
    if missing:
        raise BagReadError(f'{path}: required topic(s) {missing} not in the bag')
    wanted = [t for t in signals if t in present]
    counts = {t: np.zeros(n, dtype=np.int64) for t in wanted}
    topics = wanted + [t for t in others if t not in signals]
    bar = Progress(bag.message_count(topics), f'reading {Path(path).name}') if progress else None
    times: list[int] = []
    for i, raw in enumerate(bag.messages(topics)):
        if bar is not None and i % 2000 == 0:
            bar.update(i)
        if raw.topic in others:
            others[raw.topic](raw)
            continue
        spec = signals[raw.topic]
        reason, stamp, values = spec.codec.decode(raw.data)
        if reason is not None:
            if fallback is None:
                raise BagReadError(f'{path}: a {raw.topic} message is {reason} for the '
                                   f'channels of the scenario')
            stamp, values = fallback(raw)
        k, rest = divmod(stamp, dt_ns)
        if rest or not 0 <= k < n:
            continue
        target = arrays[spec.array]
        if target.ndim == 1:
            target[k] = values[0]
        else:
            target[k, spec.col:spec.col + len(values)] = values
        if raw.topic == times_of:
            times.append(raw.log_time)
        counts[raw.topic][k] += 1
    if bar is not None:
        bar.close()
    for topic in required:
        bad = np.flatnonzero(counts[topic] != 1)
        if bad.size:
            raise BagReadError(f'{path}: {topic} has {counts[topic][bad[0]]} message(s) for '
                               f'sample {bad[0]} ({bad.size} samples not exactly once)')
    return Samples(counts, times)
