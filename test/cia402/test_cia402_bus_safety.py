"""Each safety path through the bus: inject the fault, torque at zero within the stated cycles
(table in hfd_control/cia402/safety.py), fault latched, no motion after new commands until
reset, and motion again after the reset.

"Applied torque" is what the simulated drives apply over the next sample (set at the SYNC of
that cycle from the RPDO the driver sent). A drive leaves *operation enabled* on a fault, so a
command cannot move the machine even if a torque value were sent.
"""
import math

import pytest

from cia402_rig import Rig
from hfd_control.cia402.safety import Fault
from hfd_control.cia402.state_machine import DriveState

WATCHDOG = 4
U = (20.0, 10.0)          # [N] a command that moves the table


@pytest.fixture
def rig():
    r = Rig('safety', watchdog_cycles=WATCHDOG, following_error_m=50e-6)
    yield r
    r.close()


def moving(rig, n=5):
    """Drive with U for n cycles; the drives apply non-zero torque."""
    out = rig.steps(n, u=U, y_d=rig.driver.feedback.position_m[1])
    assert all(a != (0, 0) for _, a in out[1:])
    return out


def assert_no_motion_until_reset(rig, fault):
    assert fault in rig.sup.faults
    out = rig.steps(15, u=U)                           # new commands while latched
    assert all(a == (0, 0) for _, a in out), [a for _, a in out]
    fb = out[-1][0]
    assert fb.states[1] is not DriveState.OPERATION_ENABLED
    assert rig.sup.faulted                             # a new command never clears it
    assert all(f.force_N == (0.0, 0.0) for f, _ in out[2:])   # torque actual 0x6077 too
    ok, _ = rig.sup.request_reset()
    assert ok
    # reset pulse + 3 enable transitions (+1 for a drive in FAULT) bring torque back
    back = rig.steps(6, u=U, y_d=rig.driver.feedback.position_m[1])
    assert back[-1][1] != (0, 0) and not rig.sup.faulted
    assert back[-1][0].states == (DriveState.OPERATION_ENABLED,) * 2


def test_commands_stop(rig):
    moving(rig)
    held = rig.steps(WATCHDOG)                         # no command: last one held N cycles
    assert all(a != (0, 0) for _, a in held)
    (fb, applied), = rig.steps(1)                      # cycle N + 1
    assert applied == (0, 0)
    assert_no_motion_until_reset(rig, Fault.WATCHDOG)


def test_nan_command(rig):
    moving(rig)
    rig.sup.submit_command(math.nan, 5.0)
    (_, applied), = rig.steps(1)                       # the next cycle
    assert applied == (0, 0)
    assert_no_motion_until_reset(rig, Fault.NON_FINITE)


def test_following_error_excursion(rig):
    moving(rig)
    z2 = rig.driver.feedback.position_m[1]
    (_, applied), = rig.steps(1, u=U, y_d=z2 + 60e-6)   # 60 µm > 50 µm: same cycle
    assert applied == (0, 0)
    rig.sup.submit_reference(rig.driver.feedback.position_m[1])
    assert_no_motion_until_reset(rig, Fault.FOLLOWING_ERROR)


def test_drive_fault_bit(rig):
    moving(rig)
    rig.sim.inject_fault('screw_drive')
    (fb, applied), = rig.steps(1, u=U)                 # the faulted drive stops at once
    assert applied[0] == 0 and fb.fault       # statusword bit 3 set in this TPDO
    (_, applied), = rig.steps(1, u=U)                  # the other one in the next cycle
    assert applied == (0, 0)
    assert rig.sim.drives[0].error_code == 0x2310
    assert_no_motion_until_reset(rig, Fault.DRIVE_FAULT)


def test_estop(rig):
    moving(rig)
    rig.sup.estop('test')
    (_, applied), = rig.steps(1, u=U)
    assert applied == (0, 0)
    assert_no_motion_until_reset(rig, Fault.ESTOP)
