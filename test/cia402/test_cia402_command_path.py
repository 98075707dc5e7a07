"""The driver's command path trusts only the graph (issue 13, item 1) and survives the bus
(item 2), through the ROS interface of the node (harness of test_cia402_driver_node):

* a second writer of /hfd/force_cmd (an outsider answering each sample with 300 N) is refused:
  FOREIGN_WRITER latched, torque 0, named on /hfd/diagnostics, the lock-step run ends;
* a reset from a node that is not a configured operator is refused, the fault stays latched;
* with a key file only signed commands move the drives; the Trigger reset is refused and a
  signed token is taken once (a replay is refused);
* a bus exception inside a cycle of the node: BUS_ERROR, torque 0 (free-running: latched, the
  cycle goes on at torque 0; lock-step: the run ends with the reason).
"""
import os

import pytest

from cia402_rig import fail_next_exchange
from test_cia402_driver_node import U, Harness, next_domain

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hfd_control.cia402.safety import Fault  # noqa: E402
from hfd_control.nodes import messages as m  # noqa: E402
from hfd_control.nodes.auth import TOPIC_RESET_AUTH, Authenticator, write_key  # noqa: E402


@pytest.fixture
def ctx(monkeypatch):
    from rclpy.context import Context
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    c = Context()
    rclpy.init(context=c, domain_id=next_domain())
    yield c
    rclpy.try_shutdown(context=c)


UNITS = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'cia402.yaml')
#: free-running, the stand-in controller answers from the test's own executor: 50 cycles
#: (50 ms) of watchdog instead of 5, so a busy test machine does not trip it by itself
RELAXED_WATCHDOG = 50


@pytest.fixture(scope='module')
def relaxed_units(tmp_path_factory):
    path = tmp_path_factory.mktemp('units') / 'cia402.yaml'
    with open(UNITS) as f:
        text = f.read()
    assert 'watchdog_cycles: 5 ' in text
    path.write_text(text.replace('watchdog_cycles: 5 ', f'watchdog_cycles: {RELAXED_WATCHDOG} '))
    return str(path)


@pytest.fixture
def rig(ctx, request, relaxed_units):
    params = dict(getattr(request, 'param', {}))
    if params.get('lockstep') is False:
        params.setdefault('units_file', relaxed_units)
    h = Harness(ctx, **params)
    try:
        h.spin_samples(20)
        assert h.applied != (0, 0)
        yield h
    finally:
        h.close()


class Intruder:
    """A foreign node that answers every /clock with 300 N on the linear motor."""

    def __init__(self, h):
        self.node = Node('intruder', context=h.driver.context)
        self.pub = self.node.create_publisher(JointState, m.TOPIC_FORCE_CMD, m.SAMPLED_QOS)
        self.node.create_subscription(JointState, m.TOPIC_JOINT_STATES, self._on_js,
                                      m.SAMPLED_QOS, raw=True)
        h.executor.add_node(self.node)

    def close(self):
        # leave the domain: a test domain is reused later in the run, and an intruder node
        # left to the garbage collector would still be a writer of /hfd/force_cmd there
        self.node.destroy_node()

    def _on_js(self, data):
        _, t_ns, _ = m.JOINT_STATES.decode(data)
        self.pub.publish(m.FORCE.encode(t_ns, 0.0, 300.0))


def record_torques(h):
    """Every target torque pair the driver sends from now on [per mille]."""
    master = h.driver.driver.master
    real, sent = master.exchange, []

    def exchange(cws, torques, timeout_s=None):
        sent.append(tuple(torques))
        return real(cws, torques, timeout_s)
    master.exchange = exchange
    return sent


