"""The ``cia402_driver`` node's run, without ROS (issue 20, item 5).

:class:`DriverRun` holds a :class:`~hfd_control.cia402.hardware.Cia402Hardware` and the run's
rules: the lifecycle transitions (what configure, activate, deactivate, cleanup and shutdown
do to the drives and the run, and the error a failed one reports), what a force command does
(its refusal reason, the lock-step cycle it triggers, the free-running cycle it starts), the
three cycle forms (lock-step / timer, and the read and write halves of ``cycle: chain``), when
a lock-step run ends and with which error, what the running watchdog does (a dead cycle
thread, a stalled graph, a late command), the foreign-writer latch, and the texts of the
node's log lines and diagnostics.

As in ros2_control, where the hardware component and the controller manager's read -> update
-> write loop are plain classes and the node only wires them to ROS, the node is this run's
:class:`DriverPort`: it moves messages, services, lifecycle transitions, parameters and log
lines between ROS and these calls, and nothing else. The tests of this module need no ROS
(``test/cia402/test_cia402_driver_run.py``).
"""
from __future__ import annotations

import time
from typing import (Any, Callable, Iterable, List, Mapping, Optional, Protocol, Tuple)

from .driver import Feedback
from .driver_settings import DriverSettings
from .hardware import Cia402Hardware
from .realtime import RealtimeGrant
from .safety import Fault

#: ``cycle: chain``: the longest wait for the drives' TPDOs at a cycle's start [periods]
#: (they answered the previous SYNC; on time they are already in the socket buffer; a
#: drives process preempted on a loaded machine answers later: 0.3 lost feedback 3 times in
#: a row within 30 s here, latching FEEDBACK_LOST).
READ_WAIT_PERIODS = 0.8
#: Watchdog ticks between two checks of the force command's writer (10 ms ticks: ≤ 50 ms).
WRITER_CHECK_TICKS = 5
#: Watchdog ticks between two cycle diagnostics (10 ms ticks: 1 Hz).
CYCLE_DIAGNOSTICS_TICKS = 100
#: The topic of the force commands (docs/design_basis.md §4).
FORCE_CMD = '/hfd/force_cmd'
#: The reply to a plain reset while authentication is on (resets come as signed tokens).
RESET_NEEDS_TOKEN = ('reset refused: authentication is on; send a signed token on '
                     '/hfd/reset_auth (python -m hfd_control.nodes.operator reset --key FILE)')
#: The reply of the e-stop service.
ESTOP_REPLY = 'e-stop latched: torque zero, quick stop; call /hfd/reset to clear'


class RunRecord(Protocol):
    """The run's record: the sample published last and whether the run is on (the node's
    :class:`~hfd_control.nodes.time_owner.TimeOwner`)."""

    k: int                              # the sample published last
    running: bool

    def active(self) -> bool:
        """Running, and the ROS context is up."""

    def running_from_here(self) -> None:
        """Sample 0 of the run (activate): running, the wall clock of the run starts."""

    def last_command_ns(self) -> Optional[int]:
        """Stamp of the last command taken [ns] (None: none yet)."""


class DriverPort(Protocol):
    """What a :class:`DriverRun` needs of its node (the ROS side)."""

    values: Mapping[str, Any]           # live parameters (step/stall timeouts, stamp lead)

    def publish_sample(self, fb: Optional[Feedback]) -> None:
        """``/clock`` and (with ``fb``) ``/hfd/joint_states`` of the sample; sets the record's
        ``k``."""

    def finish(self, error: Optional[str]) -> None:
        """End the run (None: complete)."""

    def faults_changed(self, latched: Optional[str]) -> None:
        """The latched faults changed (``latched``: their text, None: none left)."""

    def step_chain(self) -> None:
        """``cycle: chain``: deliver the published sample to the co-located chain."""

    def publish_cycle_diagnostics(self) -> None:
        """The cycle's window on the diagnostics topics."""

    def foreign_writer(self) -> None:
        """A second writer of the force command is there."""

    def start_timer(self) -> None:
        """``cycle: timer``: run :meth:`DriverRun.cycle` on a steady timer at the rate."""

    def cycle_started(self, grant: RealtimeGrant) -> None:
        """On the cycle thread, once: it started with the real-time settings ``grant``."""

    def stop_cycle(self) -> None:
        """Stop the cycle: the timer, the thread and the chain's delivery on it."""


