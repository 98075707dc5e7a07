"""Machine-safety supervisor of the hardware driver: no ROS, no bus, one call per cycle.

Every cycle the driver calls :meth:`SafetySupervisor.cycle` with the measured table position and
the drive status; it returns the forces to send and whether the drives may stay enabled. The
supervisor latches a fault, sets the forces to zero **in the same cycle** and asks for a quick
stop when any of these happens:

=====================  ============================================================  ==========
fault                  condition                                                      zero after
=====================  ============================================================  ==========
``WATCHDOG``           no valid command for more than ``watchdog_cycles`` cycles       N + 1
``NON_FINITE``         a NaN/inf force or reference arrives                            1
``OUT_OF_RANGE``       ``|u_i| > reject_factor · force_limit_i``                       1
``FOLLOWING_ERROR``    ``|y_d − z2| > following_error_m``                              0 (same)
``DRIVE_FAULT``        the fault bit (3) of a statusword 0x6041 is set                 0 (same)
``ESTOP``              the e-stop service or topic                                     1
``FEEDBACK_LOST``      no TPDO from a drive for ``max_missed_tpdo`` cycles             N
``BUS_ERROR``          the bus raised in a cycle (python-can, canopen, OS error)       0 (same)
``FOREIGN_WRITER``     a second writer of the force command (the node's check)         1
``CYCLE_TIMING``       N late commands / missed periods in a row (``cycle`` policy)     0 (same)
=====================  ============================================================  ==========

("zero after" counts cycles from the cycle in which the cause is seen or the message arrives.)
Valid commands below the reject bound are clamped to ``±force_limit_i`` on every sample.
A latched fault is cleared only by :meth:`request_reset`, never by a new command; commands that
arrive while faulted are counted and dropped, and after a reset only commands newer than the
reset are applied. Between two valid commands the last one is held (a hardware driver applies
the newest command each cycle, docs/design_basis.md §4); the watchdog, armed when the drives
are enabled (:meth:`SafetySupervisor.arm`), bounds how long, and also trips when no command
ever comes.
"""
from __future__ import annotations

import enum
import math
from typing import Dict, NamedTuple, Optional, Tuple

from .units import SafetyConfig


class Fault(enum.Enum):
    WATCHDOG = 'command watchdog'
    NON_FINITE = 'non-finite input'
    OUT_OF_RANGE = 'command out of range'
    FOLLOWING_ERROR = 'following error'
    DRIVE_FAULT = 'drive fault'
    ESTOP = 'emergency stop'
    FEEDBACK_LOST = 'drive feedback lost'
    BUS_ERROR = 'bus error'
    FOREIGN_WRITER = 'foreign command writer'
    CYCLE_TIMING = 'cycle timing'


class CycleOutput(NamedTuple):
    force_N: Tuple[float, float]     # [N] (u1, u2) to send this cycle; (0, 0) unless running
    enable: bool                     # False → take the drives out of operation (quick stop)
    fault_reset: bool                # True in the cycle after a reset request: pulse bit 7


#: Cycles after a reset in which a drive's fault bit is not latched again: the fault-reset
#: controlword needs one SYNC to reach the drive and one TPDO to come back.
RESET_GRACE_CYCLES = 3


