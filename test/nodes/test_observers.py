"""Observers cannot stop control (issue 13, item 4): a reliable KEEP_ALL subscriber that never
reads (a suspended ``ros2 topic echo``, a second graph). With KEEP_ALL writers (main) the
writer's history fills: Fast DDS keeps 5000 samples in the reader and 5000 in the writer, and
publish number 10,001 raises ``RCLError: cannot publish data`` (plant_sim died at sample
~10,000, 1 s into a 10 kHz run). The writers now keep the last 1000 samples per reader
(``messages.WRITER_QOS``): the stalled reader loses samples, counted from their stamps, and the
writer goes on."""
import time

import numpy as np
import pytest

from hfd_control.core.simulation import run_offline
from hfd_control.nodes import messages as m
from hfd_sim.graph import run_inprocess
from node_helpers import short_scenario
from ros_support import spin_until

#: more samples than the 10,000 after which a KEEP_ALL writer fails on a stalled reader
N_PUBLISH = 12_000


@pytest.fixture
def stalled(ros):
    """A node on its own Context (as another process would be) that is not spun until the
    test calls ``drain()``; returns ``(subscribe(topic, msg_type), drain)``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros.domain_id)
    node = Node('stalled_echo', context=ctx)

    def subscribe(topic, msg_type):
        got = []
        node.create_subscription(msg_type, topic, got.append, m.SAMPLED_QOS, raw=True)
        return got

    def drain(seconds=2.0):
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        spin_until(ex, lambda: False, seconds)
        ex.shutdown()
    yield subscribe, drain
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('qos_name', ['WRITER_QOS', 'SAMPLED_QOS'])
def test_writer_on_a_stalled_reader(ros, stalled, qos_name):
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    subscribe, drain = stalled
    got = subscribe('/hfd/observed', JointState)
    node = Node('writer', context=ros.context)
    pub = node.create_publisher(JointState, '/hfd/observed', getattr(m, qos_name))
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 1:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    sent, worst, error = 0, 0.0, None
    try:
        for k in range(N_PUBLISH):
            t0 = time.perf_counter()
            pub.publish(m.FORCE.encode(k * 100_000, 1.0, 2.0))
            worst = max(worst, time.perf_counter() - t0)
            sent += 1
    except Exception as exc:  # noqa: BLE001 - what the old QoS raises is the point
        error = exc
    drain()
    node.destroy_node()
    print(f'{qos_name}: published {sent} of {N_PUBLISH}, slowest publish {worst * 1e3:.1f} ms, '
          f'stalled reader got {len(got)}, error {type(error).__name__ if error else None}')
    if qos_name == 'WRITER_QOS':
        assert error is None and sent == N_PUBLISH
        ks = [m.FORCE.decode(d)[1] // 100_000 for d in got]
        assert 0 < len(ks) < N_PUBLISH and np.all(np.diff(ks) > 0)   # lost, counted
    else:                                   # the old writer QoS: publish fails (main)
        assert error is not None and 'cannot publish' in str(error) and sent < N_PUBLISH


def test_graph_with_a_stalled_observer_equals_offline(ros, stalled):
    """The lock-step graph runs past 10,000 samples with a stalled reader of the joint states
    and gives the offline numbers (its own hops lost nothing); the reader lost samples."""
    from sensor_msgs.msg import JointState
    subscribe, drain = stalled
    got = subscribe(m.TOPIC_JOINT_STATES, JointState)
    sc = short_scenario('none', N_PUBLISH / 10_000)
    out = run_inprocess(sc, domain_id=ros.domain_id)
    off = run_offline(sc).metrics
    drain()
    assert out['steps'] == sc.n_steps == N_PUBLISH
    for key in ('P_total_W', 'max_err_um', 'rms_err_um', 'P1_W', 'P2_W'):
        assert out[key] == off[key], key
    lost = sc.n_steps - len(got)
    print(f'graph with a stalled observer: {sc.n_steps} samples, rtf {out["rtf"]:.2f}; the '
          f'observer got {len(got)}, lost {lost}')
    assert 0 < lost < sc.n_steps
