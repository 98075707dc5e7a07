"""The real driver executable against the real drives process (issue 17): master-loss watchdog,
cycle diagnostics on /diagnostics and the cycle-timing policy.

``python -m hfd_control.cia402.sim_drives`` runs the two drives free-running on their own clock
over ``hfd_udp`` (UDP on 127.0.0.1); ``python -m hfd_control.nodes.cia402_driver`` is the
master; this process plays the controller over DDS on a private domain.

Fault drill: SIGKILL the driver while the drives apply a torque. The drives consume the master's
heartbeat (0x1016, ``consumer_heartbeat_ms`` = 25 ms of a 10 ms heartbeat, config/cia402.yaml)
and quick-stop (0x6007 = 3). The last heartbeat left at most one period (10 ms) before the kill,
so each drive reacts in [25 - 10, 25 + 1] ms after it (+1: the drives' 1 ms tick); the issue's
bound is 3 heartbeat periods = 30 ms. Without the watchdog (``master_heartbeat_ms: 0``) a free-
running drive keeps the last torque: the control case shows the hazard the watchdog removes.
"""
import os
import signal
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip('rclpy')

from hfd_control.cia402.sim_drives import SimDrivesProcess  # noqa: E402
from hfd_control.cia402.udp_bus import free_segment  # noqa: E402
from hfd_control.cia402.units import default_config_path, load_config  # noqa: E402

SCENARIO = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'scenarios',
                        'cia402_1khz.yaml')
BUS = load_config().bus
#: the issue's bound: torque 0 within 3 heartbeat periods of the kill
BOUND_MS = 3 * BUS.master_heartbeat_ms
#: earliest reaction: consumer time minus one producer period (the last heartbeat's age) when
#: the master's heartbeat keeps its period; a heartbeat that went out late (its python-can
#: thread stalled on a loaded machine: 13.7 ms kill -> torque 0 seen in a full CI run) moves
#: it earlier, so the rule itself is checked too: torque 0 only once the consumer time has
#: passed since the last heartbeat the drive received (CiA 301 0x1016)
EARLIEST_MS = BUS.consumer_heartbeat_ms - BUS.master_heartbeat_ms
U = (40.0, 10.0)                # [N] the controller's answer: moves the table (eq. 2.9)


def units_file(tmp_path, **bus):
    text = open(default_config_path()).read()
    for key, value in bus.items():
        old = [ln for ln in text.splitlines() if ln.strip().startswith(f'{key}:')][0]
        text = text.replace(old, f'  {key}: {value}')
    path = tmp_path / 'cia402.yaml'
    path.write_text(text)
    return str(path)


class Controller:
    """Answers each joint state k with ``U`` stamped k - ``lag`` samples, as node saturation."""

    def __init__(self, ctx, lag=0):
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from diagnostic_msgs.msg import DiagnosticArray

        from hfd_control.nodes import messages as m
        self.m, self.lag = m, lag
        self.node = Node('saturation', context=ctx)
        self.pub = self.node.create_publisher(JointState, m.TOPIC_FORCE_CMD, m.SAMPLED_QOS)
        self.samples = []
        self.cycle_status = []
        self.driver_status = []
        self.node.create_subscription(JointState, m.TOPIC_JOINT_STATES, self._on_js,
                                      m.SAMPLED_QOS, raw=True)
        self.node.create_subscription(Clock, m.TOPIC_CLOCK, lambda data: None, m.SAMPLED_QOS,
                                      raw=True)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.node.create_subscription(DiagnosticArray, m.TOPIC_DIAGNOSTICS, self._on_hfd_diag,
                                      m.DIAGNOSTICS_QOS)

    def _on_js(self, data):
        reason, t_ns, z = self.m.JOINT_STATES.decode(data)
        self.samples.append(z)
        t_ns -= self.lag * 1_000_000
        if t_ns > 0:
            self.pub.publish(self.m.FORCE.encode(t_ns, *U))

    def _on_diag(self, msg):
        self.cycle_status += [st for st in msg.status if st.name.endswith(': cycle')]

    def _on_hfd_diag(self, msg):
        self.driver_status += [st for st in msg.status if st.name == 'hfd/cia402_driver']


def driver(port, *params):
    cmd = [sys.executable, '-m', 'hfd_control.nodes.cia402_driver', '--ros-args',
           '-p', 'interface:=hfd_udp', '-p', f"channel:='{port}'", '-p', 'allocator:=none',
           '-p', f'scenario_file:={SCENARIO}', '-p', 'wait_for_graph:=own',
           '-p', 'settle_s:=0.2', '-p', 'start_timeout_s:=30.0']
    for p in params:
        cmd += ['-p', p]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.fixture
def rig(ros):
    from rclpy.executors import SingleThreadedExecutor
    port = free_segment(47400 + 40 * int(os.environ.get('HFD_TEST_DOMAIN_SLOT', '0') or 0))
    drives = SimDrivesProcess(port, 1000.0, run_s=60.0)
    procs = []
    ex = SingleThreadedExecutor(context=ros.context)
    nodes = []

    class Rig:
        def controller(self, lag=0):
            ctl = Controller(ros.context, lag)
            ex.add_node(ctl.node)
            nodes.append(ctl.node)
            return ctl

        def driver(self, *params):
            procs.append(driver(port, *params))
            return procs[-1]

        def spin_until(self, done, timeout_s):
            from ros_support import spin_until
            return spin_until(ex, done, timeout_s)

    r = Rig()
    r.drives = drives
    try:
        yield r
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()
            p.stdout.close()
        ex.shutdown()
        for n in nodes:
            n.destroy_node()
        drives.stop()


