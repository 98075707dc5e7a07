"""The hardware driver's cycle without ROS: CANopen master + safety supervisor + units.

:class:`Cia402Driver` is what the ``cia402_driver`` node wraps; tests drive it directly against
:class:`~hfd_control.cia402.sim_drive.SimulatedDrivePair`. One call of :meth:`step` is one SYNC
cycle: supervisor decision on the newest feedback and command → controlword + target torque to
each drive → SYNC → feedback of the next sample.
"""
from __future__ import annotations

import threading
from typing import NamedTuple, Optional, Tuple

from .errors import StateMachineError
from .master import Cia402Master, DriveFeedback
from .safety import CycleOutput, Fault, SafetySupervisor
from .state_machine import (CW_DISABLE_VOLTAGE, CW_FAULT_RESET, DriveState,
                            controlword_towards, decode_statusword, is_fault)
from .units import Cia402Config

#: What the bus may raise inside a cycle (python-can's ``CanError`` family, canopen's errors and
#: OS errors of the adapter are all ``Exception``; a programming error is one too and is treated
#: the same way: torque zero first, questions later).
BUS_EXCEPTIONS = (Exception,)


class Feedback(NamedTuple):
    """Drive feedback of sample ``k`` in SI units (positions relative to the enable point)."""

    k: int
    position_m: Tuple[float, float]      # (z1, z2) [m]
    velocity_m_s: Tuple[float, float]    # (ż1, ż2) [m/s]
    force_N: Tuple[float, float]         # (u1, u2) [N] torque actual 0x6077, as applied
    states: Tuple[DriveState, DriveState]
    statuswords: Tuple[int, int]

    @property
    def fault(self) -> bool:
        return any(is_fault(sw) for sw in self.statuswords)


