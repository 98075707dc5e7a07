"""The CiA 402 hardware as the driver node uses it, without ROS (issue 20, item 5).

:class:`Cia402Hardware` owns the bus cycle (:class:`~hfd_control.cia402.driver.Cia402Driver`:
read from the bus, safety supervisor, write), the free-running cycle thread
(:class:`~hfd_control.cia402.cycle.HardwareCycle`: timing, diagnostics counters, the
cycle-timing policy) and the operator decisions (commands, reference, e-stop, reset requests).
The ``cia402_driver`` node only turns messages and services into these calls and feedback into
messages; everything here runs without rclpy (``test_cia402_has_no_ros``).

Threads: in the free-running mode the cycle thread calls :meth:`Cia402Hardware.step` while the
node's executor thread calls the ``submit_*`` / ``estop`` / ``request_reset`` methods; every
supervisor call holds :attr:`Cia402Driver.lock`.
"""
from __future__ import annotations

import math
import time
from typing import Callable, List, Optional, Tuple

from .cycle import CyclePolicy, HardwareCycle, Level
from .driver import Cia402Driver, Feedback
from .realtime import RealtimeGrant, RealtimeRequest
from .units import Cia402Config


class Cia402Hardware:
    """The driver's hardware side (see the module docstring). ``rate_hz`` [Hz] the cycle."""

    def __init__(self, config: Cia402Config, rate_hz: float, interface: Optional[str] = None,
                 channel: Optional[str] = None, realtime: RealtimeRequest = RealtimeRequest()):
        self.config = config
        self.rate_hz = float(rate_hz)
        self.driver = Cia402Driver(config, self.rate_hz, interface, channel)
        self.supervisor = self.driver.supervisor
        self.realtime = realtime
        self.cycle: Optional[HardwareCycle] = None
        self.last_reset = ''
        self.reset_requests = 0
        self._faults_seen = 0
        self._first_command_by: Optional[float] = None
        self._cycle_args: Optional[tuple] = None
        self.start_requested_at: Optional[float] = None
        #: the drives advance one sample per SYNC (the in-process simulated pair,
        #: ``DriveClock.SYNC``), not with time: after missed periods the sample read is still
        #: the next one, so its stamp advances by 1 (drives on their own clock: by the periods)
        self.sync_clocked_drives = False
        self._seen_k: Optional[int] = None      # the last sample read with feedback

    # ---- inputs (any thread) ----
    def submit_command(self, reason: Optional[str], u: Tuple[float, ...]) -> Optional[str]:
        """A force command [N] whose structural check gave ``reason`` (None = passed):
        non-finite latches ``NON_FINITE``, another reason is counted, a valid one is offered to
        the supervisor. Returns the supervisor's refusal (None = applied from the next cycle)."""
        with self.driver.lock:
            if reason is None:
                return self.supervisor.submit_command(u[0], u[1])
            if reason == 'non_finite':
                self.supervisor.submit_command(math.nan, math.nan)
            else:
                self.supervisor.reject_command(reason)
            return reason

    def submit_reference(self, reason: Optional[str], y_d: Optional[float]) -> None:
        """The reference y_d [m] for the following-error check (``reason`` as above)."""
        with self.driver.lock:
            if reason == 'non_finite':
                self.supervisor.submit_reference(math.nan)
            elif reason is None:
                self.supervisor.submit_reference(y_d)

    def reject_command(self, reason: str) -> None:
        with self.driver.lock:
            self.supervisor.reject_command(reason)

    def estop(self, source: str) -> None:
        with self.driver.lock:
            self.supervisor.estop(source)

    def set_estop_input(self, pressed: bool, source: str) -> None:
        with self.driver.lock:
            self.supervisor.set_estop_input(pressed, source)

    def request_reset(self, problem: Optional[str] = None) -> Tuple[bool, str]:
        """A reset request; ``problem`` (the node's refusal: a foreign client, no signature)
        refuses it. Counted and kept as :attr:`last_reset`."""
        if problem:
            ok, text = False, problem
        else:
            with self.driver.lock:
                ok, text = self.supervisor.request_reset()
        self.reset_requests += 1
        self.last_reset = text
        return ok, text

    # ---- faults ----
    def fault_text(self) -> str:
        return '; '.join(f'{f.name}: {r}' for f, r in self.supervisor.faults.items())

    def fault_change(self) -> Optional[int]:
        """The number of latched faults when it changed since the last call, else None."""
        n = len(self.supervisor.faults)
        if n == self._faults_seen:
            return None
        self._faults_seen = n
        return n

    # ---- lifecycle ----
    @property
    def connected(self) -> bool:
        return self.driver.master.connected

    def configure(self) -> None:
        """Open the bus, check and configure the drives (they stay disabled)."""
        self.driver.configure()

    def enable(self) -> Feedback:
        """Both drives to *operation enabled*; the sample."""
        fb = self.driver.enable()
        self._seen_k = fb.k
        return fb

    def halt(self) -> None:
        """Stop the cycle; torque 0 and both drives disabled (if they were enabled)."""
        self.stop_cycle()
        if self.driver.master.connected and self.driver.k >= 0:
            self.driver.disable()

    def close(self) -> None:
        """Close the bus (no disabling)."""
        self.driver.master.shutdown()

    def shutdown(self) -> None:
        """Torque 0, drives disabled, bus closed."""
        self.halt()
        self.driver.shutdown()

    # ---- the cycle ----
    def step(self, timeout_s: Optional[float] = None) -> Optional[Feedback]:
        """One bus cycle (lock-step: called per command; free-running: by the thread)."""
        return self.driver.step(timeout_s)

    def write(self) -> None:
        """The write half of a split cycle (:meth:`Cia402Driver.write`)."""
        self.driver.write()

    def read(self, timeout_s: float, periods: int = 1, max_lead: int = 0
             ) -> Optional[Feedback]:
        """The read half of a split cycle (:meth:`Cia402Driver.read`); ``periods`` since the
        last read (1 for :attr:`sync_clocked_drives`). ``max_lead`` > 0 [samples]: the stamp
        is never more than that ahead of the last sample *with* feedback (the last one the
        chain saw): the chain's ``StampGate`` drops a sample further ahead as ``future``, and
        every later one with it (the chain went deaf after a stall that followed lost feedback:
        the cap was taken from the driver's count, which runs on without feedback)."""
        if self.sync_clocked_drives:
            periods = 1
        elif max_lead > 0 and self._seen_k is not None:
            periods = max(1, min(periods, self._seen_k + max_lead - self.driver.k))
        fb = self.driver.read(timeout_s, periods)
        if fb is not None:
            self._seen_k = fb.k
        return fb

    def arm_cycle(self, now: float, wait_s: float, step: Callable[[], None],
                  is_late: Callable[[], bool], on_fault: Callable[[str], None],
                  on_started: Callable[[RealtimeGrant], None],
                  update: Optional[Callable[[int], None]] = None) -> None:
        """Prepare the free-running cycle: it starts at the first valid command
        (:meth:`command_arrived`) or ``wait_s`` [s] after ``now`` (:meth:`poll`).
        ``update``: read -> update -> write (:class:`HardwareCycle`)."""
        if self.cycle is None:
            self._cycle_args = (step, is_late, on_fault, on_started, update)
            self._first_command_by = now + wait_s

    def command_arrived(self) -> None:
        if self._first_command_by is not None:
            self.start_cycle()

    def start_cycle(self) -> None:
        #: CLOCK_MONOTONIC when the cycle was started (first command, or the wait ran out)
        self.start_requested_at = time.monotonic()
        self._first_command_by = None
        if self.cycle is not None or self._cycle_args is None:
            return
        step, is_late, on_fault, on_started, update = self._cycle_args
        self.cycle = HardwareCycle(self.rate_hz, step, is_late,
                                   CyclePolicy(self.config.cycle, self.supervisor),
                                   lambda: self.driver.k, on_fault=on_fault,
                                   realtime=self.realtime, on_started=on_started,
                                   update=update, sync_phase=self.config.cycle.sync_phase)
        self.driver.master.receive_in_cycle()
        self.cycle.start()

    def stop_cycle(self) -> None:
        self._first_command_by = None
        self._cycle_args = None
        if self.cycle is not None:
            self.cycle.stop()
            self.cycle = None

    def poll(self, now: float) -> Optional[str]:
        """The node's watchdog tick: start a cycle whose first command did not come; the
        error that stopped the cycle thread, if one did."""
        if self._first_command_by is not None and now > self._first_command_by:
            self.start_cycle()
        if self.cycle is not None and self.cycle.error is not None:
            exc = self.cycle.error
            return f'the cycle thread stopped: {type(exc).__name__}: {exc}'
        return None

    # ---- status ----
    def cycle_status(self) -> Optional[Tuple[Level, str, List[Tuple[str, str]]]]:
        """The cycle's window since the last call: level, message, key values (None without a
        running cycle)."""
        cycle = self.cycle
        if cycle is None:
            return None
        level, reasons, window = cycle.diagnostics(take=True)
        message = '; '.join(reasons) if reasons else \
            f'{self.rate_hz:g} Hz cycle within its thresholds'

        def text(v):
            return f'{v:.1f}' if isinstance(v, float) else str(v)
        values = [(k, text(v)) for k, v in window.items()]
        values += [(f'total/{k}', text(v)) for k, v in cycle.stats.as_dict().items()]
        if cycle.grant is not None:
            values.append(('rt', cycle.grant.summary()))
        return level, message, values

    def status_values(self) -> List[Tuple[str, object]]:
        """Supervisor, bus, drives: the driver's key values for diagnostics."""
        sup, drv = self.supervisor, self.driver
        vals = [('supervisor', sup.state),
                ('faults', ','.join(f.name for f in sup.faults) or 'none'),
                ('missed_feedback', drv.missed_feedback),
                ('bus_errors', drv.bus_errors), ('last_bus_error', drv.last_bus_error or 'none'),
                ('last_reset', self.last_reset or 'none'),
                ('reset_requests', self.reset_requests),
                ('controlwords', ' '.join(f'0x{c:04X}' for c in drv.last_controlwords)),
                ('target_torque_per_mille', ' '.join(str(t) for t in drv.last_torques))]
        vals += [(f'fault/{f.name}', r) for f, r in sup.faults.items()]
        vals += [(f'safety/{k}', n) for k, n in sup.counters.items()]
        fb = drv.feedback
        if fb is not None:
            for axis, state, sw in zip(self.config.axes, fb.states, fb.statuswords):
                vals += [(f'{axis.name}/state', state.value),
                         (f'{axis.name}/statusword', f'0x{sw:04X}')]
        return vals

    def stop_summary(self) -> str:
        """What went out last: target torques and controlwords."""
        drv = self.driver
        return (f'target torque {" ".join(str(t) for t in drv.last_torques)} per mille, '
                f'controlwords {" ".join(f"0x{c:04X}" for c in drv.last_controlwords)}')
