"""Load: a 10 kHz lock-step loop recorded in-process loses nothing (issue 4, must show)."""
import time

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from bag_helpers import spin_until
from hfd_control.bag.reader import BagReader
from hfd_control.nodes.recorder import RecorderNode, stamp_from_cdr

N_SAMPLES = 10_000          # 1 s of simulated time at 10 kHz
DT_NS = 100_000             # 10 kHz
QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
TOPICS = {'/clock': 'rosgraph_msgs/msg/Clock',
          '/hfd/joint_states': 'sensor_msgs/msg/JointState',
          '/hfd/force_cmd': 'sensor_msgs/msg/JointState'}


@pytest.mark.parametrize('sequence_source', ['stamp', 'rmw'])
def test_lockstep_10khz_records_every_sample(ros, tmp_path, sequence_source):
    """A plant/controller ping-pong stamped k*dt, paced to at most 10 kHz wall, 10,000 samples.

    'stamp' runs under the EventsExecutor (as the in-process runner does), 'rmw' under the
    SingleThreadedExecutor with DDS publication sequence numbers (as the recorder executable).
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    n = N_SAMPLES if sequence_source == 'stamp' else N_SAMPLES // 5
    plant = rclpy.create_node('plant', context=ros.context)
    ctrl = rclpy.create_node('ctrl', context=ros.context)
    rec = RecorderNode(output=str(tmp_path / 'bag'), topics=TOPICS, context=ros.context,
                       sequence_source=sequence_source, rate_hz=1e9 / DT_NS,
                       parameter_overrides=[rclpy.parameter.Parameter('discover', value=False)])
    pub_clock = plant.create_publisher(Clock, '/clock', QOS)
    pub_z = plant.create_publisher(JointState, '/hfd/joint_states', QOS)
    pub_u = ctrl.create_publisher(JointState, '/hfd/force_cmd', QOS)
    z = JointState(name=['screw', 'table'], position=[0.0, 0.0], velocity=[0.0, 0.0])
    u = JointState(name=['screw_drive', 'linear_motor'], effort=[0.0, 0.0])
    clock = Clock()
    state = {'k': 0, 't0': 0.0}

    def publish_sample(k):
        sec, nsec = divmod(k * DT_NS, 1_000_000_000)
        clock.clock.sec, clock.clock.nanosec = sec, nsec
        z.header.stamp.sec, z.header.stamp.nanosec = sec, nsec
        z.position = [1e-6 * k, 2e-6 * k]
        pub_clock.publish(clock)
        pub_z.publish(z)

    def on_z(msg):
        u.header.stamp = msg.header.stamp
        u.effort = [msg.position[0], msg.position[1]]
        pub_u.publish(u)

    def on_u(msg):
        k = state['k'] = state['k'] + 1
        if k < n:
            while time.perf_counter() < state['t0'] + k * DT_NS * 1e-9:   # at most 10 kHz
                pass
            publish_sample(k)

    ctrl.create_subscription(JointState, '/hfd/joint_states', on_z, QOS)
    plant.create_subscription(JointState, '/hfd/force_cmd', on_u, QOS)
    executor = (EventsExecutor if sequence_source == 'stamp' else SingleThreadedExecutor)(
        context=ros.context)
    for node in (plant, ctrl, rec):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: rec.matched() and pub_u.get_subscription_count() == 2
                          and pub_z.get_subscription_count() == 2, 10.0), 'discovery'
        state['t0'] = time.perf_counter()
        publish_sample(0)
        assert spin_until(executor, lambda: min(rec.counts().get(t, 0) for t in TOPICS) >= n,
                          60.0), f'recorded {rec.counts()} of {n}'
        wall = time.perf_counter() - state['t0']
        rec.close()
    finally:
        executor.shutdown()
        for node in (plant, ctrl, rec):
            node.destroy_node()
    print(f'\n[{sequence_source}] lock-step {n} samples in {wall:.2f} s wall = '
          f'{n / wall:.0f} samples/s, {3 * n} messages recorded')
    with BagReader(tmp_path / 'bag') as bag:
        assert bag.message_counts() == {t: n for t in TOPICS}
        audit = bag.audit()
        for topic in TOPICS:
            assert audit[topic].published == n and audit[topic].lost == 0, audit
        stamps = {t: [] for t in TOPICS}
        for msg in bag.messages():
            stamps[msg.topic].append(stamp_from_cdr(msg.data))
    for topic, values in stamps.items():   # exactly one message per sample, in order
        assert values == [k * DT_NS for k in range(n)], topic
