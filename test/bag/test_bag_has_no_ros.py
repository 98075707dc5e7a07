"""issue 10: the contract, the bag tools and ``analyze`` import and run in a Python without ROS.

The child process blocks every import of rclpy, rosidl and the interface packages (a finder first
on ``sys.meta_path``, as ``sys.modules[name] = None`` does in the core's test, but for the
submodules too), then reads bags with ``analyze``. Reference: the same bag analysed here, with
rclpy, must give the same JSON bit for bit. The second bag adds one ``/hfd/diagnostics`` array and
one JointState that the contract's codec refuses (other channel names, so ``analyze`` decodes it
with :func:`hfd_control.bag.reader.deserialize`), both serialized by rclpy: the decoder without
ROS is exercised on bytes it did not write.
"""
import json
import subprocess
import sys

import pytest

from hfd_control import analyze
from hfd_control import contract as c
from hfd_control.runs.offline import write_offline_bag
from hfd_control.bag.reader import BagReader
from hfd_control.bag.writer import BagWriter

BLOCK = '''
import sys
ROS = ('rclpy', 'rpyutils', 'sensor_msgs', 'std_msgs', 'rosgraph_msgs', 'diagnostic_msgs',
       'builtin_interfaces', 'std_srvs')


def ros(name):
    top = name.split('.')[0]
    return top in ROS or top.startswith('rosidl') or top.endswith(('_msgs', '_interfaces'))


class NoRos:
    def find_spec(self, name, path=None, target=None):
        if ros(name):
            raise ImportError(f'{name} is blocked: this process has no ROS')


sys.meta_path.insert(0, NoRos())
'''
CHILD = BLOCK + '''
import hfd_control.contract, hfd_control.analyze
import hfd_control.bag.audit, hfd_control.bag.integrity, hfd_control.bag.msgdefs
import hfd_control.bag.metadata, hfd_control.bag.reader, hfd_control.bag.recover
import hfd_control.bag.writer
import hfd_control.runs.feed_drive, hfd_control.runs.lti, hfd_control.runs.offline
import hfd_control.runs.run_data, hfd_control.runs.samples
from hfd_control import analyze
code = analyze.main(sys.argv[1:] + ['--json', '--no-progress'])
loaded = sorted(m for m in sys.modules if sys.modules[m] is not None and ros(m))
assert not loaded, loaded
sys.exit(code)
'''
SAT_STATUS = {'infeasible_samples': '7', 'raw_governed_samples': '3',
              'raw_infeasible_samples': '0', 'raw_clamped_samples': '2',
              'raw_clamp_max_N': '1.25'}


def _no_ros(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', CHILD, *args], capture_output=True, text=True,
                          timeout=120)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """An offline bag (0.05 s = 500 samples, PB) and a copy of it with a diagnostics array and
    one JointState (sample 3, same values, other names) serialized by rclpy."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from hfd_control.core.scenario import load_scenario

    root = tmp_path_factory.mktemp('no_ros')
    sc = load_scenario(allocator='pb', duration_s=0.05)
    offline = root / 'offline'
    write_offline_bag(sc, offline)
    mixed = root / 'mixed'
    with BagReader(offline) as src:
        writer = BagWriter(mixed, run_data=src.run_data())
        for topic, msgtype in src.topics().items():
            writer.add_topic(topic, msgtype)
        writer.add_topic(c.TOPIC_DIAGNOSTICS, c.DIAGNOSTICS_TYPE)
        for raw in src.messages():
            data = raw.data
            if raw.topic == c.TOPIC_JOINT_STATES and raw.sequence == 4:   # sample k = 3
                _, t_ns, values = c.JOINT_STATES.decode(raw.data)
                msg = JointState(name=['z1', 'z2'], position=values[:2], velocity=values[2:])
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, c.NS_PER_S)
                data = serialize_message(msg)
                assert c.JOINT_STATES.decode(data)[0] == 'wrong_names'
            writer.write(raw.topic, data, raw.log_time, raw.publish_time, raw.sequence)
        status = DiagnosticStatus(name=c.status_name('saturation'), values=[
            KeyValue(key=k, value=v) for k, v in SAT_STATUS.items()])
        writer.write(c.TOPIC_DIAGNOSTICS, serialize_message(DiagnosticArray(status=[status])),
                     raw.log_time + 1)
        writer.close()
    return offline, mixed


def test_the_child_really_has_no_ros():
    out = subprocess.run([sys.executable, '-c', BLOCK + 'import rclpy'], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode != 0 and 'rclpy is blocked' in out.stderr


@pytest.mark.parametrize('which', ['offline', 'mixed'])
def test_analyze_without_ros_equals_analyze_with_rclpy(bags, which, capsys):
    path = str(bags[0] if which == 'offline' else bags[1])
    assert analyze.main([path, '--json', '--no-progress']) == 0
    with_rclpy = json.loads(capsys.readouterr().out)
    out = _no_ros(path)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == with_rclpy


def test_diagnostics_decoded_without_ros(bags):
    # the saturation counters come from the rclpy-serialized status, not from the run data
    with BagReader(bags[1]) as bag:
        assert bag.run_data()['hfd.infeasible_samples'] != '7'
    out = _no_ros(str(bags[1]))
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert {k: res[k] for k in SAT_STATUS} == {
        'infeasible_samples': 7, 'raw_governed_samples': 3, 'raw_infeasible_samples': 0,
        'raw_clamped_samples': 2, 'raw_clamp_max_N': 1.25}
