"""Safety supervisor without bus or ROS: each fault path, latching, reset semantics.

The cycle counts asserted here are the "zero after" column of the table in
hfd_control/cia402/safety.py.
"""
import math

import pytest

from hfd_control.cia402.safety import RESET_GRACE_CYCLES, Fault, SafetySupervisor
from hfd_control.cia402.units import SafetyConfig

LIMITS = (444.0, 400.0)
WATCHDOG = 5


@pytest.fixture
def sup():
    s = SafetySupervisor(SafetyConfig(watchdog_cycles=WATCHDOG, following_error_m=200e-6,
                                      reject_factor=1.5, max_missed_tpdo=3), LIMITS)
    s.arm()                                           # the driver arms it at enable
    return s


def run(sup, k0, n, u=None, z2=0.0, fault=False):
    """``n`` cycles from ``k0``; ``u`` offered before each cycle when given. Returns outputs."""
    out = []
    for k in range(k0, k0 + n):
        if u is not None:
            sup.submit_command(*u)
        out.append(sup.cycle(k, z2, fault))
    return out


def assert_latched_and_no_motion_until_reset(sup, k0, fault):
    assert fault in sup.faults and sup.faulted
    outs = run(sup, k0, 20, u=(10.0, 20.0))                  # new commands: still nothing
    assert all(o.force_N == (0.0, 0.0) and not o.enable for o in outs)
    assert sup.counters['commands_dropped_faulted'] == 20
    ok, _ = sup.request_reset()
    assert ok
    first = sup.cycle(k0 + 20, 0.0, False)
    assert first.fault_reset and first.enable and first.force_N == (0.0, 0.0)  # no old command
    again = run(sup, k0 + 21, 1, u=(10.0, 20.0))[0]
    assert again.force_N == (10.0, 20.0) and not sup.faulted


def test_watchdog_trips_when_no_command_ever_comes(sup):
    outs = run(sup, 0, WATCHDOG)
    assert all(o.force_N == (0.0, 0.0) and o.enable for o in outs) and not sup.faulted
    assert not sup.cycle(WATCHDOG, 0.0, False).enable      # cycle N + 1 after arming
    assert Fault.WATCHDOG in sup.faults


def test_commands_pass_and_are_held_between_arrivals(sup):
    assert sup.cycle(0, 0.0, False).force_N == (0.0, 0.0)          # no command yet: zero
    assert run(sup, 1, 1, u=(10.0, -20.0))[0].force_N == (10.0, -20.0)
    assert sup.cycle(2, 0.0, False).force_N == (10.0, -20.0)        # newest command held
    assert sup.state == 'running'


def test_watchdog_zero_after_n_plus_one_cycles(sup):
    run(sup, 0, 3, u=(10.0, 20.0))
    held = run(sup, 3, WATCHDOG)                       # cycles 1..N after the last command
    assert all(o.force_N == (10.0, 20.0) for o in held) and not sup.faulted
    out = sup.cycle(3 + WATCHDOG, 0.0, False)          # cycle N + 1: zero, latched
    assert out.force_N == (0.0, 0.0) and not out.enable
    assert_latched_and_no_motion_until_reset(sup, 4 + WATCHDOG, Fault.WATCHDOG)


@pytest.mark.parametrize('bad', [(math.nan, 1.0), (1.0, math.inf), (-math.inf, 0.0)])
def test_non_finite_command_zero_next_cycle(sup, bad):
    run(sup, 0, 3, u=(10.0, 20.0))
    reason = sup.submit_command(*bad)
    assert 'non-finite' in reason
    assert sup.cycle(3, 0.0, False).force_N == (0.0, 0.0)
    assert_latched_and_no_motion_until_reset(sup, 4, Fault.NON_FINITE)


