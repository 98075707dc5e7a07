"""The cia402_driver node without launch: private Context, unique domain, bounded spins.

A stand-in controller answers each /hfd/joint_states sample k with /hfd/force_cmd stamped k
(lock-step), so the node runs its SYNC cycle against simulated drives that the harness
starts beside it on a virtual bus (the driver starts none).
Each test injects one fault through the ROS interface (service, topic, bad command, silence)
and checks: applied torque zero, fault on /hfd/diagnostics (ERROR), no torque after new
commands, torque back after /hfd/reset.
"""
import math
import os
import time

import pytest

from cia402_rig import unique_channel

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hfd_control.nodes import messages as m  # noqa: E402

SCENARIO = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'scenarios',
                        'cia402_1khz.yaml')
U = (20.0, 10.0)


def next_domain() -> int:
    from ros_support import next_domain as _next
    return _next('cia402')


class Harness:
    """Driver node + stand-in controller on one executor."""

    def __init__(self, ctx, **params):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter

        from hfd_control.cia402.virtual_drives import start_virtual_drives
        from hfd_control.core.scenario import load_scenario
        from hfd_control.core.simulation import build_loop
        from hfd_control.nodes.cia402_driver import Cia402DriverNode
        loop = build_loop(load_scenario(SCENARIO, allocator='none', duration_s=2.0))
        values = dict(interface='virtual', channel=unique_channel('node'),
                      settle_s=0.0, step_timeout_s=0.02, diagnostics_period_s=0.05,
                      wait_for_graph='own', command_writer='fake_controller',
                      reset_operators='fake_controller',
                      # free-running on the executor's timer: these tests check the safety
                      # logic; the cycle thread's timing is tested with the real executable
                      # and drive process (test_cia402_watchdog.py)
                      cycle='timer')
        values.update(params)
        # the simulated drives beside the driver on its virtual bus (the driver starts none)
        self.sim = start_virtual_drives(loop, values['channel'], values.get('units_file'))
        try:
            self.driver = Cia402DriverNode(loop=loop, context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in values.items()])
        except Exception:
            self.sim.stop()
            raise
        self.node = Node('fake_controller', context=ctx)
        self.command = U            # None = silent, else (u1, u2)
        self.samples = []
        self.status = None
        self.node.create_subscription(JointState, m.TOPIC_JOINT_STATES, self._on_js,
                                      m.SAMPLED_QOS)
        self.node.create_subscription(Clock, m.TOPIC_CLOCK, lambda msg: None, m.SAMPLED_QOS)
        self.node.create_subscription(DiagnosticArray, m.TOPIC_DIAGNOSTICS, self._on_diag,
                                      m.DIAGNOSTICS_QOS)
        self.pub = self.node.create_publisher(JointState, m.TOPIC_FORCE_CMD, m.SAMPLED_QOS)
        self.estop_pub = self.node.create_publisher(Bool, '/hfd/estop', 10)
        self.estop = self.node.create_client(Trigger, '/hfd/estop')
        self.reset = self.node.create_client(Trigger, '/hfd/reset')
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.driver)
        self.executor.add_node(self.node)

    def _on_js(self, msg):
        self.samples.append(msg)
        if self.command is None:
            return
        out = JointState()
        out.header.stamp = msg.header.stamp
        out.name = list(m.FORCE_NAMES)
        out.effort = [float(self.command[0]), float(self.command[1])]
        self.pub.publish(out)

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name == 'hfd/cia402_driver':
                self.status = st

    def spin_until(self, done, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while not done():
            assert time.monotonic() < deadline, 'timed out'
            self.executor.spin_once(timeout_sec=0.01)

    def spin_samples(self, n):
        """n more joint states received *and* n more SYNCs on the drives: free-running, the
        cycle thread may have published samples that the executor delivers only later, so
        samples alone do not prove that n cycles ran since the call."""
        target = len(self.samples) + n
        sim = self.sim
        syncs = sim.sync_count + n
        self.spin_until(lambda: len(self.samples) >= target and sim.sync_count >= syncs)

    def call(self, client):
        assert client.wait_for_service(timeout_sec=5.0)
        fut = client.call_async(Trigger.Request())
        self.spin_until(fut.done)
        return fut.result()

    @property
    def applied(self):
        return tuple(d.torque_per_mille for d in self.sim.drives)

    def close(self):
        self.executor.shutdown()
        self.driver.destroy_node()          # disables the drives over the bus: stop them after
        self.sim.stop()
        self.node.destroy_node()


@pytest.fixture
def harness(monkeypatch):
    from rclpy.context import Context
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=next_domain())
    h = Harness(ctx)
    try:
        h.spin_samples(20)                              # running, torque applied
        assert h.applied != (0, 0)
        yield h
    finally:
        h.close()
        rclpy.try_shutdown(context=ctx)