def kill_mid_move(rig, *params):
    ctl = rig.controller()
    proc = rig.driver(*params)
    assert rig.spin_until(lambda: len(ctl.samples) >= 300, 40.0), 'driver never ran'
    t_kill = time.monotonic()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(0.3)                 # the drives run on: 300 ticks of their own clock
    return t_kill, ctl.samples[-1], rig.drives.stop()


def test_sigkill_of_the_driver_quick_stops_both_drives(rig):
    t_kill, z_last, summary = kill_mid_move(rig)
    events = {ev['drive']: ev for ev in summary['events']}
    assert set(events) == {'screw_drive', 'linear_motor'}, summary
    for name, ev in events.items():
        dt_ms = (ev['t_monotonic'] - t_kill) * 1e3       # CLOCK_MONOTONIC in both processes
        print(f'{name}: kill -> torque 0 in {dt_ms:.1f} ms ({ev["what"]})')
        silent_ms = (ev['t_monotonic'] - ev['last_heartbeat_monotonic']) * 1e3
        heartbeat_age_ms = (t_kill - ev['last_heartbeat_monotonic']) * 1e3
        assert BUS.consumer_heartbeat_ms <= silent_ms, (name, silent_ms)   # never early
        assert dt_ms <= BOUND_MS, (name, dt_ms)
        if heartbeat_age_ms <= BUS.master_heartbeat_ms:   # the last heartbeat kept its period
            assert EARLIEST_MS - 1.0 <= dt_ms, (name, dt_ms, heartbeat_age_ms)
        assert 'quick stop, torque 0' in ev['what']
        assert abs(ev['velocity_m_s']) > 1e-4     # it was moving (|ż| > 0.1 mm/s) when stopped
    for name, d in summary['drives'].items():
        assert d['torque_per_mille'] == 0 and d['state'] == 'quick stop active', (name, d)
        assert d['error_code'] == '0x8130'                   # heartbeat error (CiA 301)
    # torque 0 and no cut: the momentum m1 ż1 + m2 ż2 only decays, d/dt = -(b1 ż1 + b2 ż2)
    # (eq. 2.9 summed; the spring is internal); the table comes to rest
    from hfd_control.core.plant import PlantParams
    p = PlantParams()
    p_stop = p.m1 * events['screw_drive']['velocity_m_s'] + \
        p.m2 * events['linear_motor']['velocity_m_s']
    p_end = p.m1 * summary['velocity_m_s'][0] + p.m2 * summary['velocity_m_s'][1]
    assert abs(p_end) < abs(p_stop)


def test_without_the_watchdog_the_drives_keep_the_last_torque(rig, tmp_path):
    """The control case: master_heartbeat_ms 0 writes no 0x1016; the killed master leaves the
    free-running drives applying its last command (what ROS CANopen users report)."""
    units = units_file(tmp_path, master_heartbeat_ms=0)
    t_kill, z_last, summary = kill_mid_move(rig, f'units_file:={units}')
    assert summary['events'] == []
    cfg = load_config()
    expected = (cfg.screw_drive.force_to_drive(U[0]), cfg.linear_motor.force_to_drive(U[1]))
    applied = tuple(summary['drives'][a.name]['torque_per_mille'] for a in cfg.axes)
    assert applied == expected, summary['drives']
    assert summary['samples'] > summary['syncs']     # the plant moved on without SYNCs


def test_cycle_diagnostics_on_slash_diagnostics(rig):
    """Free-running: the cycle's 1 s window on /diagnostics with periodicity and execution
    time; cycles + missed periods of a window = 1 s x 1000 Hz within 20 % (the window is the
    driver's 10 ms watchdog timer x 100, itself late under load)."""
    ctl = rig.controller()
    rig.driver('lockstep:=false')
    assert rig.spin_until(lambda: len(ctl.cycle_status) >= 2, 40.0), 'no cycle diagnostics'
    st = ctl.cycle_status[-1]
    values = {kv.key: kv.value for kv in st.values}
    for key in ('periodicity_mean_us', 'periodicity_std_us', 'execution_time_mean_us',
                'execution_time_max_us', 'overruns', 'missed_cycles', 'late_commands',
                'total/cycles', 'rt'):
        assert key in values, values
    periods = int(values['cycles']) + int(values['missed_cycles'])
    assert 800 <= periods <= 1200, values
    assert st.level in (b'\x00', b'\x01', b'\x02')
    assert 0.0 < float(values['execution_time_mean_us']) < float(values['execution_time_max_us'])


def test_late_commands_in_a_row_latch_cycle_timing(rig, tmp_path):
    """Policy: a controller whose every answer is one sample late (stamp k - 1: accepted, so
    the command watchdog stays quiet) makes every cycle late; 3 in a row latch CYCLE_TIMING,
    torque 0 and quick stop on both drives."""
    units = units_file(tmp_path, max_consecutive_late=3)
    ctl = rig.controller(lag=1)
    rig.driver('lockstep:=false', f'units_file:={units}')

    def faulted():
        return any('CYCLE_TIMING' in st.message for st in ctl.driver_status)
    assert rig.spin_until(faulted, 40.0), [st.message for st in ctl.driver_status[-3:]]
    msg = [st.message for st in ctl.driver_status if 'CYCLE_TIMING' in st.message][0]
    assert '3 late commands in a row (limit 3)' in msg
    assert 'WATCHDOG' not in msg
    time.sleep(0.2)
    summary = rig.drives.stop()
    for name, d in summary['drives'].items():
        assert d['torque_per_mille'] == 0, (name, d)
        assert d['state'] in ('quick stop active', 'switch on disabled'), (name, d)