def test_foreign_force_cmd_writer_is_refused_and_named(rig, request):
    h = rig
    sent = record_torques(h)
    intruder = Intruder(h)
    request.addfinalizer(intruder.close)
    h.spin_until(lambda: h.driver.owner.finished.done())
    assert Fault.FOREIGN_WRITER in h.driver.supervisor.faults
    reason = h.driver.supervisor.faults[Fault.FOREIGN_WRITER]
    assert '/intruder' in reason and '/fake_controller' in reason
    assert '/intruder' in h.driver.owner.error and 'stopping the run' in h.driver.owner.error
    assert h.applied == (0, 0)
    assert h.driver.counters.rejected[(m.TOPIC_FORCE_CMD, 'foreign_writer')] >= 1
    # no sample of the intruder was applied: the largest u2 target ever sent is U's 10 N
    # (as per mille of the linear motor's rated force, units file), never 300 N
    axis = h.driver.config.axes[1]
    assert sent and max(abs(t[1]) for t in sent) <= abs(axis.force_to_drive(U[1]))
    assert sent[-1] == (0, 0)
    h.spin_until(lambda: h.status is not None and h.status.level == DiagnosticStatus.ERROR
                 and 'FOREIGN_WRITER' in h.status.message and '/intruder' in h.status.message)


@pytest.mark.parametrize('rig', [dict(lockstep=False)], indirect=True)
def test_foreign_writer_free_running_latches_torque_zero(rig, request):
    h = rig
    intruder = Intruder(h)
    request.addfinalizer(intruder.close)
    h.spin_until(lambda: Fault.FOREIGN_WRITER in h.driver.supervisor.faults)
    h.spin_samples(3)
    assert h.applied == (0, 0) and not h.driver.owner.finished.done()


@pytest.mark.parametrize('rig', [dict(lockstep=False)], indirect=True)
def test_foreign_reset_is_refused(rig):
    h = rig
    assert h.call(h.estop).success
    h.spin_until(lambda: h.driver.supervisor.faulted)
    intruder = Node('intruder', context=h.driver.context)
    h.executor.add_node(intruder)
    client = intruder.create_client(Trigger, '/hfd/reset')
    res = h.call(client)
    assert not res.success
    assert '/intruder' in res.message and 'not a configured operator' in res.message
    h.spin_samples(5)
    assert h.driver.supervisor.faulted and h.applied == (0, 0)
    # the operator's reset works once the foreign client is gone
    intruder.destroy_client(client)
    h.spin_until(lambda: not h.driver.owner.guard.reset_problem())
    assert h.call(h.reset).success
    h.spin_samples(8)
    assert not h.driver.supervisor.faulted and h.applied != (0, 0)
    h.executor.remove_node(intruder)
    intruder.destroy_node()


class SignedHarness(Harness):
    """The stand-in controller signs its commands (or not: ``sign = False``)."""

    def __init__(self, ctx, key_file, **params):
        from hfd_control.nodes.auth import load_key
        super().__init__(ctx, auth_key_file=key_file, **params)
        self.auth = Authenticator(load_key(key_file))
        self.sign = True
        self.token_pub = self.node.create_publisher(String, TOPIC_RESET_AUTH, 10)

    def _on_js(self, msg):
        self.samples.append(msg)
        t_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        data = m.FORCE.encode(t_ns, *self.command)
        self.pub.publish(self.auth.sign(data) if self.sign else data)


def test_authenticated_commands_and_reset(ctx, tmp_path, relaxed_units):
    key = str(tmp_path / 'hfd.key')
    write_key(key)
    # free-running: a lock-step run would end after the scenario's 2000 samples while the
    # test waits on a busy machine
    h = SignedHarness(ctx, key, lockstep=False, units_file=relaxed_units)
    try:
        h.spin_samples(20)
        assert h.applied != (0, 0)                       # signed commands are applied
        assert h.driver.counters.accepted[m.TOPIC_FORCE_CMD] >= 10
        h.sign = False                                   # same writer, unsigned: refused
        h.spin_until(lambda: h.driver.supervisor.faulted)
        assert 'WATCHDOG' in [f.name for f in h.driver.supervisor.faults]
        assert h.driver.counters.rejected[(m.TOPIC_FORCE_CMD, 'unauthenticated')] >= 1
        h.spin_samples(2)
        assert h.applied == (0, 0)
        h.sign = True
        res = h.call(h.reset)                            # the plain Trigger is refused
        assert not res.success and 'authentication is on' in res.message
        token = h.auth.reset_token()
        h.token_pub.publish(String(data=token))
        h.spin_until(lambda: not h.driver.supervisor.faulted)
        h.spin_samples(8)
        assert h.applied != (0, 0)
        assert h.call(h.estop).success
        h.spin_until(lambda: h.driver.supervisor.faulted)
        h.token_pub.publish(String(data=token))          # replay of the used token
        h.spin_until(lambda: 'already used' in h.driver.hardware.last_reset)
        h.spin_samples(5)
        assert h.driver.supervisor.faulted and h.applied == (0, 0)
    finally:
        h.close()


