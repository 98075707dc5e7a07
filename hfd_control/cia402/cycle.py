"""The free-running hardware cycle of the CiA 402 driver: one thread owns the period (no ROS).

As ros2_control's ``controller_manager`` loop (read -> update -> write in one real-time thread,
periodicity and execution time measured, overruns counted), :class:`HardwareCycle` runs
``step()`` every ``1/rate_hz`` s of CLOCK_MONOTONIC on its own thread, not on an executor's
timer: the bus exchange (RPDO, SYNC, wait for the TPDOs) then blocks only this thread while the
executor delivers commands. Its deadline is absolute; a cycle that starts more than one period
late *skips* the periods it missed (counted as **missed**, as a timer that does not drift).
Before each step ``is_late()`` tells whether the command of the previous sample had arrived
(else the step applies an older one: a **late command**).

:class:`CycleStats` keeps, per diagnostics window and in total: periodicity (interval between
two cycle starts: mean, std dev, max), execution time (mean, max), overruns (cycles that took
longer than the period), missed periods, late commands; :func:`diagnostic_level` grades a
window against :class:`~hfd_control.cia402.units.CycleConfig`'s thresholds (OK / WARN /
ERROR). The policy (:class:`CyclePolicy`): ``max_consecutive_late`` late commands or
``max_consecutive_missed`` missed periods in a row latch ``Fault.CYCLE_TIMING`` in the safety
supervisor (torque 0 and quick stop from that same cycle).

The thread lowers the interpreter's switch interval (``sys.setswitchinterval``, 5 ms by
default) to a fifth of the period: otherwise the cycle, woken on time, waits up to 5 ms for the
GIL held by the executor thread.

Per-cycle work allocates no container: the statistics are running sums of floats.
"""
from __future__ import annotations

import enum
import gc
import math
import sys
import threading
import time
from typing import Callable, Dict, List, Optional

from .realtime import GcMode, RealtimeGrant, RealtimeRequest, apply_realtime
from .safety import Fault, SafetySupervisor
from .units import CycleConfig


