"""The recorder executable under load and signals: 50 kHz burst + SIGTERM, SIGKILL + recovery."""
import os
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader

from bag_helpers import spin_until
from hfd_control.bag.reader import BagReader
from hfd_control.bag.recover import recover
from hfd_control.nodes.recorder import RECORDER_QOS, stamp_from_cdr

TOPIC = '/hfd/joint_states'
BURST = 10_000           # messages
BURST_RATE_HZ = 50_000   # target publish rate


def start_recorder(bag, *params):
    args = [sys.executable, '-m', 'hfd_control.nodes.recorder', '--ros-args',
            '-p', f'output:={bag}', '-p', 'discover:=false', *sum((['-p', p] for p in params), [])]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(proc, sig, timeout_s=20.0):
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate(timeout=5.0)
        raise AssertionError(f'recorder did not stop on {sig!r}:\n{out}')
    return proc.returncode, out


def wait_file_stable(path, quiet_s=0.6, timeout_s=30.0):
    """Wait until ``path`` has not grown for ``quiet_s`` [s] (the recorder has caught up)."""
    deadline = time.monotonic() + timeout_s
    last, since = -1, time.monotonic()
    while time.monotonic() < deadline:
        size = path.stat().st_size if path.exists() else -1
        if size != last:
            last, since = size, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return size
        time.sleep(0.05)
    raise AssertionError(f'{path} still growing after {timeout_s} s')


def serialized_joint_states(n):
    """CDR bytes of ``n`` JointState [screw, table], stamped k*20 us, position [k, 0]."""
    import numpy as np
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    js, header, time_ = (store.types[t] for t in (
        'sensor_msgs/msg/JointState', 'std_msgs/msg/Header', 'builtin_interfaces/msg/Time'))
    out = []
    for k in range(n):
        sec, nsec = divmod(k * 20_000, 1_000_000_000)
        msg = js(header=header(stamp=time_(sec=sec, nanosec=nsec), frame_id=''),
                 name=['screw', 'table'], position=np.array([float(k), 0.0]),
                 velocity=np.zeros(2), effort=np.zeros(0))
        out.append(bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/JointState')))
    return out


def publish_blocking(pub, data, timeout_s=10.0):
    """Publish, retrying while the reliable KEEP_ALL writer's history is full.

    Fast DDS blocks a full writer for ``max_blocking_time`` (100 ms) and then refuses the sample
    (RCLError "cannot publish data"); the sample was not sent, so it is sent again.
    """
    from rclpy._rclpy_pybind11 import RCLError

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            pub.publish(data)
            return
        except RCLError:
            if time.monotonic() > deadline:
                raise


def publish_burst(ros, n, rate_hz):
    """Publish ``n`` JointState stamped k*20 us at ``rate_hz`` (busy-wait paced); rate reached.

    The messages are CDR-serialized beforehand (rosbags' serializer: exact bytes, whereas
    rclpy's ``serialize_message`` appends padding) and published raw, so the publisher can
    sustain 50 kHz in Python.

    Returns once the recorder's reader has acknowledged every sample (destroying a reliable
    writer with unacknowledged samples drops them).
    """
    from rclpy.duration import Duration
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    data = serialized_joint_states(n)
    node = rclpy.create_node('burst', context=ros.context)
    pub = node.create_publisher(JointState, TOPIC, RECORDER_QOS)
    executor = SingleThreadedExecutor(context=ros.context)
    executor.add_node(node)
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 20.0), \
            'recorder never subscribed'
        period = 1.0 / rate_hz
        t0 = time.perf_counter()
        for k in range(n):
            while time.perf_counter() < t0 + k * period:
                pass
            publish_blocking(pub, data[k])
        wall = time.perf_counter() - t0
        # the Python recorder drains ~400-700 msg/s under a loaded machine (whole test 34-39 s
        # quiet): 10 000 samples need up to ~25 s, so 30 s failed under load; bounded at 90 s
        assert pub.wait_for_all_acked(Duration(seconds=90.0)), 'not acknowledged in 90 s'
        return n / wall
    finally:
        executor.shutdown()
        node.destroy_node()


def test_burst_50khz_then_sigterm_leaves_a_complete_indexed_bag(ros, tmp_path):
    bag = tmp_path / 'burst'
    proc = start_recorder(bag)
    try:
        rate = publish_burst(ros, BURST, BURST_RATE_HZ)
        wait_file_stable(bag / 'burst_0.mcap')
    finally:
        code, out = stop(proc, signal.SIGTERM)
    print(f'\nburst: {BURST} messages published at {rate:.0f} msg/s (target {BURST_RATE_HZ})')
    assert code == 0, out
    assert (bag / 'metadata.yaml').is_file(), out
    with open(bag / 'burst_0.mcap', 'rb') as f:      # indexed: summary with chunk indexes
        summary = make_reader(f).get_summary()
        assert summary is not None and summary.chunk_indexes
        assert summary.statistics.message_count == BURST
    with BagReader(bag) as reader:
        assert reader.message_counts()[TOPIC] == BURST
        audit = reader.audit()[TOPIC]
        assert (audit.published, audit.written, audit.lost) == (BURST, BURST, 0)
        stamps = [stamp_from_cdr(m.data) for m in reader.messages([TOPIC])]
    assert stamps == [k * 20_000 for k in range(BURST)]


def test_sigkill_then_recover_loses_at_most_the_last_chunk(ros, tmp_path):
    bag = tmp_path / 'killed'
    flush_every = 100
    n = 5_050   # 50 messages stay in the unflushed chunk; the 0.2 s timer flush is disabled
    proc = start_recorder(bag, f'flush_every:={flush_every}', 'flush_period_s:=3600.0')
    try:
        publish_burst(ros, n, 20_000)
        wait_file_stable(bag / 'killed_0.mcap')
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=10.0)
    assert not (bag / 'metadata.yaml').exists()
    report = recover(bag)
    lost = n - report.messages
    print(f'\nSIGKILL after {n} messages: recovered {report.messages} in {report.chunks} chunks, '
          f'lost {lost} (flush every {flush_every}); {report.bytes_dropped} bytes dropped')
    assert 0 <= lost <= flush_every
    with BagReader(bag) as reader:
        assert reader.message_counts()[TOPIC] == report.messages
        audit = reader.audit()[TOPIC]
        assert audit.written == report.messages and audit.lost == 0   # no gap before the cut
        positions = [stamp_from_cdr(m.data) for m in reader.messages([TOPIC])]
    assert positions == [k * 20_000 for k in range(report.messages)]
    assert (bag / 'killed_0.mcap.truncated').is_file()
    assert os.path.getsize(bag / 'killed_0.mcap') > 0
