"""The topic contract of the lock-step graph of a generic LTI plant (``plant.kind: lti``).

The topics are the HFD's (:mod:`hfd_control.nodes.messages`); their ``JointState`` channels are
named from the scenario (:func:`hfd_control.core.mimo.loop.channel_names`) and hold as many
values as the plant has inputs or outputs:

* ``/hfd/joint_states``: position ``[y1..ym]`` — the plant output y[k];
* ``/hfd/nominal_force``: effort ``[u1..un]`` — the LQG's u0[k];
* ``/hfd/allocation``: effort ``[u1..un]`` — the allocator's Δu[k];
* ``/hfd/force_cmd``: effort ``[u1..un]`` — u[k] = u0[k] + Δu[k];
* ``/hfd/proxy``: effort ``[u_D1..u_Dr]`` — the proxy u_D[k] [√W] (PB);
* ``/hfd/disturbance``: effort ``[d]`` — d[k].
"""
from typing import NamedTuple

from hfd_control.nodes import messages as m

#: The name of the one disturbance channel.
DISTURBANCE_NAME = 'd'


class LtiCodecs(NamedTuple):
    """One codec per sampled topic of the LTI graph (``encode(t_ns, *values)``, ``decode``)."""

    output: m.JointStateCodec        # /hfd/joint_states
    nominal: m.JointStateCodec       # /hfd/nominal_force
    allocation: m.JointStateCodec    # /hfd/allocation
    command: m.JointStateCodec       # /hfd/force_cmd
    proxy: m.JointStateCodec         # /hfd/proxy
    disturbance: m.JointStateCodec   # /hfd/disturbance


def lti_codecs(channels) -> LtiCodecs:
    """Codecs for ``channels`` (:class:`hfd_control.core.mimo.loop.Channels`)."""
    n_u = len(channels.inputs)

    def inputs():
        return m.JointStateCodec(channels.inputs, 0, 0, n_u)

    return LtiCodecs(output=m.JointStateCodec(channels.outputs, len(channels.outputs), 0, 0),
                     nominal=inputs(), allocation=inputs(), command=inputs(),
                     proxy=m.JointStateCodec(channels.proxy, 0, 0, len(channels.proxy)),
                     disturbance=m.JointStateCodec([DISTURBANCE_NAME], 0, 0, 1))


#: Topic descriptions for the LTI nodes' ``--help`` and docstrings.
TOPIC_DOCS = {
    m.TOPIC_JOINT_STATES: 'sensor_msgs/JointState [y1..ym]: position y (plant output)',
    m.TOPIC_NOMINAL_FORCE: 'sensor_msgs/JointState [u1..un]: effort u0 (LQG)',
    m.TOPIC_ALLOCATION: 'sensor_msgs/JointState [u1..un]: effort du (allocator)',
    m.TOPIC_FORCE_CMD: 'sensor_msgs/JointState [u1..un]: effort u = u0 + du',
    m.TOPIC_PROXY: 'sensor_msgs/JointState [u_D1..u_Dr]: effort u_D [sqrt(W)]',
    m.TOPIC_DISTURBANCE: 'sensor_msgs/JointState [d]: effort d',
}