class SafetySupervisor:
    """Command watchdog, limits, following error, e-stop and drive faults, latched."""

    def __init__(self, config: SafetyConfig, force_limits_N: Tuple[float, float]):
        self.config = config
        self.force_limits_N = (float(force_limits_N[0]), float(force_limits_N[1]))
        self._reject = tuple(config.reject_factor * f for f in self.force_limits_N)
        self.faults: Dict[Fault, str] = {}
        self.counters: Dict[str, int] = {
            'commands_accepted': 0, 'commands_rejected': 0, 'commands_dropped_faulted': 0,
            'commands_clamped': 0, 'references_rejected': 0, 'cycles': 0, 'resets': 0}
        self._command: Optional[Tuple[float, float]] = None
        self._fresh = False
        self._armed = False
        self._since_command = 0
        self._y_d: Optional[float] = None
        self._estop_input = False
        self._reset_pending = False
        self._grace_until = -1
        self._missed = 0
        self.last_rejection = ''

    # -- state ----------------------------------------------------------------------------
    @property
    def faulted(self) -> bool:
        return bool(self.faults)

    @property
    def state(self) -> str:
        if self.faults:
            return 'faulted'
        return 'running' if self._command is not None else 'waiting for command'

    def latch(self, fault: Fault, reason: str) -> None:
        """Latch ``fault`` found outside the supervisor (the bus, the command path): torque
        zero from the next decision, quick stop, cleared only by :meth:`request_reset`."""
        self._latch(fault, reason)

    def _latch(self, fault: Fault, reason: str) -> None:
        if fault not in self.faults:
            self.faults[fault] = reason
        self._command = None
        self._fresh = False

    def _reject_input(self, counter: str, reason: str) -> str:
        self.counters[counter] += 1
        self.last_rejection = reason
        return reason

    def arm(self) -> None:
        """Start the command watchdog (the driver calls this when the drives are enabled): from
        now on, ``watchdog_cycles`` cycles without a valid command latch ``WATCHDOG`` — also
        before the first command, so a graph that never delivers one cannot leave the machine
        enabled at zero torque without a fault."""
        self._armed = True
        self._since_command = 0

    # -- inputs (called from message callbacks) ----------------------------------------------
    def submit_command(self, u1: float, u2: float) -> Optional[str]:
        """Offer a force command [N]; returns None if accepted, else the rejection reason.

        Structural checks (names, lengths, stamps) belong to the caller; this checks values.
        """
        if not (math.isfinite(u1) and math.isfinite(u2)):
            reason = f'non-finite force command ({u1!r}, {u2!r})'
            self._latch(Fault.NON_FINITE, reason)
            return self._reject_input('commands_rejected', reason)
        for i, (u, bound) in enumerate(((u1, self._reject[0]), (u2, self._reject[1]))):
            if abs(u) > bound:
                reason = (f'|u{i + 1}| = {abs(u):.1f} N exceeds the reject bound {bound:.1f} N '
                          f'({self.config.reject_factor} x force limit)')
                self._latch(Fault.OUT_OF_RANGE, reason)
                return self._reject_input('commands_rejected', reason)
        if self.faults:
            self.counters['commands_dropped_faulted'] += 1
            return 'faulted: command dropped until reset'
        l1, l2 = self.force_limits_N
        c1, c2 = max(-l1, min(l1, u1)), max(-l2, min(l2, u2))
        if (c1, c2) != (u1, u2):
            self.counters['commands_clamped'] += 1
        self._command = (c1, c2)
        self._fresh = True
        self.counters['commands_accepted'] += 1
        return None

    def reject_command(self, reason: str) -> str:
        """Count a structurally invalid command (wrong names, length, stamp); not applied."""
        return self._reject_input('commands_rejected', reason)

    def submit_reference(self, y_d: float) -> Optional[str]:
        """Offer the reference position y_d [m] for the following-error check."""
        if not math.isfinite(y_d):
            reason = f'non-finite reference y_d = {y_d!r}'
            self._latch(Fault.NON_FINITE, reason)
            return self._reject_input('references_rejected', reason)
        self._y_d = float(y_d)
        return None

    def estop(self, source: str) -> None:
        """Momentary e-stop (a service call) from ``source``: latch, zero torque, quick stop."""
        self._latch(Fault.ESTOP, f'e-stop from {source}')

    def set_estop_input(self, pressed: bool, source: str = 'topic') -> None:
        """Maintained e-stop input (a topic or a wired input): pressed latches and blocks
        :meth:`request_reset` until released; releasing does not clear the fault."""
        self._estop_input = bool(pressed)
        if pressed:
            self._latch(Fault.ESTOP, f'e-stop input from {source} pressed')

    def request_reset(self) -> Tuple[bool, str]:
        """Ask to clear the latched faults (done at the next cycle). Refused while e-stop held."""
        if self._estop_input:
            return False, 'e-stop input still asserted: release it first'
        if not self.faults:
            return True, 'no fault latched'
        self._reset_pending = True
        return True, 'reset accepted: ' + ', '.join(f.name for f in self.faults)

    # -- the cycle --------------------------------------------------------------------------
    def cycle(self, k: int, z2: Optional[float], drive_fault: bool) -> CycleOutput:
        """One control cycle ``k``: ``z2`` [m] measured (None = no feedback this cycle)."""
        self.counters['cycles'] += 1
        fault_reset = False
        if self._reset_pending:
            self._reset_pending = False
            self.faults.clear()
            self._command = None
            self._since_command = 0
            self._missed = 0
            self._grace_until = k + RESET_GRACE_CYCLES
            self.counters['resets'] += 1
            fault_reset = True
        # feedback
        if z2 is None:
            self._missed += 1
            if self._missed >= self.config.max_missed_tpdo:
                self._latch(Fault.FEEDBACK_LOST,
                            f'no drive feedback for {self._missed} cycles (cycle {k})')
        else:
            self._missed = 0
        if drive_fault and k > self._grace_until:
            self._latch(Fault.DRIVE_FAULT, f'drive statusword fault bit set (cycle {k})')
        # following error on the newest reference
        if z2 is not None and self._y_d is not None and self._command is not None:
            err = self._y_d - z2
            if abs(err) > self.config.following_error_m:
                self._latch(Fault.FOLLOWING_ERROR,
                            f'|y_d - z2| = {abs(err) * 1e6:.1f} um > '
                            f'{self.config.following_error_m * 1e6:.1f} um (cycle {k})')
        # command watchdog (armed at enable; restarted by a reset)
        if self._armed and not self.faults:
            if self._fresh:
                self._since_command = 0
            else:
                self._since_command += 1
                if self._since_command > self.config.watchdog_cycles:
                    self._latch(Fault.WATCHDOG,
                                f'no valid command for {self._since_command} cycles (cycle {k})')
        self._fresh = False
        if self.faults:
            return CycleOutput((0.0, 0.0), False, fault_reset)
        force = self._command if self._command is not None else (0.0, 0.0)
        return CycleOutput(force, True, fault_reset)
