"""The installed executable ``python -m hfd_control.nodes.cia402_driver``, not the harness
(issue 13, item 2): it gives up after ``start_timeout_s`` with the reason and a non-zero exit
code, and on SIGTERM / SIGINT it stops with torque 0 and both drives disabled.

The driver starts no simulated drives (issue 20, item 5): without a graph it needs none (it
never enables); for the signal test the drives run in their own process
(``python -m hfd_control.cia402.sim_drives`` over ``hfd_udp``, free-running as drives run) and
report their states at exit. The test process plays the controller over DDS on a private
domain.
"""
import os
import signal
import subprocess
import sys
import time

import pytest

from cia402_rig import unique_channel

SCENARIO = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'scenarios',
                        'cia402_1khz.yaml')
START_TIMEOUT_S = 3.0
#: the must-show bound: exit within start_timeout_s + 5 s (imports and rclpy init included)
EXIT_BOUND_S = START_TIMEOUT_S + 5.0


def driver_cmd(*params, port=None):
    """The executable on python-can's virtual bus (no drives), or on the drives' process at
    ``port`` (hfd_udp)."""
    bus = ['-p', 'interface:=virtual', '-p', f'channel:={unique_channel("exe")}'] \
        if port is None else ['-p', 'interface:=hfd_udp', '-p', f"channel:='{port}'"]
    cmd = [sys.executable, '-m', 'hfd_control.nodes.cia402_driver', '--ros-args', *bus,
           '-p', 'allocator:=none',
           '-p', f'scenario_file:={SCENARIO}', '-p', f'start_timeout_s:={START_TIMEOUT_S}']
    for p in params:
        cmd += ['-p', p]
    return cmd


def test_without_a_graph_exits_nonzero_within_start_timeout(ros):
    t0 = time.monotonic()
    proc = subprocess.Popen(driver_cmd(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    try:
        out, _ = proc.communicate(timeout=EXIT_BOUND_S + 10.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    wall = time.monotonic() - t0
    print(f'driver without a graph: rc {proc.returncode} after {wall:.2f} s '
          f'(bound {EXIT_BOUND_S} s)')
    assert proc.returncode == 1, out
    assert wall < EXIT_BOUND_S, (wall, out)
    assert f'the graph was not complete after {START_TIMEOUT_S} s; missing:' in out
    assert 'a publisher of /hfd/force_cmd' in out
    assert 'Traceback' not in out and 'Exception' not in out and 'Error occurred' not in out


class FakeController:
    """Answers each joint state with (20 N, 10 N), as node ``saturation`` (the expected
    writer)."""

    def __init__(self, ctx):
        from rclpy.node import Node
        from sensor_msgs.msg import JointState

        from hfd_control.nodes import messages as m
        self.m = m
        self.node = Node('saturation', context=ctx)
        self.pub = self.node.create_publisher(JointState, m.TOPIC_FORCE_CMD, m.SAMPLED_QOS)
        self.samples = []
        self.node.create_subscription(JointState, m.TOPIC_JOINT_STATES, self._on_js,
                                      m.SAMPLED_QOS, raw=True)
        from rosgraph_msgs.msg import Clock
        self.node.create_subscription(Clock, m.TOPIC_CLOCK, lambda data: None, m.SAMPLED_QOS,
                                      raw=True)

    def _on_js(self, data):
        reason, t_ns, z = self.m.JOINT_STATES.decode(data)
        self.samples.append(z)
        self.pub.publish(self.m.FORCE.encode(t_ns, 20.0, 10.0))


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_with_torque_zero(ros, sig):
    from rclpy.executors import SingleThreadedExecutor

    from hfd_control.cia402.sim_drives import SimDrivesProcess
    from hfd_control.cia402.udp_bus import free_segment
    from ros_support import spin_until
    port = free_segment(47800 + 40 * int(os.environ.get('HFD_TEST_DOMAIN_SLOT', '0') or 0))
    drives = SimDrivesProcess(port, 1000.0, run_s=60.0)
    ctl = FakeController(ros.context)
    ex = SingleThreadedExecutor(context=ros.context)
    ex.add_node(ctl.node)
    # lock-step: the driver waits for each command, so a busy test machine cannot trip its
    # 5-cycle watchdog before the signal (free-running at 1 kHz it did)
    proc = subprocess.Popen(driver_cmd('wait_for_graph:=own', 'settle_s:=0.2',
                                       'start_timeout_s:=30.0', port=port),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert spin_until(ex, lambda: len(ctl.samples) >= 200, 40.0), 'driver never ran'
        moved = ctl.samples[-1][1]                  # z2 [m]: the commanded force moved it
        proc.send_signal(sig)
        t0 = time.monotonic()
        out, _ = proc.communicate(timeout=10.0)
        wall = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ex.shutdown()
        ctl.node.destroy_node()
        summary = drives.stop()
    print(f'{sig.name}: exit {proc.returncode} {wall:.2f} s after the signal; {out.strip()}; '
          f'drives: {summary.get("drives", summary)}')
    assert moved > 0.0
    assert proc.returncode == 0, out
    assert wall < 5.0
    assert 'stopped by a signal (SIGINT/SIGTERM): target torque 0 0 per mille' in out, out
    # the drives as they report themselves at exit: disabled by the driver, torque 0
    assert {name: (d['state'], d['torque_per_mille'])
            for name, d in summary['drives'].items()} == {
        'screw_drive': ('switch on disabled', 0), 'linear_motor': ('switch on disabled', 0)}, \
        summary
    assert 'Traceback' not in out and 'Exception' not in out and 'Error occurred' not in out
