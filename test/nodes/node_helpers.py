"""Helpers of the node tests."""
import contextlib

from ros_support import next_domain, spin_until  # noqa: F401 - re-exported for the node tests


def short_scenario(allocator: str = 'pb', duration_s: float = 0.05):
    """The reference scenario cut to ``duration_s`` [s] (the tests stay fast)."""
    from hfd_control.core.scenario import load_scenario
    return load_scenario(allocator=allocator, duration_s=duration_s)


@contextlib.contextmanager
def controller_rig(ros, overrides):
    """A controller node (scenario without an allocator, 50 ms) with a tester that publishes
    joint states and references and collects the nominal forces; yields
    ``(node, pub_z, pub_r, out, executor)`` and destroys everything afterwards."""
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from hfd_control.core.simulation import build_loop
    from hfd_control.nodes import messages as m
    from hfd_control.nodes.controller import ControllerNode
    node = ControllerNode(loop=build_loop(short_scenario('none', 0.05)), context=ros.context,
                          parameter_overrides=[Parameter(k, value=v) for k, v in overrides])
    tester = Node('tester', context=ros.context)
    pub_z = tester.create_publisher(JointState, m.TOPIC_JOINT_STATES, m.SAMPLED_QOS)
    pub_r = tester.create_publisher(JointState, m.TOPIC_REFERENCE, m.SAMPLED_QOS)
    out = []
    tester.create_subscription(JointState, m.TOPIC_NOMINAL_FORCE, out.append, m.SAMPLED_QOS)
    ex = EventsExecutor(context=ros.context)
    ex.add_node(node)
    ex.add_node(tester)
    try:
        yield node, pub_z, pub_r, out, ex
    finally:
        ex.shutdown()
        node.destroy_node()
        tester.destroy_node()