def test_out_of_range_rejected_and_latched(sup):
    run(sup, 0, 3, u=(10.0, 20.0))
    reason = sup.submit_command(0.0, 1.5 * 400.0 + 1.0)       # above reject_factor x limit
    assert 'reject bound 600.0 N' in reason
    assert sup.cycle(3, 0.0, False).force_N == (0.0, 0.0)
    assert_latched_and_no_motion_until_reset(sup, 4, Fault.OUT_OF_RANGE)


def test_force_limits_clamp_every_sample(sup):
    out = run(sup, 0, 1, u=(500.0, -450.0))[0]          # above limits, below reject bound
    assert out.force_N == (444.0, -400.0) and not sup.faulted
    assert sup.counters['commands_clamped'] == 1


def test_following_error_zero_in_the_same_cycle(sup):
    run(sup, 0, 3, u=(10.0, 20.0))
    sup.submit_reference(1.0e-3)
    sup.submit_command(10.0, 20.0)
    out = sup.cycle(3, 1.0e-3 - 201e-6, False)            # |y_d - z2| = 201 µm > 200 µm
    assert out.force_N == (0.0, 0.0) and not out.enable
    assert 'FOLLOWING_ERROR' in [f.name for f in sup.faults]
    sup.submit_reference(0.0)                             # reference back near z2 for reset
    assert_latched_and_no_motion_until_reset(sup, 4, Fault.FOLLOWING_ERROR)


def test_following_error_below_limit_passes(sup):
    sup.submit_reference(199e-6)
    assert run(sup, 0, 1, u=(1.0, 2.0))[0].force_N == (1.0, 2.0)


def test_drive_fault_bit_zero_in_the_same_cycle(sup):
    run(sup, 0, 3, u=(10.0, 20.0))
    sup.submit_command(10.0, 20.0)
    out = sup.cycle(3, 0.0, True)
    assert out.force_N == (0.0, 0.0)
    assert_latched_and_no_motion_until_reset(sup, 4, Fault.DRIVE_FAULT)


def test_drive_fault_bit_ignored_only_during_reset_grace(sup):
    sup.submit_command(1.0, 1.0)
    sup.cycle(0, 0.0, True)
    sup.request_reset()
    for k in range(1, 2 + RESET_GRACE_CYCLES):
        sup.cycle(k, 0.0, True)
        assert not sup.faulted, k               # the drive still reports the old fault
    sup.cycle(2 + RESET_GRACE_CYCLES, 0.0, True)
    assert Fault.DRIVE_FAULT in sup.faults      # a fault that survives the reset latches again


def test_estop_input_zero_next_cycle_and_reset_refused_while_held(sup):
    run(sup, 0, 3, u=(10.0, 20.0))
    sup.set_estop_input(True)
    assert sup.cycle(3, 0.0, False).force_N == (0.0, 0.0)
    ok, reason = sup.request_reset()
    assert not ok and 'still asserted' in reason
    sup.set_estop_input(False)                   # releasing does not clear the fault
    assert sup.faulted
    assert_latched_and_no_motion_until_reset(sup, 4, Fault.ESTOP)


def test_feedback_lost_after_max_missed(sup):
    run(sup, 0, 2, u=(10.0, 20.0))
    for k in (2, 3):
        assert sup.cycle(k, None, False).force_N == (10.0, 20.0)
    assert sup.cycle(4, None, False).force_N == (0.0, 0.0)     # third missed TPDO set
    assert Fault.FEEDBACK_LOST in sup.faults


def test_first_fault_reason_kept(sup):
    sup.estop('service')
    sup.submit_command(math.nan, 0.0)
    assert 'service' in sup.faults[Fault.ESTOP]
    assert set(sup.faults) == {Fault.ESTOP, Fault.NON_FINITE}


def test_estop_service_is_momentary(sup):
    run(sup, 0, 3, u=(10.0, 20.0))
    sup.estop('service')
    assert sup.cycle(3, 0.0, False).force_N == (0.0, 0.0)
    assert_latched_and_no_motion_until_reset(sup, 4, Fault.ESTOP)
