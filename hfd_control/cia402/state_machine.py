"""CiA 402 device control: statusword decoding, controlword commands, the drive state machine.

Reference: CiA 402-2 / IEC 61800-7-201 §6.2 (state machine, Figure "Finite state automaton"),
controlword 0x6040 and statusword 0x6041 bit assignments. Two users:

* the master (:func:`controlword_towards`) decides, each cycle, which controlword moves a drive
  one transition closer to the wanted state;
* the simulated drive (:class:`DriveStateMachine`) implements the slave side.
"""
from __future__ import annotations

import enum


class DriveState(enum.Enum):
    """The eight states of the CiA 402 power drive system automaton."""

    NOT_READY_TO_SWITCH_ON = 'not ready to switch on'
    SWITCH_ON_DISABLED = 'switch on disabled'
    READY_TO_SWITCH_ON = 'ready to switch on'
    SWITCHED_ON = 'switched on'
    OPERATION_ENABLED = 'operation enabled'
    QUICK_STOP_ACTIVE = 'quick stop active'
    FAULT_REACTION_ACTIVE = 'fault reaction active'
    FAULT = 'fault'


# Statusword bits (0x6041)
SW_READY_TO_SWITCH_ON = 1 << 0
SW_SWITCHED_ON = 1 << 1
SW_OPERATION_ENABLED = 1 << 2
SW_FAULT = 1 << 3
SW_VOLTAGE_ENABLED = 1 << 4
SW_QUICK_STOP = 1 << 5            # active low: 0 = quick stop in progress
SW_SWITCH_ON_DISABLED = 1 << 6
SW_WARNING = 1 << 7
SW_REMOTE = 1 << 9
SW_TARGET_REACHED = 1 << 10
SW_INTERNAL_LIMIT = 1 << 11

# (mask, value) pairs of CiA 402 Table "State coding" (x = don't care)
_STATE_CODING = (
    (0x4F, 0x00, DriveState.NOT_READY_TO_SWITCH_ON),
    (0x4F, 0x40, DriveState.SWITCH_ON_DISABLED),
    (0x6F, 0x21, DriveState.READY_TO_SWITCH_ON),
    (0x6F, 0x23, DriveState.SWITCHED_ON),
    (0x6F, 0x27, DriveState.OPERATION_ENABLED),
    (0x6F, 0x07, DriveState.QUICK_STOP_ACTIVE),
    (0x4F, 0x0F, DriveState.FAULT_REACTION_ACTIVE),
    (0x4F, 0x08, DriveState.FAULT),
)

# Statusword values the simulated drive reports per state (voltage enabled, remote set)
_STATE_STATUSWORD = {
    DriveState.NOT_READY_TO_SWITCH_ON: 0x0000,
    DriveState.SWITCH_ON_DISABLED: 0x0040,
    DriveState.READY_TO_SWITCH_ON: 0x0021 | SW_VOLTAGE_ENABLED,
    DriveState.SWITCHED_ON: 0x0023 | SW_VOLTAGE_ENABLED,
    DriveState.OPERATION_ENABLED: 0x0027 | SW_VOLTAGE_ENABLED,
    DriveState.QUICK_STOP_ACTIVE: 0x0007 | SW_VOLTAGE_ENABLED,
    DriveState.FAULT_REACTION_ACTIVE: 0x000F,
    DriveState.FAULT: 0x0008,
}

# Controlword commands (0x6040, CiA 402 Table "Command coding")
CW_DISABLE_VOLTAGE = 0x0000       # transitions 7, 9, 10, 12
CW_QUICK_STOP = 0x0002            # transitions 7, 10, 11
CW_SHUTDOWN = 0x0006              # transitions 2, 6, 8
CW_SWITCH_ON = 0x0007             # transition 3 (also "disable operation", transition 5)
CW_ENABLE_OPERATION = 0x000F      # transitions 4, 16 (3 + 4 from ready to switch on)
CW_FAULT_RESET = 0x0080           # transition 15, on the rising edge of bit 7


def decode_statusword(statusword: int) -> DriveState:
    """The drive state coded in ``statusword`` (0x6041)."""
    for mask, value, state in _STATE_CODING:
        if statusword & mask == value:
            return state
    # 0x6F-coded states with bit 5 in an undefined combination: treat as not ready
    return DriveState.NOT_READY_TO_SWITCH_ON


def statusword_of(state: DriveState) -> int:
    """The statusword a drive in ``state`` reports (remote bit set)."""
    return _STATE_STATUSWORD[state] | SW_REMOTE


def is_fault(statusword: int) -> bool:
    """True when the fault bit (bit 3) of the statusword is set."""
    return bool(statusword & SW_FAULT)


class StopKind(enum.Enum):
    """How the master takes a drive out of *Operation enabled*."""

    QUICK_STOP = 'quick stop'          # controlword 0x0002: the drive's quick-stop reaction
    DISABLE_VOLTAGE = 'disable voltage'  # controlword 0x0000: power stage off at once