def check_latched_then_reset(h, fault_name):
    h.spin_until(lambda: h.status is not None and h.status.level == DiagnosticStatus.ERROR
                 and fault_name in h.status.message)
    h.command = U                                       # new commands do not move it
    h.spin_samples(10)
    assert h.applied == (0, 0) and h.driver.supervisor.faulted
    res = h.call(h.reset)
    assert res.success, res.message
    h.spin_samples(8)
    assert h.applied != (0, 0) and not h.driver.supervisor.faulted


def test_joint_states_carry_sample_time_and_positions(harness):
    h = harness
    ks = [(s.header.stamp.sec * 10**9 + s.header.stamp.nanosec) // h.driver.dt_ns
          for s in h.samples]
    assert ks == list(range(len(ks)))                    # lock-step: every sample once
    assert list(h.samples[-1].name) == m.JOINT_NAMES
    assert h.samples[-1].position[1] > 0.0              # +u moved the table along +z


def test_estop_service(harness):
    h = harness
    assert h.call(h.estop).success
    h.spin_samples(2)                                   # zero after 1 cycle
    assert h.applied == (0, 0)
    check_latched_then_reset(h, 'ESTOP')


def test_estop_topic_blocks_reset_while_pressed(harness):
    h = harness
    h.estop_pub.publish(Bool(data=True))
    h.spin_until(lambda: h.driver.supervisor.faulted)
    h.spin_samples(2)
    assert h.applied == (0, 0)
    res = h.call(h.reset)
    assert not res.success and 'still asserted' in res.message
    h.estop_pub.publish(Bool(data=False))
    h.spin_until(lambda: not h.driver.supervisor._estop_input)
    check_latched_then_reset(h, 'ESTOP')


def test_nan_command(harness):
    h = harness
    h.command = (math.nan, 1.0)
    h.spin_until(lambda: h.driver.supervisor.faulted)
    h.spin_samples(1)
    assert h.applied == (0, 0)
    assert h.driver.counters.rejected[(m.TOPIC_FORCE_CMD, 'non_finite')] >= 1
    check_latched_then_reset(h, 'NON_FINITE')


def test_commands_stop(harness):
    h = harness
    h.command = None                                    # controller silent
    wd = h.driver.config.safety.watchdog_cycles
    h.spin_samples(wd)                                  # held for N cycles (step timeouts)
    assert not h.driver.supervisor.faulted
    h.spin_samples(2)                                   # cycle N + 1 latches
    assert h.applied == (0, 0)
    check_latched_then_reset(h, 'WATCHDOG')


def test_hardware_mode_free_running_then_commands_stop(monkeypatch):
    """lockstep false: the SYNC cycle runs on a steady timer at the scenario rate, applying the
    newest command; a silent controller trips the watchdog without any lock-step timeout."""
    from rclpy.context import Context
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=next_domain())
    h = Harness(ctx, lockstep=False)
    try:
        h.spin_samples(60)
        assert h.applied != (0, 0)
        assert h.driver.counters.accepted[m.TOPIC_FORCE_CMD] > 30
        h.command = None
        t0 = time.monotonic()
        h.spin_until(lambda: h.driver.supervisor.faulted, timeout_s=5.0)
        assert 'WATCHDOG' in [f.name for f in h.driver.supervisor.faults]
        assert time.monotonic() - t0 < 2.0
        h.spin_samples(2)
        assert h.applied == (0, 0)
    finally:
        h.close()
        rclpy.try_shutdown(context=ctx)
