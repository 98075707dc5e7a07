"""The rclpy part of the topic contract: QoS profiles, and the codecs checked against rclpy.

The contract itself (topics, types, channel names, units, codecs, stamp rules) is
:mod:`hfd_control.contract`, which imports no ROS; it is re-exported here so that the nodes read
everything as ``messages.NAME``. On import, every JointState codec of the contract is checked
against ``rclpy.serialization``: a layout that rclpy would read differently stops the node.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from hfd_control.contract import (  # noqa: F401 - re-exported for the nodes
    ALLOCATION, ALLOCATION_NAMES, APPLIED, APPLIED_NAMES, CODECS, DISTURBANCE, DISTURBANCE_NAMES,
    FORCE, FORCE_NAMES, JOINT_NAMES, JOINT_STATES, NS_PER_S, PLAN, PROXY, PROXY_NAMES, REASONS,
    REFERENCE, REFERENCE_NAMES, SERVICE_ESTOP, SERVICE_RESET, TOPIC_ALLOCATION,
    TOPIC_ALLOCATION_APPLIED, TOPIC_CLOCK, TOPIC_DIAGNOSTICS, TOPIC_DISTURBANCE, TOPIC_DOCS,
    TOPIC_ESTOP, TOPIC_FORCE_CMD, TOPIC_JOINT_STATES, TOPIC_NOMINAL_FORCE, TOPIC_PLAN,
    TOPIC_PROXY,
    TOPIC_REFERENCE, TOPIC_RESET_AUTH, ClockCodec, JointStateCodec, NodeTime, StampGate,
    dt_to_ns, topic_docs)

#: QoS of every sampled topic: lock-step must lose nothing (docs/design_basis.md §4). KEEP_ALL
#: ignores the depth, but rmw_fastrtps clips the number of "new message" events it reports to the
#: EventsExecutor to the depth: with depth 1, two samples arriving together raised one event and
#: the second stayed untaken (the lock-step graph stalled). Hence a large depth.
SAMPLED_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: QoS of the writers of the sampled topics: KEEP_LAST, not KEEP_ALL. A KEEP_ALL writer keeps
#: every sample until each reliable reader has acknowledged it, so one reader that stops reading
#: (a suspended ``ros2 topic echo``, a second graph) fills its history and ``publish`` blocks,
#: then fails (rclpy ``RCLError`` after ~2.7 s at 10 kHz: plant_sim died). KEEP_LAST drops the
#: oldest sample for that reader instead (it loses samples, its gap is counted by stamp or
#: sequence number). Readers of the graph never fall behind by 1000 samples: in lock-step each
#: waits for the previous hop, and a lost sample would stall the run with an error, never change
#: it silently.
WRITER_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: QoS of the latched plan (/hfd/plan, both ends): published once; a reader that joins later
#: (the allocator started after the trajectory) still gets it.
PLAN_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: QoS of /hfd/diagnostics (low rate, a late subscriber needs no history).
DIAGNOSTICS_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)


def check_layout(codec: JointStateCodec) -> None:
    """Raise ``AssertionError`` if rclpy reads ``codec``'s bytes with other names or lengths."""
    n_position, n_velocity, n_effort = codec.counts
    back = deserialize_message(codec.encode(0, *[0.0] * codec.n_values), JointState)
    if (list(back.name) != codec.names or len(back.position) != n_position
            or len(back.velocity) != n_velocity or len(back.effort) != n_effort):
        raise AssertionError('JointState layout differs from rclpy serialization')


for _codec in set(CODECS.values()):
    check_layout(_codec)