def attempt(call: Callable[[], Any], undo: Callable[[], Any]) -> Optional[str]:
    """``call()``; on an exception ``undo()`` and the error's text (None: it succeeded)."""
    try:
        call()
    except Exception as exc:  # noqa: BLE001 - bus / drive errors are the transition's result
        undo()
        return f'{type(exc).__name__}: {exc}'
    return None


def missing_endpoints(topics: Iterable[Tuple[str, int, int, str]], skip: Iterable[str],
                      count_publishers: Callable[[str], int],
                      count_subscribers: Callable[[str], int]) -> List[str]:
    """The endpoints of the graph table ``topics`` (topic, publishers, subscribers, who) not
    discovered yet, the topics in ``skip`` left out (the node checks its own as matched)."""
    missing = []
    skip = set(skip)
    for topic, n_pub, n_sub, who in topics:
        if topic in skip:
            continue
        if count_publishers(topic) < n_pub:
            missing.append(f'a publisher of {topic} ({who})')
        if count_subscribers(topic) < n_sub:
            missing.append(f'{n_sub} subscriber(s) of {topic} ({who})')
    return missing


class DriverRun:
    """The rules of one driver run (see the module). ``n_steps`` the scenario's samples
    (lock-step ends there), ``dt_ns`` [ns] the sample period, ``port`` the node, ``record``
    the run's record (the node's time owner; None: the port is it too)."""

    def __init__(self, hardware: Cia402Hardware, settings: DriverSettings, n_steps: int,
                 dt_ns: int, port: DriverPort, record: Optional[RunRecord] = None) -> None:
        self.hardware = hardware
        self.settings = settings
        self.lockstep = settings.lockstep
        self.n_steps = int(n_steps)
        self.dt_ns = int(dt_ns)
        self.port = port
        self.record: RunRecord = port if record is None else record
        self.driver, self.supervisor = hardware.driver, hardware.supervisor
        # on python-can's in-process bus the drives are the simulated pair beside the driver
        # (virtual_drives: DriveClock.SYNC, one sample per SYNC): after missed periods the
        # stamp advances 1, not by the periods (drives on their own clock)
        from .virtual_drives import VIRTUAL
        hardware.sync_clocked_drives = self.driver.master.interface == VIRTUAL
        #: CLOCK_MONOTONIC of the last enable and of the last published sample [s]
        self.enabled_at = self.published_at = time.monotonic()

    # ---- the lifecycle (each returns None, or the error text of a failed transition) ----
    def configure(self) -> Optional[str]:
        """Open the bus and check and configure the drives (they stay disabled); a failure
        closes the bus again."""
        return attempt(self.hardware.configure, self.hardware.close)

    def activate(self) -> Optional[str]:
        """Enable both drives (a failure disables them again), publish the sample (sample 0
        the first time) and run the cycle: lock-step per command, ``cycle: timer`` on the
        port's timer, else on the cycle thread once armed (:meth:`arm`)."""
        fb: List[Feedback] = []
        error = attempt(lambda: fb.append(self.hardware.enable()), self.driver.disable)
        if error:
            return error
        port = self.port
        self.record.running_from_here()
        self.enabled_at = time.monotonic()
        port.publish_sample(fb[0])
        if self.settings.timer:
            port.start_timer()
        elif not self.lockstep:
            self.arm(port.cycle_started)
        return None

    def halt(self) -> None:
        """Deactivate (or a lifecycle error): the run and its cycle stop; torque 0 and both
        drives disabled."""
        self.record.running = False
        self.port.stop_cycle()
        self.hardware.halt()

    def cleanup(self) -> None:
        """Close the bus."""
        self.hardware.close()

    def shutdown(self) -> None:
        """The run stops; torque 0, drives disabled, bus closed."""
        self.record.running = False
        self.hardware.shutdown()

    def check_faults(self) -> None:
        """Tell the port when the latched faults changed."""
        n = self.hardware.fault_change()
        if n is not None:
            self.port.faults_changed(self.hardware.fault_text() if n else None)

    # ---- commands ----
    def command(self, reason: Optional[str], t_ns: Optional[int],
                u: Tuple[float, ...]) -> Optional[str]:
        """A force command whose decoding and stamp check gave ``reason``: offered to the
        supervisor; returns why it is dropped (None: counted as accepted)."""
        refused = self.hardware.submit_command(reason, u)
        if reason:
            return reason
        return 'out_of_range' if refused and not self.supervisor.faulted else None

    def after_command(self, reason: Optional[str], t_ns: Optional[int]) -> None:
        """Lock-step: a command of sample k runs the cycle (a valid one, or a non-finite one
        of this sample: its NON_FINITE latch goes out at once); free-running: the first valid
        one starts the cycle."""
        self.check_faults()
        if self.lockstep and (reason is None or (reason == 'non_finite'
                                                 and t_ns == self.record.k * self.dt_ns)):
            self.cycle()
        elif reason is None:
            self.hardware.command_arrived()

    def reference(self, reason: Optional[str], values: Tuple[float, ...]) -> Optional[str]:
        """The reference y_d [m] whose decoding gave ``reason``, for the following-error
        check (non-finite latches ``NON_FINITE``); returns why it is dropped."""
        self.hardware.submit_reference(reason, values[0] if reason is None else None)
        if reason == 'non_finite':
            self.check_faults()
        return reason

    def estop(self, pressed: bool, source: str, latch: bool = False) -> None:
        """The e-stop input held by ``source`` (``pressed``: True/False), or with ``latch``
        a momentary e-stop (the service)."""
        if latch:
            self.hardware.estop(source)
        else:
            self.hardware.set_estop_input(pressed, source)
        self.check_faults()

    def latch_foreign_writer(self, problem: str) -> bool:
        """A sample of a second writer: refused; ``FOREIGN_WRITER`` latched with ``problem``
        (torque 0 at the next cycle). True when it was latched now; then a lock-step run
        sends that torque 0 at once and the node ends it."""
        self.hardware.reject_command('foreign_writer')
        if Fault.FOREIGN_WRITER in self.supervisor.faults:
            return False
        with self.driver.lock:
            self.supervisor.latch(Fault.FOREIGN_WRITER, problem)
        self.check_faults()
        if self.lockstep and self.record.running:
            self.cycle()
            return True
        return False

    def refuse_writer(self, problem: str) -> None:
        """A second writer (``problem``: why it is refused): :meth:`latch_foreign_writer`; a
        lock-step run then ends with the reason."""
        if self.latch_foreign_writer(problem):
            self.port.finish(f'cia402_driver: refused {FORCE_CMD}: {problem}; stopping the run '
                             f'(torque 0, drives quick-stopped)')

    # ---- the cycle ----
    def command_late(self) -> bool:
        """The command of the sample published last has not arrived (an older one applies)."""
        record = self.record
        last_ns = record.last_command_ns()
        return last_ns is None or last_ns < record.k * self.dt_ns

    def cycle(self) -> None:
        """One bus cycle (lock-step, per command; free-running on the timer or the thread).
        Lock-step waits for the (simulated) drives as long as for a command: a missing joint
        state would stall the graph, so a missing answer ends the run."""
        port = self.port
        if not self.record.active():
            return
        timeout = port.values['step_timeout_s']
        fb = self.hardware.step(timeout if self.lockstep else None)
        self.check_faults()
        if not self.lockstep:
            port.publish_sample(fb)
        elif fb is None:
            if Fault.BUS_ERROR in self.supervisor.faults:
                port.finish(f'cia402_driver: bus error at sample {self.driver.k}: '
                            f'{self.supervisor.faults[Fault.BUS_ERROR]}; torque 0, quick stop')
            else:
                port.finish(f'cia402_driver: no TPDO from the drives within {timeout} s at '
                            f'sample {self.driver.k}')
        elif self.driver.k >= self.n_steps:
            self.record.k = self.driver.k
            # like plant_sim, sample n_steps is not published; a run that latched a fault
            # is a failed run (its metrics are those of a stopped machine)
            faults = self.hardware.fault_text()
            port.finish('cia402_driver: the run ended with a latched fault: ' + faults
                        if faults else None)
        else:
            port.publish_sample(fb)

    def cycle_update(self, periods: int = 1) -> None:
        """``cycle: chain``, on the cycle thread: read the drives' answer to the last SYNC
        (sample k; already received when they answer within the period, else waited for at
        most :data:`READ_WAIT_PERIODS`), publish it and step the co-located chain,
        synchronously: its ``/hfd/force_cmd`` k is taken before the write. The stamp follows
        the ``periods`` that passed, but never further ahead than the chain's StampGate takes
        (``max_stamp_lead_s``): a longer gap would make every later sample 'future' to the
        chain's nodes and leave it deaf for good. The lead counts from the last sample *with*
        feedback (:meth:`Cia402Hardware.read`): the chain saw no sample in between."""
        port = self.port
        if not self.record.active():
            return
        rate = self.hardware.rate_hz
        fb = self.hardware.read(READ_WAIT_PERIODS / rate, periods,
                                int(port.values['max_stamp_lead_s'] * rate))
        self.check_faults()
        port.publish_sample(fb)
        port.step_chain()

    def cycle_write(self) -> None:
        """``cycle: chain``: the write half (supervisor on sample k and command k, RPDOs and
        the SYNC of sample k + 1; the drives latch the command at that SYNC)."""
        if self.record.active():
            self.hardware.write()
            self.check_faults()

    def arm(self, on_started: Callable[[RealtimeGrant], None]) -> None:
        """Free-running on the cycle thread: it starts with the graph's answer to sample 0 (a
        fresh graph's first callbacks are slow; a running cycle would count them against
        the watchdog), or ``step_timeout_s`` after now."""
        chain = self.settings.chain
        self.hardware.arm_cycle(
            time.monotonic(), self.port.values['step_timeout_s'],
            self.cycle_write if chain else self.cycle, self.command_late,
            lambda reason: self.check_faults(), on_started,
            update=self.cycle_update if chain else None)

    # ---- the running watchdog ----
    def watch(self, now: float, tick: int, since_command_s: float,
              writer_problem: Callable[[], Optional[str]]) -> None:
        """Watchdog tick ``tick`` at steady time ``now`` [s]: a dead cycle thread ends the
        run; cycle diagnostics every :data:`CYCLE_DIAGNOSTICS_TICKS`; a second writer every
        :data:`WRITER_CHECK_TICKS`; lock-step: no valid command for ``stall_timeout_s`` ends
        the run (the graph stalled), none within ``step_timeout_s`` of the last sample runs
        the cycle without it (the watchdog counts it)."""
        port = self.port
        error = self.hardware.poll(now)
        if error:
            port.finish('cia402_driver: ' + error)
            return
        if tick % CYCLE_DIAGNOSTICS_TICKS == 0:
            port.publish_cycle_diagnostics()
        if tick % WRITER_CHECK_TICKS == 0 \
                and Fault.FOREIGN_WRITER not in self.supervisor.faults and writer_problem():
            port.foreign_writer()
            if not self.record.running:
                return
        if not self.lockstep:
            return
        stall_s = port.values['stall_timeout_s']
        if since_command_s > stall_s:
            port.finish(f'cia402_driver: no valid {FORCE_CMD} for {stall_s} s at sample '
                        f'{self.record.k} (the graph stalled); faults: '
                        + (', '.join(f.name for f in self.supervisor.faults) or 'none'))
        elif now - self.published_at > port.values['step_timeout_s']:
            self.cycle()

    # ---- texts ----
    def fault_message(self) -> Optional[str]:
        """The diagnostics message while a fault is latched (None: none is)."""
        if not self.supervisor.faulted:
            return None
        return 'FAULT latched (reset required): ' + self.hardware.fault_text()

    def cycle_started_text(self, grant: RealtimeGrant) -> str:
        """The log line of the cycle thread's start."""
        asked_ms = ((self.hardware.start_requested_at or 0.0) - self.enabled_at) * 1e3
        return (f'cycle thread at {self.hardware.rate_hz:g} Hz'
                + (' (read -> update of the co-located chain -> write)'
                   if self.settings.chain else '')
                + f', started {(time.monotonic() - self.enabled_at) * 1e3:.0f} ms after '
                f'enable (asked to start {asked_ms:.0f} ms after it: the first command or the '
                f'step_timeout_s wait); real time granted: {grant.summary()}')

    def stopped_text(self, by_signal: bool) -> str:
        """The log line of the driver's stop (torque 0, drives disabled, bus closed)."""
        by = ' by a signal (SIGINT/SIGTERM)' if by_signal else ''
        return f'stopped{by}: {self.hardware.stop_summary()}, bus closed'
