"""The topic contract of an lti plant (issue 12 part 5, hfd_control.contract.LTI_TOPICS): the
JointState channels are named from the scenario, any number of them, and the plant's start-up
checks built from the table name the three-node graph."""
import math

from hfd_control import contract as c
from hfd_control.core.mimo.loop import channel_names
from hfd_control.nodes import messages as m

CHANNELS = channel_names(3, 1, 2)      # thesis §4.4: 3 inputs, 1 output, a 2-channel proxy


def test_channels_are_named_from_the_scenario():
    codecs = c.lti_codecs(CHANNELS)
    assert codecs[c.TOPIC_JOINT_STATES].names == ['y1']
    assert codecs[c.TOPIC_JOINT_STATES].counts == (1, 0, 0)           # position
    for topic in (c.TOPIC_NOMINAL_FORCE, c.TOPIC_ALLOCATION, c.TOPIC_FORCE_CMD):
        assert codecs[topic].names == ['u1', 'u2', 'u3'] and codecs[topic].counts == (0, 0, 3)
    assert codecs[c.TOPIC_PROXY].names == ['u_D1', 'u_D2']
    assert codecs[c.TOPIC_DISTURBANCE].names == ['d']
    for codec in codecs.values():
        m.check_layout(codec)                 # rclpy reads the bytes with these names/lengths
    wide = c.lti_codecs(channel_names(7, 4, 3))[c.TOPIC_FORCE_CMD]
    assert wide.names == [f'u{i}' for i in range(1, 8)]


def test_round_trip_and_refusals():
    u = c.lti_codecs(CHANNELS)[c.TOPIC_FORCE_CMD]
    data = u.encode(123_400_000, 1.5, -2.25, 1e-300)
    assert u.decode(data) == (None, 123_400_000, (1.5, -2.25, 1e-300))     # float64, exact
    assert u.decode(u.encode(0, 1.0, math.nan, 0.0))[0] == 'non_finite'
    two = c.lti_codecs(channel_names(2, 1, 1))[c.TOPIC_FORCE_CMD]
    assert u.decode(two.encode(0, 1.0, 2.0))[0] == 'wrong_names'        # another plant's u
    assert u.decode(c.FORCE.encode(0, 1.0, 2.0))[0] == 'wrong_names'     # the feed drive's


def test_start_up_checks_of_the_three_node_graph():
    assert c.LTI_GRAPH_TOPICS == (
        (c.TOPIC_JOINT_STATES, 1, 1, 'controller'),
        (c.TOPIC_NOMINAL_FORCE, 1, 1, 'controller -> allocator'),
        (c.TOPIC_FORCE_CMD, 1, 1, 'allocator -> plant_sim'))
    assert c.LTI_GRAPH_MATCHES == {
        'hfd/controller': ((c.TOPIC_NOMINAL_FORCE, 1, True),),
        'hfd/allocator': ((c.TOPIC_ALLOCATION, 0, True), (c.TOPIC_FORCE_CMD, 1, True),
                          (c.TOPIC_PROXY, 0, True))}
    assert set(c.LTI_EXTRA_TOPICS) == {c.TOPIC_JOINT_STATES, c.TOPIC_NOMINAL_FORCE,
                                       c.TOPIC_ALLOCATION, c.TOPIC_FORCE_CMD, c.TOPIC_PROXY}