def test_key_file_readable_by_others_is_refused(ctx, tmp_path):
    key = str(tmp_path / 'hfd.key')
    write_key(key)
    os.chmod(key, 0o644)
    with pytest.raises(ValueError, match=r'mode 0644; it must not be readable'):
        Harness(ctx, auth_key_file=key)


def _fail_next_exchange(h):
    fail_next_exchange(h.driver.driver.master)


def test_bus_error_in_a_lockstep_cycle_ends_the_run_with_torque_zero(rig):
    h = rig
    _fail_next_exchange(h)
    h.spin_until(lambda: h.driver.owner.finished.done())
    assert 'bus error' in h.driver.owner.error and 'CanOperationError' in h.driver.owner.error
    assert Fault.BUS_ERROR in h.driver.supervisor.faults
    assert h.applied == (0, 0)


@pytest.mark.parametrize('rig', [dict(lockstep=False)], indirect=True)
def test_bus_error_free_running_latches_and_cycles_on_at_torque_zero(rig):
    h = rig
    _fail_next_exchange(h)
    h.spin_until(lambda: Fault.BUS_ERROR in h.driver.supervisor.faults)
    n = len(h.samples)
    h.spin_samples(5)
    assert len(h.samples) >= n + 5 and h.applied == (0, 0)
    h.spin_until(lambda: h.status is not None and 'BUS_ERROR' in h.status.message)


def _run_tool(h, args, env_domain):
    import subprocess
    import sys
    env = dict(os.environ, ROS_DOMAIN_ID=str(env_domain))
    proc = subprocess.Popen([sys.executable, '-m', 'hfd_control.nodes.operator', *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        h.spin_until(lambda: proc.poll() is not None, timeout_s=30.0)
        out = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    return proc.returncode, out


@pytest.mark.parametrize('rig', [dict(reset_operators='hfd_operator', lockstep=False)],
                         indirect=True)
def test_operator_tool_resets_as_the_configured_operator(rig, ctx):
    h = rig
    h.node.destroy_client(h.reset)              # the stand-in's own client would block resets
    assert h.call(h.estop).success
    h.spin_until(lambda: h.driver.supervisor.faulted)
    rc, out = _run_tool(h, ['reset'], ctx.get_domain_id())
    print(out.strip())
    assert rc == 0 and 'reset accepted: ESTOP' in out, out
    h.spin_samples(8)
    assert not h.driver.supervisor.faulted and h.applied != (0, 0)


def test_operator_tool_signed_reset(ctx, tmp_path, relaxed_units):
    key = str(tmp_path / 'hfd.key')
    rc, out = _run_tool_plain(['keygen', key])
    assert rc == 0 and oct(os.stat(key).st_mode & 0o777) == '0o600'
    h = SignedHarness(ctx, key, lockstep=False, units_file=relaxed_units)
    try:
        h.spin_samples(10)
        assert h.call(h.estop).success
        h.spin_until(lambda: h.driver.supervisor.faulted)
        rc, out = _run_tool(h, ['reset', '--key', key], ctx.get_domain_id())
        print(out.strip())
        assert rc == 0 and 'reset accepted: ESTOP' in out, out
        h.spin_samples(8)
        assert not h.driver.supervisor.faulted
    finally:
        h.close()


def _run_tool_plain(args):
    import subprocess
    import sys
    p = subprocess.run([sys.executable, '-m', 'hfd_control.nodes.operator', *args],
                       capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout + p.stderr
