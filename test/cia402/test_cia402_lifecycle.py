"""cia402_driver is a managed node (issue 13, item 2): the lifecycle services ``ros2 lifecycle
set`` calls (lifecycle_msgs/ChangeState on /cia402_driver/change_state) move it through
configure (bus open, drives checked, still disabled) -> activate (enabled, cycling) ->
deactivate (torque 0, disabled) -> activate again -> cleanup (bus closed)."""
import pytest

from test_cia402_command_path import relaxed_units  # noqa: F401 - fixture
from test_cia402_driver_node import Harness, next_domain

rclpy = pytest.importorskip('rclpy')

from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402

from hfd_control.cia402.state_machine import DriveState  # noqa: E402


@pytest.fixture
def managed(monkeypatch, relaxed_units):  # noqa: F811 - the imported fixture
    from rclpy.context import Context
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=next_domain())
    h = Harness(ctx, autostart=False, lockstep=False, units_file=relaxed_units)
    h.change = h.node.create_client(ChangeState, '/cia402_driver/change_state')
    h.get = h.node.create_client(GetState, '/cia402_driver/get_state')
    try:
        yield h
    finally:
        h.close()
        rclpy.try_shutdown(context=ctx)


def transition(h, tid):
    assert h.change.wait_for_service(timeout_sec=5.0)
    req = ChangeState.Request()
    req.transition.id = tid
    fut = h.change.call_async(req)
    h.spin_until(fut.done)
    return fut.result().success


def state(h):
    fut = h.get.call_async(GetState.Request())
    h.spin_until(fut.done)
    return fut.result().current_state.label


def drive_states(h):
    return [d.machine.state for d in h.sim.drives]


def test_lifecycle_transitions_drive_the_drives(managed):
    h = managed
    h.spin_until(lambda: h.get.service_is_ready())
    assert state(h) == 'unconfigured'
    assert not h.driver.driver.master.connected
    assert transition(h, Transition.TRANSITION_CONFIGURE)
    assert state(h) == 'inactive'
    assert h.driver.driver.master.connected            # bus open, drives checked
    assert all(s is not DriveState.OPERATION_ENABLED for s in drive_states(h))
    assert h.samples == []                              # nothing published while inactive
    assert transition(h, Transition.TRANSITION_ACTIVATE)
    assert state(h) == 'active'
    h.spin_samples(50)
    assert drive_states(h) == [DriveState.OPERATION_ENABLED] * 2
    assert h.applied != (0, 0)
    assert transition(h, Transition.TRANSITION_DEACTIVATE)
    assert state(h) == 'inactive'
    assert h.applied == (0, 0)                          # torque 0 ...
    assert drive_states(h) == [DriveState.SWITCH_ON_DISABLED] * 2   # ... and disabled
    for _ in range(20):                                 # samples the cycle thread published
        h.executor.spin_once(timeout_sec=0.005)         # before it stopped are delivered
    n = len(h.samples)
    for _ in range(20):
        h.executor.spin_once(timeout_sec=0.005)
    assert len(h.samples) == n                          # the cycle stopped
    assert transition(h, Transition.TRANSITION_ACTIVATE)
    h.spin_samples(20)
    assert h.applied != (0, 0)
    k = [(s.header.stamp.sec * 10**9 + s.header.stamp.nanosec) // h.driver.dt_ns
         for s in h.samples]
    assert k == sorted(k) and len(set(k)) == len(k)     # the sample count goes on, no repeat
    assert transition(h, Transition.TRANSITION_DEACTIVATE)
    assert transition(h, Transition.TRANSITION_CLEANUP)
    assert state(h) == 'unconfigured'
    assert not h.driver.driver.master.connected
    assert transition(h, Transition.TRANSITION_CONFIGURE)      # the bus opens again
    assert transition(h, Transition.TRANSITION_ACTIVATE)
    h.spin_samples(20)
    assert h.applied != (0, 0)


def test_configure_fails_with_the_reason_on_a_wrong_drive(managed):
    """A drive whose rated torque 0x6076 differs from the units file: configure fails (the
    node stays unconfigured, the bus is closed again) with the reason."""
    h = managed
    axis = h.driver.config.axes[0]
    from hfd_control.cia402 import od
    h.sim.drives[0].node.sdo[od.MOTOR_RATED_TORQUE].raw = axis.rated_drive_units + 1
    assert not transition(h, Transition.TRANSITION_CONFIGURE)
    assert state(h) == 'unconfigured'
    assert 'motor rated torque 0x6076' in h.driver.transitions.error
    assert not h.driver.driver.master.connected