class Cia402Driver:
    """Start the drives, then one :meth:`step` per cycle. ``k`` counts samples since enable."""

    def __init__(self, config: Cia402Config, rate_hz: float, interface: Optional[str] = None,
                 channel: Optional[str] = None):
        self.config = config
        self.rate_hz = float(rate_hz)
        self.master = Cia402Master(config, interface, channel, rate_hz)
        self.supervisor = SafetySupervisor(
            config.safety, (config.screw_drive.force_limit_N, config.linear_motor.force_limit_N))
        self.k = -1
        #: held around every supervisor call when a cycle thread runs (HardwareCycle) while
        #: message callbacks submit commands on another thread
        self.lock = threading.Lock()
        self.feedback: Optional[Feedback] = None
        self.last_output: Optional[CycleOutput] = None
        self.last_controlwords: Tuple[int, int] = (CW_DISABLE_VOLTAGE, CW_DISABLE_VOLTAGE)
        self.last_torques: Tuple[int, int] = (0, 0)
        self.missed_feedback = 0
        self.bus_errors = 0
        self.last_bus_error = ''
        self._zero: Optional[Tuple[int, int]] = None
        self._states = (DriveState.NOT_READY_TO_SWITCH_ON,) * 2

    def _decode(self, raw, k: int) -> Feedback:
        a1, a2 = self.config.axes
        z = self._zero
        return Feedback(
            k=k,
            position_m=(a1.position_from_drive(raw[0].position - z[0]),
                        a2.position_from_drive(raw[1].position - z[1])),
            velocity_m_s=(a1.velocity_from_drive(raw[0].velocity),
                          a2.velocity_from_drive(raw[1].velocity)),
            force_N=(a1.force_from_drive(raw[0].torque), a2.force_from_drive(raw[1].torque)),
            states=tuple(decode_statusword(r.statusword) for r in raw),
            statuswords=tuple(r.statusword for r in raw))

    def _exchange(self, cws, torques, timeout_s=None) -> Optional[list[DriveFeedback]]:
        self.last_controlwords, self.last_torques = tuple(cws), tuple(torques)
        return self.master.exchange(cws, torques, timeout_s)

    def start(self, max_cycles: int = 20) -> Feedback:
        """:meth:`configure`, then :meth:`enable`; returns sample 0."""
        self.configure()
        return self.enable(max_cycles)

    def configure(self) -> None:
        """Open the bus, check the drives (device type, rated torque) and write their
        configuration and PDO mapping (:meth:`Cia402Master.configure`); drives stay disabled."""
        self.master.configure()

    def enable(self, max_cycles: int = 20) -> Feedback:
        """Walk both drives to *operation enabled* (torque 0 meanwhile); returns the sample.

        The first enable takes the positions as zero and starts the sample count at 0; a later
        one (after :meth:`disable`) keeps the zero and goes on with the next sample (the time
        spent disabled is not counted). A drive found in *fault* gets one fault reset
        (a fault present at power-up is common after an e-stop); a fault that survives it stops
        the start-up."""
        raw = self._exchange((CW_DISABLE_VOLTAGE,) * 2, (0, 0))
        reset_sent = False
        for _ in range(max_cycles):
            if raw is None:
                raise StateMachineError('no TPDO answer from the drives during start-up')
            states = [decode_statusword(r.statusword) for r in raw]
            if all(s is DriveState.OPERATION_ENABLED for s in states):
                if self._zero is None:
                    self._zero = (raw[0].position, raw[1].position)
                    self.k = 0
                else:
                    self.k += 1
                self._states = tuple(states)
                self.feedback = self._decode(raw, self.k)
                self.supervisor.arm()
                return self.feedback
            if any(s is DriveState.FAULT for s in states) and reset_sent:
                raise StateMachineError(f'drive fault persists after a fault reset: {states}')
            cws = []
            for s in states:
                if s is DriveState.FAULT and not reset_sent:
                    cws.append(CW_FAULT_RESET)
                else:
                    cws.append(controlword_towards(s, True))
            reset_sent = reset_sent or CW_FAULT_RESET in cws
            raw = self._exchange(cws, (0, 0))
        raise StateMachineError(f'drives not in operation enabled after {max_cycles} cycles')

    def step(self, feedback_timeout_s: Optional[float] = None) -> Optional[Feedback]:
        """One cycle: decide on sample ``k``, send, SYNC; returns sample ``k + 1`` (or None
        when the TPDOs did not come within ``feedback_timeout_s``, default the bus's)."""
        fb = self.feedback
        z2 = fb.position_m[1] if fb is not None else None
        with self.lock:
            out = self.supervisor.cycle(self.k, z2, fb.fault if fb is not None else False)
        self.last_output = out
        cws = []
        for s in self._states:
            cws.append(controlword_towards(s, out.enable, fault_reset=out.fault_reset))
        torques = [axis.force_to_drive(f) for axis, f in zip(self.config.axes, out.force_N)]
        try:
            raw = self._exchange(cws, torques, feedback_timeout_s)
        except BUS_EXCEPTIONS as exc:
            raw = None
            self._on_bus_error(exc)
        self.k += 1
        if raw is None:
            self.missed_feedback += 1
            self.feedback = None
            return None
        self.feedback = self._decode(raw, self.k)
        self._states = self.feedback.states
        return self.feedback

    # ---- the free-running cycle split in its halves (ros2_control's read -> update -> write) ----
    def write(self) -> None:
        """The write half: decide on sample ``k`` (the feedback :meth:`read` took) and the
        newest command, send the RPDOs and the SYNC of sample ``k + 1`` without waiting for the
        drives' answer (:meth:`Cia402Master.send`)."""
        fb = self.feedback
        z2 = fb.position_m[1] if fb is not None else None
        with self.lock:
            out = self.supervisor.cycle(self.k, z2, fb.fault if fb is not None else False)
        self.last_output = out
        cws = [controlword_towards(s, out.enable, fault_reset=out.fault_reset)
               for s in self._states]
        torques = [axis.force_to_drive(f) for axis, f in zip(self.config.axes, out.force_N)]
        self.last_controlwords, self.last_torques = tuple(cws), tuple(torques)
        try:
            self.master.send(cws, torques)
        except BUS_EXCEPTIONS as exc:
            self._on_bus_error(exc)

    def read(self, timeout_s: float, periods: int = 1) -> Optional[Feedback]:
        """The read half: the TPDOs answering the last :meth:`write`'s SYNC, sample
        ``k + periods`` (None when they did not come within ``timeout_s`` [s]: counted as
        missed feedback). ``periods`` > 1 after missed cycles: the drives ran on their own
        clock meanwhile (the held torque), so the sample is stamped with the time it was
        taken; stamping it ``k + 1`` would put the reference ``periods - 1`` samples behind
        the table (at 0.3 m/s one missed 1 ms period is 300 µm of false following error,
        ~1000 N through the 1 kHz preset's K_p)."""
        try:
            raw = self.master.collect(timeout_s)
        except BUS_EXCEPTIONS as exc:
            raw = None
            self._on_bus_error(exc)
        self.k += max(1, int(periods))
        if raw is None:
            self.missed_feedback += 1
            self.feedback = None
            return None
        self.feedback = self._decode(raw, self.k)
        self._states = self.feedback.states
        return self.feedback

    def _on_bus_error(self, exc: BaseException) -> None:
        """Latch ``BUS_ERROR`` and send torque 0 with quick stop at once (best effort: the bus
        that raised may raise again; the drives' own SYNC/heartbeat watchdogs are the backstop).
        """
        self.bus_errors += 1
        self.last_bus_error = f'{type(exc).__name__}: {exc}'
        self.supervisor.latch(Fault.BUS_ERROR, f'{self.last_bus_error} (cycle {self.k})')
        self.stop(enable=False)

    def stop(self, enable: bool = False) -> bool:
        """One exchange with torque 0 on both drives and, unless ``enable``, the controlword
        that leaves *operation enabled* (quick stop) or holds them disabled. Returns False if
        the bus raised (counted in :attr:`bus_errors`)."""
        cws = [controlword_towards(s, enable) for s in self._states]
        try:
            raw = self._exchange(cws, (0, 0))
        except BUS_EXCEPTIONS as exc:
            self.bus_errors += 1
            self.last_bus_error = f'{type(exc).__name__}: {exc}'
            return False
        if raw is not None:
            self._states = tuple(decode_statusword(r.statusword) for r in raw)
        return True

    def disable(self, max_cycles: int = 10) -> bool:
        """Torque 0 and walk both drives out of *operation enabled* into *switch on
        disabled* (quick stop first); True when both report it."""
        for _ in range(max_cycles):
            if not self.stop(enable=False):
                return False
            if all(s in (DriveState.SWITCH_ON_DISABLED, DriveState.NOT_READY_TO_SWITCH_ON)
                   for s in self._states):
                return True
        return False

    def shutdown(self) -> None:
        """Torque 0, quick stop and disable (best effort), then NMT pre-operational and
        disconnect."""
        if self.master.connected and self._zero is not None:
            self.disable()
        self.master.shutdown()
