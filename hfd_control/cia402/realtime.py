"""Real-time settings of a cycle process, each tried and reported, none required (no ROS).

As ros2_control's ``controller_manager`` does for its loop (``SCHED_FIFO`` priority,
``cpu_affinity``, ``lock_memory``), plus what a Python cycle needs besides: the garbage
collector kept out of the cycle. :func:`apply_realtime` asks for what :class:`RealtimeRequest`
says and returns a :class:`RealtimeGrant` that says what the kernel granted (and why not);
nothing here raises on a refusal: a process without the rights runs as before, and says so.

Garbage collector (:class:`GcMode`):

* ``FREEZE`` (default): :func:`gc.freeze` after start-up moves every object allocated so far into
  a permanent generation the collector never scans again, so a collection in the cycle has only
  the young objects to walk;
* ``MANUAL``: the automatic collector is disabled; the caller runs :meth:`GcGuard.collect_young`
  between cycles (generation 0 only, when it has the time), with a full collection every
  ``full_every`` calls;
* ``AUTO``: Python's default.
"""
from __future__ import annotations

import enum
import gc
import os
from dataclasses import dataclass, field
from typing import FrozenSet, List, Optional


class GcMode(enum.Enum):
    AUTO = 'auto'
    FREEZE = 'freeze'
    MANUAL = 'manual'


@dataclass(frozen=True)
class RealtimeRequest:
    """What to ask for; the defaults ask for nothing but the GC freeze."""

    priority: int = 0                    # SCHED_FIFO priority 1..99; 0 = keep SCHED_OTHER
    cpus: FrozenSet[int] = frozenset()   # CPU affinity; empty = keep
    lock_memory: bool = False            # mlockall(MCL_CURRENT | MCL_FUTURE)
    gc: GcMode = GcMode.FREEZE

    def __post_init__(self):
        if not (isinstance(self.priority, int) and 0 <= self.priority <= 99):
            raise ValueError(f'real-time priority must be an integer 0..99 (0 = off), '
                             f'got {self.priority!r}')
        ncpu = os.cpu_count() or 1
        bad = [c for c in self.cpus if not (isinstance(c, int) and 0 <= c < ncpu)]
        if bad:
            raise ValueError(f'cpu affinity must name CPUs 0..{ncpu - 1}, got {sorted(bad)}')
        object.__setattr__(self, 'gc', GcMode(self.gc))


@dataclass
class RealtimeGrant:
    """What was granted (``None`` = not asked for), and the refusals' reasons."""

    sched: str = 'SCHED_OTHER'
    priority: int = 0
    cpus: List[int] = field(default_factory=list)
    memory_locked: Optional[bool] = None
    gc: str = GcMode.AUTO.value
    refused: List[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {'sched': self.sched, 'priority': self.priority, 'cpus': self.cpus,
                'memory_locked': self.memory_locked, 'gc': self.gc, 'refused': self.refused}

    def summary(self) -> str:
        text = (f'{self.sched} priority {self.priority}, cpus {self.cpus}, memory locked '
                f'{self.memory_locked}, gc {self.gc}')
        return text + (f'; refused: {"; ".join(self.refused)}' if self.refused else '')


def _mlockall() -> None:
    import ctypes
    libc = ctypes.CDLL(None, use_errno=True)
    mcl_current, mcl_future = 1, 2
    if libc.mlockall(mcl_current | mcl_future) != 0:
        errno = ctypes.get_errno()
        raise OSError(errno, os.strerror(errno))


def apply_realtime(request: RealtimeRequest, whole_process: bool = True) -> RealtimeGrant:
    """Apply ``request``: the scheduling class to every thread of the process
    (``/proc/self/task``; threads started later inherit it) or, with ``whole_process`` False,
    to the calling thread only (the cycle's); affinity to the calling thread (threads started
    later inherit it), mlockall and the GC mode to the process."""
    grant = RealtimeGrant()
    if request.cpus:
        try:
            os.sched_setaffinity(0, set(request.cpus))
        except OSError as exc:
            grant.refused.append(f'cpu affinity {sorted(request.cpus)}: {exc.strerror}')
    try:
        grant.cpus = sorted(os.sched_getaffinity(0))
    except OSError:
        pass
    if request.priority:
        # every thread of the process (the bus notifier's too), and those started later
        try:
            tids = [int(t) for t in os.listdir('/proc/self/task')] if whole_process else [0]
        except OSError:
            tids = [0]
        param = os.sched_param(request.priority)
        for tid in tids:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            except OSError as exc:
                grant.refused.append(f'SCHED_FIFO priority {request.priority} (thread {tid}): '
                                     f'{exc.strerror} (needs CAP_SYS_NICE or ulimit -r)')
                break
    try:
        policy = os.sched_getscheduler(0)
        grant.sched = {os.SCHED_FIFO: 'SCHED_FIFO', os.SCHED_RR: 'SCHED_RR'}.get(
            policy, 'SCHED_OTHER')
        grant.priority = os.sched_getparam(0).sched_priority
    except OSError:
        pass
    if request.lock_memory:
        try:
            _mlockall()
            grant.memory_locked = True
        except OSError as exc:
            grant.memory_locked = False
            grant.refused.append(f'mlockall: {exc.strerror} (needs CAP_IPC_LOCK or ulimit -l)')
    if request.gc is GcMode.FREEZE:
        gc.collect()
        gc.freeze()
    elif request.gc is GcMode.MANUAL:
        gc.collect()
        gc.freeze()
        gc.disable()
    grant.gc = request.gc.value
    return grant


class GcGuard:
    """``GcMode.MANUAL``'s collection between cycles: young generation only, a full one every
    ``full_every`` calls. Returns nothing; call it when the cycle has finished early."""

    def __init__(self, full_every: int = 1000):
        self.full_every = int(full_every)
        self.calls = 0

    def collect_young(self) -> None:
        self.calls += 1
        gc.collect(2 if self.calls % self.full_every == 0 else 0)
