"""Bad messages never reach a core block: they are dropped, logged and counted
(docs/design_basis.md §5).

Each test runs one node on a private Context and domain with a test publisher, no launch.
The plant simulator is started by hand (``autostart:=false``) so that it waits for
``/hfd/force_cmd`` of sample 0 without the rest of the graph.
"""
import math
from array import array

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from hfd_control.core.simulation import build_loop
from hfd_control.nodes import messages as m
from hfd_control.nodes.diagnostics import parse_status
from hfd_sim.plant_node import PlantSimNode
from node_helpers import controller_rig, short_scenario, spin_until

DT_NS = 100_000   # 10 kHz [ns]


class SpyPlant:
    """Wraps the core plant and records every ``update`` call."""

    def __init__(self, plant):
        self.plant, self.calls = plant, []

    def output(self):
        return self.plant.output()

    def update(self, u1, u2, d):
        self.calls.append((u1, u2))
        self.plant.update(u1, u2, d)


def force_msg(k, effort, names=m.FORCE_NAMES):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * DT_NS, 1_000_000_000)
    msg.name = list(names)
    msg.effort = array('d', effort)
    return msg


@pytest.fixture
def plant_rig(ros):
    loop = build_loop(short_scenario('none', 0.01))
    spy = SpyPlant(loop.plant)
    loop.plant = spy
    params = [Parameter('autostart', value=False), Parameter('diagnostics_period_s', value=0.05),
              Parameter('duration_s', value=0.01), Parameter('allocator', value='none'),
              Parameter('command_writer', value='tester')]
    plant = PlantSimNode(loop=loop, context=ros.context, parameter_overrides=params)
    tester = Node('tester', context=ros.context)
    pub = tester.create_publisher(JointState, m.TOPIC_FORCE_CMD, m.SAMPLED_QOS)
    diags = []
    tester.create_subscription(DiagnosticArray, m.TOPIC_DIAGNOSTICS, diags.append,
                               m.DIAGNOSTICS_QOS)
    ex = EventsExecutor(context=ros.context)
    ex.add_node(plant)
    ex.add_node(tester)
    assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 10.0)
    plant.owner.start()
    yield plant, spy, pub, ex, diags
    ex.shutdown()
    plant.destroy_node()
    tester.destroy_node()


def rejected(plant, reason):
    return plant.counters.rejected.get((m.TOPIC_FORCE_CMD, reason), 0)


@pytest.mark.parametrize('effort,names,reason', [
    ((math.nan, 1.0), m.FORCE_NAMES, 'non_finite'),
    ((1.0, math.inf), m.FORCE_NAMES, 'non_finite'),
    ((1.0,), m.FORCE_NAMES, 'wrong_length'),
    ((1.0, 2.0, 3.0), m.FORCE_NAMES, 'wrong_length'),
    ((1.0, 2.0), ['linear_motor', 'screw_drive'], 'wrong_names'),
])
def test_bad_force_cmd_never_reaches_the_plant(plant_rig, effort, names, reason):
    plant, spy, pub, ex, diags = plant_rig
    pub.publish(force_msg(0, effort, names))
    assert spin_until(ex, lambda: rejected(plant, reason) == 1, 10.0)
    assert spy.calls == [] and plant.owner.k == 0
    # the count is on /hfd/diagnostics

    def counted():
        for arr in diags:
            for st in arr.status:
                if (st.name == 'hfd/plant_sim' and parse_status(st).get(
                        f'rejected/{m.TOPIC_FORCE_CMD}/{reason}') == '1'):
                    return True
        return False
    assert spin_until(ex, counted, 10.0)
    # a good command for sample 0 is then applied
    pub.publish(force_msg(0, (3.0, 4.0)))
    assert spin_until(ex, lambda: plant.owner.k == 1, 10.0)
    assert spy.calls == [(3.0, 4.0)]


def test_stale_and_future_force_cmd_are_rejected(plant_rig):
    plant, spy, pub, ex, _ = plant_rig
    pub.publish(force_msg(0, (1.0, 2.0)))
    assert spin_until(ex, lambda: plant.owner.k == 1, 10.0)
    pub.publish(force_msg(0, (5.0, 6.0)))          # sample 0 again: stale
    pub.publish(force_msg(7, (5.0, 6.0)))          # sample 7 while waiting for 1: future
    assert spin_until(ex, lambda: rejected(plant, 'stale') == 1
                      and rejected(plant, 'future') == 1, 10.0)
    assert plant.owner.k == 1 and spy.calls == [(1.0, 2.0)]


def test_controller_drops_a_stale_reference(ros):
    with controller_rig(ros, [('allocator', 'none')]) as (node, pub_z, pub_r, out, ex):
        assert spin_until(ex, lambda: pub_z.get_subscription_count() and
                          pub_r.get_subscription_count(), 10.0)
        # sample 200 (t = 20 ms) sets the node's time; a reference of sample 10 is 19 ms old,
        # beyond max_stamp_age_s = 10 ms: stale, dropped, nothing published
        pub_z.publish(deserialize(m.JOINT_STATES.encode(200 * DT_NS, 0.0, 0.0, 0.0, 0.0)))
        assert spin_until(ex, lambda: node.counters.accepted.get(m.TOPIC_JOINT_STATES), 10.0)
        pub_r.publish(deserialize(m.REFERENCE.encode(10 * DT_NS, 1e-3, 0.0, 0.0)))
        key = (m.TOPIC_REFERENCE, 'stale')
        assert spin_until(ex, lambda: node.counters.rejected.get(key) == 1, 10.0)
        # the matching reference of sample 200 makes the controller step once
        pub_r.publish(deserialize(m.REFERENCE.encode(200 * DT_NS, 1e-3, 0.0, 0.0)))
        assert spin_until(ex, lambda: len(out) == 1, 10.0)
        assert m.FORCE.decode(bytes(serialize(out[0])))[1] == 200 * DT_NS


def deserialize(data):
    from rclpy.serialization import deserialize_message
    return deserialize_message(data, JointState)


def serialize(msg):
    from rclpy.serialization import serialize_message
    return serialize_message(msg)
