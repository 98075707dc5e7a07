"""The topic contract of a generic over-actuated LTI plant (``plant.kind: lti``, thesis §4.4).

The same topics as the feed drive's graph (:mod:`hfd_control.contract.topics`) with fewer nodes
(plant, LQG controller, allocator): :data:`LTI_TOPICS` and what the plant checks before sample 0
(:data:`LTI_GRAPH_MATCHES`, :data:`LTI_GRAPH_TOPICS`, :data:`LTI_EXTRA_TOPICS`). The channel
names come from the scenario, so the codecs are built per run (:func:`lti_codecs`).

Import rule: the standard library and :mod:`hfd_control.contract.topics` /
:mod:`~hfd_control.contract.codec` only. Never rclpy, a message package, numpy or the rest of
``hfd_control`` (``channels`` is any object with ``inputs``, ``outputs`` and ``proxy``: the core's
``core.mimo.loop.Channels`` is not imported).
"""
from typing import Any, Dict

from hfd_control.contract.codec import JointStateCodec
from hfd_control.contract.topics import (
    CLOCK_TYPE, DIAGNOSTICS_TYPE, JOINT_STATE_TYPE, PLANT, TOPIC_ALLOCATION, TOPIC_CLOCK,
    TOPIC_DIAGNOSTICS, TOPIC_DISTURBANCE, TOPIC_FORCE_CMD, TOPIC_JOINT_STATES,
    TOPIC_NOMINAL_FORCE, TOPIC_PROXY, Topic, extra_topics, graph_matches, graph_topics)

_JS = JOINT_STATE_TYPE
#: Nodes of the lock-step graph of an lti plant besides the plant: plant_sim publishes y[k],
#: the controller (LQG) u0[k], the allocator u[k] = u0[k] + Δu[k] (hfd_control.nodes.lti).
LTI_GRAPH_NODES = ('controller', 'allocator')
#: The graph's topics (the HFD's names); the channel names come from the scenario
#: (:data:`LTI_CHANNELS`, ``core.mimo.loop.channel_names``), the units are the plant's.
LTI_TOPICS: Dict[str, Topic] = {t.name: t for t in (
    Topic(TOPIC_CLOCK, CLOCK_TYPE, PLANT, note='simulated time k*dt'),
    Topic(TOPIC_JOINT_STATES, _JS, PLANT, ('controller',),
          fields={'position': ('y', 'plant output')}, note='channels y1..ym', extra_readers=True),
    Topic(TOPIC_NOMINAL_FORCE, _JS, 'controller', ('allocator',),
          fields={'effort': ('u0', 'plant input')}, note='channels u1..un', extra_readers=True),
    Topic(TOPIC_ALLOCATION, _JS, 'allocator', (), fields={'effort': ('du', 'plant input')},
          note='channels u1..un', extra_readers=True),
    Topic(TOPIC_FORCE_CMD, _JS, 'allocator', (PLANT,),
          fields={'effort': ('u = u0 + du', 'plant input')}, note='channels u1..un',
          extra_readers=True),
    Topic(TOPIC_PROXY, _JS, 'allocator', (), fields={'effort': ('u_D', 'sqrt(W)')},
          note='channels u_D1..u_Dr, PB only', extra_readers=True),
    Topic(TOPIC_DISTURBANCE, _JS, PLANT, (), ('d',), {'effort': ('d', 'disturbance input')}),
    Topic(TOPIC_DIAGNOSTICS, DIAGNOSTICS_TYPE, 'every node'),
)}
#: JointState topic -> the scenario's channel set its names come from (a field of
#: ``core.mimo.loop.Channels``); the disturbance has the fixed name ``d``.
LTI_CHANNELS = {TOPIC_JOINT_STATES: 'outputs', TOPIC_NOMINAL_FORCE: 'inputs',
                TOPIC_ALLOCATION: 'inputs', TOPIC_FORCE_CMD: 'inputs', TOPIC_PROXY: 'proxy'}
#: :func:`extra_topics`, :func:`graph_matches` and :func:`graph_topics` of :data:`LTI_TOPICS`.
LTI_EXTRA_TOPICS = extra_topics(LTI_TOPICS)
LTI_GRAPH_MATCHES = graph_matches(LTI_TOPICS, LTI_GRAPH_NODES)
LTI_GRAPH_TOPICS = graph_topics(LTI_TOPICS)


def lti_codecs(channels: Any) -> Dict[str, JointStateCodec]:
    """Topic -> codec of every JointState topic of :data:`LTI_TOPICS`, its channels named from
    ``channels`` (``core.mimo.loop.Channels``: ``inputs``, ``outputs``, ``proxy``)."""
    out = {}
    for name, t in LTI_TOPICS.items():
        if t.msgtype == JOINT_STATE_TYPE:
            names = tuple(getattr(channels, LTI_CHANNELS[name])) if name in LTI_CHANNELS \
                else t.names
            out[name] = JointStateCodec.of(t._replace(names=names))
    return out
