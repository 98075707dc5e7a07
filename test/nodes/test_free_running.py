"""Free-running mode (``lockstep:=false``, hardware): the same nodes step on their primary input
with the newest other input, and do not wait for matching stamps."""
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from hfd_control.core.simulation import build_loop
from hfd_control.nodes import messages as m
from hfd_control.nodes.saturation import SaturationNode
from node_helpers import controller_rig, short_scenario, spin_until

MS = 1_000_000   # [ns]


def _js(data):
    return deserialize_message(data, JointState)


def test_controller_steps_on_each_joint_state_with_the_newest_reference(ros):
    with controller_rig(ros, [('lockstep', False), ('allocator', 'none')]) as (
            node, pub_z, pub_r, out, ex):
        assert spin_until(ex, lambda: pub_z.get_subscription_count() and
                          pub_r.get_subscription_count() and
                          node.count_publishers(m.TOPIC_NOMINAL_FORCE), 10.0)
        # stamps off the 10 kHz grid, as a hardware clock gives them
        pub_r.publish(_js(m.REFERENCE.encode(1 * MS + 7, 0.0, 0.0, 0.0)))
        assert spin_until(ex, lambda: node.counters.accepted.get(m.TOPIC_REFERENCE), 10.0)
        for i in range(3):   # three measurements, one reference: three commands
            pub_z.publish(_js(m.JOINT_STATES.encode((2 + i) * MS + 13, 0.0, 0.0, 0.0, 0.0)))
        assert spin_until(ex, lambda: len(out) == 3, 10.0)
        stamps = [o.header.stamp.nanosec for o in out]
        assert stamps == [2 * MS + 13, 3 * MS + 13, 4 * MS + 13]


def test_saturation_uses_zero_v_without_a_recent_allocation(ros):
    loop = build_loop(short_scenario('none', 0.05))
    calls = []
    inner = loop.saturation

    class Spy:
        infeasible_count = 0

        def step(self, u0_1, u0_2, v):
            calls.append(v)
            return inner.step(u0_1, u0_2, v)

    loop.saturation = Spy()
    node = SaturationNode(loop=loop, context=ros.context, parameter_overrides=[
        Parameter('lockstep', value=False), Parameter('allocator', value='none')])
    tester = Node('tester', context=ros.context)
    pub = tester.create_publisher(JointState, m.TOPIC_NOMINAL_FORCE, m.SAMPLED_QOS)
    ex = EventsExecutor(context=ros.context)
    ex.add_node(node)
    ex.add_node(tester)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count(), 10.0)
        pub.publish(_js(m.FORCE.encode(1 * MS, 5.0, 6.0)))
        assert spin_until(ex, lambda: calls == [0.0], 10.0)
    finally:
        ex.shutdown()
        node.destroy_node()
        tester.destroy_node()
