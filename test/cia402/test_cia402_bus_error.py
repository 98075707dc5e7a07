"""A bus exception inside a cycle is a latched BUS_ERROR with torque 0 and quick stop (issue 13).

The exchange of one cycle raises ``can.CanOperationError`` (what python-can raises when, e.g.,
the SocketCAN send buffer is full); the driver must not let it escape, must send torque 0 with
the quick-stop controlword in the same call, and must keep torque 0 until a reset.
"""
import pytest

import cia402_rig
from cia402_rig import Rig
from hfd_control.cia402.safety import Fault
from hfd_control.cia402.state_machine import CW_QUICK_STOP, DriveState
from test_cia402_bus_safety import assert_no_motion_until_reset, moving


@pytest.fixture
def rig():
    r = Rig('buserr')
    yield r
    r.close()


def fail_next_exchange(rig, times=1):
    cia402_rig.fail_next_exchange(rig.driver.master, times)


def test_bus_exception_latches_bus_error_torque_zero_same_call(rig):
    moving(rig)
    assert rig.applied != (0, 0)
    fail_next_exchange(rig)
    fb = rig.driver.step()                   # must not raise
    assert fb is None
    assert Fault.BUS_ERROR in rig.sup.faults
    assert 'CanOperationError' in rig.sup.faults[Fault.BUS_ERROR]
    # the same call sent torque 0 with quick stop (controlword 0x0002) to both drives
    assert rig.driver.last_torques == (0, 0)
    assert rig.driver.last_controlwords == (CW_QUICK_STOP, CW_QUICK_STOP)
    assert rig.applied == (0, 0)
    assert rig.driver.bus_errors == 1
    assert_no_motion_until_reset(rig, Fault.BUS_ERROR)


def test_bus_dead_for_good_stays_latched(rig):
    """Every exchange raises (adapter unplugged): each cycle is counted, nothing escapes, the
    fault stays latched (the drives' own SYNC-loss reaction is the backstop,
    docs/cia402_drives.md)."""
    moving(rig)
    fail_next_exchange(rig, times=50)
    for _ in range(10):
        assert rig.driver.step() is None
    assert rig.sup.faulted and Fault.BUS_ERROR in rig.sup.faults
    assert rig.driver.bus_errors == 20       # 10 cycles, each: the cycle and its stop exchange


def test_disable_walks_both_drives_to_switch_on_disabled(rig):
    moving(rig)
    assert rig.driver.disable()
    assert rig.applied == (0, 0)
    assert all(d.machine.state in (DriveState.SWITCH_ON_DISABLED,) for d in rig.sim.drives), \
        [d.machine.state for d in rig.sim.drives]