class Level(enum.IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2


class _Running:
    """Mean, variance and max of a stream of floats (sums; no allocation per value)."""

    __slots__ = ('n', 's', 'ss', 'max')

    def __init__(self):
        self.n, self.s, self.ss, self.max = 0, 0.0, 0.0, 0.0

    def add(self, x: float) -> None:
        self.n += 1
        self.s += x
        self.ss += x * x
        if x > self.max:
            self.max = x

    @property
    def mean(self) -> float:
        return self.s / self.n if self.n else math.nan

    @property
    def std(self) -> float:
        if self.n < 2:
            return math.nan
        var = (self.ss - self.s * self.s / self.n) / (self.n - 1)
        return math.sqrt(max(var, 0.0))


class CycleStats:
    """Timing of the cycle, per window (:meth:`take_window`) and in total. Times in [s]."""

    def __init__(self, period_s: float):
        self.period_s = float(period_s)
        self.cycles = 0
        self.missed = 0
        self.late = 0
        self.overruns = 0
        self.late_syncs = 0                 # writes that went out after the SYNC phase
        self.consecutive_late = 0
        self.consecutive_missed = 0
        self.total_interval = _Running()
        self.total_exec = _Running()
        self.total_cpu = _Running()         # the cycle thread's CPU time per cycle
        self.total_read = _Running()        # read -> update part of the execution time
        self._new_window()

    def _new_window(self) -> None:
        self.interval = _Running()
        self.exec = _Running()
        self.window_missed = self.window_late = self.window_overruns = 0

    def begin(self, missed: int, late: bool) -> None:
        """A cycle starts: ``missed`` periods were skipped before it; ``late``: the command of
        the previous sample had not arrived."""
        self.cycles += 1
        self.missed += missed
        self.window_missed += missed
        self.consecutive_missed = self.consecutive_missed + missed if missed else 0
        if late:
            self.late += 1
            self.window_late += 1
            self.consecutive_late += 1
        else:
            self.consecutive_late = 0

    def end(self, interval_s: Optional[float], exec_s: float, cpu_s: float = math.nan,
            update_s: float = math.nan) -> None:
        """The cycle ended: ``interval_s`` from the previous start (None for the first),
        ``exec_s`` its execution time [s], ``cpu_s`` the thread's CPU time in it (the rest
        of ``exec_s`` is waiting: for the bus, the interpreter lock, the CPU), ``update_s``
        the read -> update part of ``exec_s`` (split cycle)."""
        if cpu_s == cpu_s:
            self.total_cpu.add(cpu_s)
        if update_s == update_s:
            self.total_read.add(update_s)
        if interval_s is not None:
            self.interval.add(interval_s)
            self.total_interval.add(interval_s)
        self.exec.add(exec_s)
        self.total_exec.add(exec_s)
        if exec_s > self.period_s:
            self.overruns += 1
            self.window_overruns += 1

    def window(self) -> Dict[str, float]:
        """The current window's figures ([µs] for times)."""
        return {'cycles': self.exec.n,
                'periodicity_mean_us': self.interval.mean * 1e6,
                'periodicity_std_us': self.interval.std * 1e6,
                'periodicity_max_us': self.interval.max * 1e6,
                'execution_time_mean_us': self.exec.mean * 1e6,
                'execution_time_max_us': self.exec.max * 1e6,
                'overruns': self.window_overruns, 'missed_cycles': self.window_missed,
                'late_commands': self.window_late}

    def take_window(self) -> Dict[str, float]:
        """The current window's figures; starts a new window."""
        out = self.window()
        self._new_window()
        return out

    def as_dict(self) -> Dict[str, float]:
        """Totals since the cycle started ([µs] for times)."""
        return {'cycles': self.cycles, 'missed_cycles': self.missed,
                'late_commands': self.late, 'overruns': self.overruns,
                'late_syncs': self.late_syncs,
                'periodicity_mean_us': self.total_interval.mean * 1e6,
                'periodicity_std_us': self.total_interval.std * 1e6,
                'periodicity_max_us': self.total_interval.max * 1e6,
                'execution_time_mean_us': self.total_exec.mean * 1e6,
                'execution_time_max_us': self.total_exec.max * 1e6,
                'cpu_time_mean_us': self.total_cpu.mean * 1e6,
                'update_time_mean_us': self.total_read.mean * 1e6}


def diagnostic_level(window: Dict[str, float], period_s: float,
                     config: CycleConfig) -> tuple:
    """``(Level, reasons)`` of a window (:meth:`CycleStats.window`) against the thresholds."""
    period_us = period_s * 1e6
    level, reasons = Level.OK, []
    checks = (
        ('periodicity mean error', abs(window['periodicity_mean_us'] - period_us),
         config.periodicity_mean_error_warn_pct, config.periodicity_mean_error_error_pct),
        ('periodicity std dev', window['periodicity_std_us'],
         config.periodicity_std_warn_pct, config.periodicity_std_error_pct),
        ('execution time mean', window['execution_time_mean_us'],
         config.execution_time_mean_warn_pct, config.execution_time_mean_error_pct))
    for name, value_us, warn, err in checks:
        if math.isnan(value_us):
            continue
        pct = 100.0 * value_us / period_us
        if pct > err:
            level = Level.ERROR
            reasons.append(f'{name} {pct:.1f} % of the period > {err:g} %')
        elif pct > warn:
            level = max(level, Level.WARN)
            reasons.append(f'{name} {pct:.1f} % of the period > {warn:g} %')
    if window['missed_cycles'] or window['overruns']:
        level = max(level, Level.WARN)
        reasons.append(f'{window["missed_cycles"]} missed cycle(s), {window["overruns"]} '
                       f'overrun(s)')
    return level, reasons


class CyclePolicy:
    """N late commands / missed periods in a row -> ``Fault.CYCLE_TIMING`` (latched)."""

    def __init__(self, config: CycleConfig, supervisor: SafetySupervisor):
        self.config = config
        self.supervisor = supervisor

    def check(self, stats: CycleStats, k: int) -> Optional[str]:
        c = self.config
        reason = None
        if c.max_consecutive_late and stats.consecutive_late >= c.max_consecutive_late:
            reason = (f'{stats.consecutive_late} late commands in a row (limit '
                      f'{c.max_consecutive_late}) at cycle {k}')
        elif c.max_consecutive_missed and stats.consecutive_missed >= c.max_consecutive_missed:
            reason = (f'{stats.consecutive_missed} missed periods in a row (limit '
                      f'{c.max_consecutive_missed}) at cycle {k}')
        if reason is not None and Fault.CYCLE_TIMING not in self.supervisor.faults:
            self.supervisor.latch(Fault.CYCLE_TIMING, reason)
            return reason
        return None


class HardwareCycle:
    """Runs ``step()`` every period on its own thread (see the module docstring).

    ``step()`` does the bus cycle and publishes; ``is_late()`` is asked before it;
    ``on_fault(reason)`` is called (on this thread) when the policy latches a fault;
    ``current_k()`` names the cycle in fault reasons.
    """

    def __init__(self, rate_hz: float, step: Callable[[], None], is_late: Callable[[], bool],
                 policy: CyclePolicy, current_k: Callable[[], int],
                 on_fault: Callable[[str], None] = lambda reason: None,
                 realtime: RealtimeRequest = RealtimeRequest(gc=GcMode.AUTO),
                 on_started: Callable[[RealtimeGrant], None] = lambda grant: None,
                 update: Optional[Callable[[int], None]] = None, sync_phase: float = 0.0):
        self.period_s = 1.0 / float(rate_hz)
        #: with ``update``: the write goes out ``sync_phase`` periods after the cycle's
        #: deadline (the drives sample at the SYNC: its instant must not move with the chain's
        #: execution time); a chain that ends later writes at once (counted: ``late_syncs``)
        self._sync_phase_s = float(sync_phase) * self.period_s
        #: read -> update -> write (ros2_control): ``update(periods)`` (read the drives' answer
        #: to the last SYNC, step the chain; ``periods`` since the last cycle, > 1 after missed
        #: ones) runs first in each cycle but the first, then ``is_late()``, then ``step()``
        #: (the write); None: ``step()`` alone
        self._update = update
        self.stats = CycleStats(self.period_s)
        self._step, self._is_late, self._policy = step, is_late, policy
        self._current_k, self._on_fault = current_k, on_fault
        self._realtime, self._on_started = realtime, on_started
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.grant: Optional[RealtimeGrant] = None
        self.error: Optional[BaseException] = None
        self.lock = threading.Lock()        # held while stats are updated (diagnostics read)

    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name='cia402_cycle', daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop after the running cycle (never inside one); joins the thread."""
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread is not None and not self._stop.is_set()

    def _run(self) -> None:
        # a thread waiting for the GIL asks for it only after the switch interval (5 ms by
        # default): longer than the period. Ask within a fifth of it.
        # the switch interval and the collector are the process's: put them back when the
        # cycle ends (a driver in a test process or beside other work must not leave the
        # collector frozen: objects frozen at start-up, e.g. earlier nodes, would never go)
        switch, gc_enabled = sys.getswitchinterval(), gc.isenabled()
        try:
            self._run_cycles()
        finally:
            sys.setswitchinterval(switch)
            if self._realtime.gc is not GcMode.AUTO:
                gc.unfreeze()
                if gc_enabled:
                    gc.enable()
                gc.collect()

    def _run_cycles(self) -> None:
        if sys.getswitchinterval() > self.period_s / 5:
            sys.setswitchinterval(self.period_s / 5)
        self.grant = apply_realtime(self._realtime, whole_process=False)
        self._on_started(self.grant)
        manual_gc = self._realtime.gc is GcMode.MANUAL
        period = self.period_s
        clock, sleep, stop = time.monotonic, time.sleep, self._stop
        cpu = time.thread_time
        stats, policy = self.stats, self._policy
        deadline = clock()
        previous = None
        update, first = self._update, True
        sync_phase = self._sync_phase_s if update is not None else 0.0
        try:
            while not stop.is_set():
                now = clock()
                if deadline > now:
                    sleep(deadline - now)
                    now = clock()
                missed = int((now - deadline) / period) if now - deadline >= period else 0
                deadline += missed * period         # this cycle's deadline
                sync_at = deadline + sync_phase
                deadline += period
                cpu0 = cpu()
                idle = 0.0
                if update is not None:
                    if not first:           # sample 0 was published at enable
                        update(missed + 1)      # periods since the last cycle
                    first = False
                    t = clock()
                    updated = t - now
                    if sync_phase:
                        if t < sync_at:
                            sleep(sync_at - t)
                            idle = clock() - t      # not execution time
                        elif t > sync_at + 0.1 * period:
                            stats.late_syncs += 1
                else:
                    updated = math.nan
                late = self._is_late()
                with self.lock:
                    stats.begin(missed, late)
                # the policy decides before the step, so its torque 0 goes out in this cycle
                reason = policy.check(stats, self._current_k())
                if reason is not None:
                    self._on_fault(reason)
                self._step()
                end = clock()
                with self.lock:
                    stats.end(None if previous is None else now - previous, end - now - idle,
                              cpu() - cpu0, updated)
                previous = now
                if manual_gc and deadline - clock() > 0.3 * period:
                    gc.collect(0)
        except BaseException as exc:  # noqa: BLE001 - reported by the owner, cycle stops
            self.error = exc
            raise

    def diagnostics(self, take: bool = True) -> List:
        """``[(Level, reasons, window figures)]`` of the window (a new one if ``take``)."""
        with self.lock:
            window = self.stats.take_window() if take else self.stats.window()
        level, reasons = diagnostic_level(window, self.period_s, self._policy.config)
        return [level, reasons, window]
