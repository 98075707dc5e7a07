"""CiA 402 state machine: statusword coding, controlword commands, master and slave sides.

Reference values: CiA 402-2 / IEC 61800-7-201 §6.2, Table "State coding" (statusword bit
patterns) and Table "Command coding" (controlword), transition numbers in the comments.
"""
import pytest

from hfd_control.cia402.state_machine import (CW_DISABLE_VOLTAGE, CW_ENABLE_OPERATION,
                                              CW_FAULT_RESET, CW_QUICK_STOP, CW_SHUTDOWN,
                                              CW_SWITCH_ON, DriveState, DriveStateMachine,
                                              controlword_towards, decode_statusword, is_fault,
                                              statusword_of)

S = DriveState


@pytest.mark.parametrize('word, state', [
    (0x0000, S.NOT_READY_TO_SWITCH_ON), (0x0040, S.SWITCH_ON_DISABLED),
    (0x0021, S.READY_TO_SWITCH_ON), (0x0023, S.SWITCHED_ON), (0x0027, S.OPERATION_ENABLED),
    (0x0007, S.QUICK_STOP_ACTIVE), (0x000F, S.FAULT_REACTION_ACTIVE), (0x0008, S.FAULT),
    # don't-care bits (voltage enabled 4, warning 7, remote 9, target reached 10) ignored
    (0x0237, S.OPERATION_ENABLED), (0x06B1, S.READY_TO_SWITCH_ON), (0x0218, S.FAULT),
])
def test_statusword_coding(word, state):
    assert decode_statusword(word) is state


@pytest.mark.parametrize('state', list(DriveState))
def test_statusword_of_round_trips(state):
    assert decode_statusword(statusword_of(state)) is state
    assert is_fault(statusword_of(state)) == (state in (S.FAULT, S.FAULT_REACTION_ACTIVE))


def test_master_walks_a_drive_to_operation_enabled_in_three_commands():
    drive = DriveStateMachine()
    drive.tick()                                           # transition 1
    sent = []
    for _ in range(3):
        cw = controlword_towards(drive.state, enable=True)
        sent.append(cw)
        drive.apply(cw)
    assert sent == [CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION]     # transitions 2, 3, 4
    assert drive.state is S.OPERATION_ENABLED and drive.torque_enabled


def test_quick_stop_then_switch_on_disabled():
    drive = DriveStateMachine()
    drive.state = S.OPERATION_ENABLED
    cw = controlword_towards(drive.state, enable=False)
    assert cw == CW_QUICK_STOP
    drive.apply(cw)
    assert drive.state is S.QUICK_STOP_ACTIVE and not drive.torque_enabled    # transition 11
    drive.tick()
    assert drive.state is S.SWITCH_ON_DISABLED                                 # transition 12
    assert controlword_towards(drive.state, enable=False) == CW_DISABLE_VOLTAGE


def test_fault_cleared_only_by_rising_edge_of_bit_7():
    drive = DriveStateMachine()
    drive.state = S.OPERATION_ENABLED
    drive.raise_fault()
    assert drive.state is S.FAULT_REACTION_ACTIVE and not drive.torque_enabled   # 13
    drive.tick()
    assert drive.state is S.FAULT                                                 # 14
    for cw in (CW_ENABLE_OPERATION, CW_SHUTDOWN, CW_DISABLE_VOLTAGE):
        drive.apply(cw)
        assert drive.state is S.FAULT             # no command but fault reset leaves FAULT
    assert controlword_towards(S.FAULT, enable=True) == CW_DISABLE_VOLTAGE
    assert controlword_towards(S.FAULT, enable=True, fault_reset=True) == CW_FAULT_RESET
    drive.apply(CW_FAULT_RESET)
    assert drive.state is S.SWITCH_ON_DISABLED                                    # 15


def test_held_fault_reset_bit_is_not_a_second_edge():
    drive = DriveStateMachine()
    drive.state = S.FAULT
    drive.apply(CW_FAULT_RESET)
    assert drive.state is S.SWITCH_ON_DISABLED
    drive.raise_fault()
    drive.tick()
    drive.apply(CW_FAULT_RESET)                   # bit 7 still high: no rising edge
    assert drive.state is S.FAULT


@pytest.mark.parametrize('start, cw, end', [
    (S.OPERATION_ENABLED, CW_DISABLE_VOLTAGE, S.SWITCH_ON_DISABLED),    # 9
    (S.OPERATION_ENABLED, CW_SHUTDOWN, S.READY_TO_SWITCH_ON),           # 8
    (S.OPERATION_ENABLED, CW_SWITCH_ON, S.SWITCHED_ON),                 # 5
    (S.SWITCHED_ON, CW_SHUTDOWN, S.READY_TO_SWITCH_ON),                 # 6
    (S.SWITCHED_ON, CW_QUICK_STOP, S.SWITCH_ON_DISABLED),               # 10
    (S.READY_TO_SWITCH_ON, CW_DISABLE_VOLTAGE, S.SWITCH_ON_DISABLED),   # 7
    (S.READY_TO_SWITCH_ON, CW_ENABLE_OPERATION, S.OPERATION_ENABLED),   # 3 + 4
    (S.SWITCH_ON_DISABLED, CW_ENABLE_OPERATION, S.SWITCH_ON_DISABLED),  # needs shutdown first
])
def test_transitions(start, cw, end):
    drive = DriveStateMachine()
    drive.state = start
    drive.apply(cw)
    assert drive.state is end