def controlword_towards(state: DriveState, enable: bool, stop: StopKind = StopKind.QUICK_STOP,
                        fault_reset: bool = False) -> int:
    """The controlword that moves a drive in ``state`` one transition towards the wanted state.

    ``enable`` True walks *switch on disabled → ready → switched on → operation enabled*; False
    leaves *operation enabled* by ``stop`` and then holds the drive in *switch on disabled*.
    A drive in *fault* gets ``CW_FAULT_RESET`` only when ``fault_reset`` is True (the caller
    sends 0 first so that bit 7 rises); otherwise it is held with voltage disabled.
    """
    if state in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE):
        return CW_FAULT_RESET if (fault_reset and state is DriveState.FAULT) else \
            CW_DISABLE_VOLTAGE
    if not enable:
        if state is DriveState.OPERATION_ENABLED:
            return CW_QUICK_STOP if stop is StopKind.QUICK_STOP else CW_DISABLE_VOLTAGE
        if state is DriveState.QUICK_STOP_ACTIVE:
            return CW_QUICK_STOP
        return CW_DISABLE_VOLTAGE
    return {
        DriveState.SWITCH_ON_DISABLED: CW_SHUTDOWN,
        DriveState.READY_TO_SWITCH_ON: CW_SWITCH_ON,
        DriveState.SWITCHED_ON: CW_ENABLE_OPERATION,
        DriveState.OPERATION_ENABLED: CW_ENABLE_OPERATION,
        DriveState.QUICK_STOP_ACTIVE: CW_DISABLE_VOLTAGE,   # leave via transition 12
    }.get(state, CW_DISABLE_VOLTAGE)


class DriveStateMachine:
    """Slave side of the CiA 402 automaton (quick stop option code 2: stop, then disabled).

    ``apply(controlword)`` performs at most one commanded transition (two for 0x000F from
    *ready to switch on*, as most drives accept); ``raise_fault()`` enters the fault reaction;
    ``tick()`` finishes automatic transitions (0→1, 12, 14) once per SYNC cycle.
    """

    def __init__(self):
        self.state = DriveState.NOT_READY_TO_SWITCH_ON
        self._last_cw = 0

    @property
    def statusword(self) -> int:
        return statusword_of(self.state)

    @property
    def torque_enabled(self) -> bool:
        """True only in *Operation enabled*: every other state applies zero torque."""
        return self.state is DriveState.OPERATION_ENABLED

    def raise_fault(self) -> None:
        self.state = DriveState.FAULT_REACTION_ACTIVE

    def tick(self) -> None:
        if self.state is DriveState.NOT_READY_TO_SWITCH_ON:
            self.state = DriveState.SWITCH_ON_DISABLED                      # transition 1
        elif self.state is DriveState.FAULT_REACTION_ACTIVE:
            self.state = DriveState.FAULT                                   # transition 14
        elif self.state is DriveState.QUICK_STOP_ACTIVE:
            self.state = DriveState.SWITCH_ON_DISABLED                      # transition 12

    def apply(self, cw: int) -> None:
        rising_reset = bool(cw & CW_FAULT_RESET) and not (self._last_cw & CW_FAULT_RESET)
        self._last_cw = cw
        s = self.state
        if s is DriveState.FAULT:
            if rising_reset:
                self.state = DriveState.SWITCH_ON_DISABLED                  # transition 15
            return
        if s in (DriveState.NOT_READY_TO_SWITCH_ON, DriveState.FAULT_REACTION_ACTIVE):
            return
        if cw & CW_FAULT_RESET:
            return                      # bit 7 set outside FAULT: no transition (command ignored)
        disable_voltage = not (cw & 0x0002)
        quick_stop = (cw & 0x0006) == 0x0002
        shutdown = (cw & 0x0007) == 0x0006
        switch_on = (cw & 0x000F) == 0x0007
        enable_op = (cw & 0x000F) == 0x000F
        if s is DriveState.SWITCH_ON_DISABLED:
            if shutdown:
                self.state = DriveState.READY_TO_SWITCH_ON                  # 2
        elif s is DriveState.READY_TO_SWITCH_ON:
            if disable_voltage or quick_stop:
                self.state = DriveState.SWITCH_ON_DISABLED                  # 7
            elif enable_op:
                self.state = DriveState.OPERATION_ENABLED                   # 3 + 4
            elif switch_on:
                self.state = DriveState.SWITCHED_ON                         # 3
        elif s is DriveState.SWITCHED_ON:
            if disable_voltage or quick_stop:
                self.state = DriveState.SWITCH_ON_DISABLED                  # 10
            elif shutdown:
                self.state = DriveState.READY_TO_SWITCH_ON                  # 6
            elif enable_op:
                self.state = DriveState.OPERATION_ENABLED                   # 4
        elif s is DriveState.OPERATION_ENABLED:
            if disable_voltage:
                self.state = DriveState.SWITCH_ON_DISABLED                  # 9
            elif quick_stop:
                self.state = DriveState.QUICK_STOP_ACTIVE                   # 11
            elif shutdown:
                self.state = DriveState.READY_TO_SWITCH_ON                  # 8
            elif switch_on:
                self.state = DriveState.SWITCHED_ON                         # 5
        elif s is DriveState.QUICK_STOP_ACTIVE:
            if disable_voltage:
                self.state = DriveState.SWITCH_ON_DISABLED                  # 12
