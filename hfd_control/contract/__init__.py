"""The topic contract of hfd_control, with no ROS import (docs/design_basis.md §4).

Every node, the recorder and player, the offline bag writer and the read-back of runs take the
facts of the graph from here. One module per job:

* :mod:`~hfd_control.contract.topics`: topic and service names, message types (as
  ``pkg/msg/Type`` strings), the channel names and units of each ``sensor_msgs/JointState``
  topic, who publishes and who subscribes in the lock-step graph (:data:`TOPICS`), and what is
  derived from that table (the recorder's topics, the plant's start-up checks, ``--help`` lines);
* :mod:`~hfd_control.contract.stamps`: the sample-stamp rules (:func:`dt_to_ns`,
  :class:`StampGate`, :class:`NodeTime`) and the reasons a message is dropped (:data:`REASONS`);
* :mod:`~hfd_control.contract.codec`: the pure-Python CDR codecs of the sampled topics
  (:class:`JointStateCodec`, :class:`ClockCodec`, one instance per topic in :data:`CODECS`);
* :mod:`~hfd_control.contract.lti`: the same table and codecs for a generic LTI plant
  (``plant.kind: lti``), channels named from the scenario.

Every public name of the four modules is re-exported here (:data:`__all__`), so callers write
``from hfd_control.contract import TOPICS``. ``hfd_control.nodes.messages`` adds the rclpy part
(QoS profiles, a check of the codecs against rclpy's serialization).

Import rule: the standard library only, and inside the package only downwards (``stamps`` and
``topics`` import nothing of it, ``codec`` those two, ``lti`` ``topics`` and ``codec``). Never
rclpy, a message package, numpy or the rest of ``hfd_control``: ``hfd_control.bag``, the runs
and the nodes import the contract, never the other way round (``test/test_layers.py``;
``test/bag/test_bag_has_no_ros.py`` runs it in a Python without ROS).
"""
from hfd_control.contract.codec import (
    ALLOCATION, APPLIED, CODECS, DISTURBANCE, FORCE, JOINT_STATES, PLAN, PROXY, REFERENCE,
    ClockCodec, JointStateCodec, PlanCodec)
from hfd_control.contract.lti import (
    LTI_CHANNELS, LTI_EXTRA_TOPICS, LTI_GRAPH_MATCHES, LTI_GRAPH_NODES, LTI_GRAPH_TOPICS,
    LTI_TOPICS, lti_codecs)
from hfd_control.contract.stamps import NS_PER_S, REASONS, NodeTime, StampGate, dt_to_ns
from hfd_control.contract.topics import (
    ALLOCATION_NAMES, APPLIED_NAMES, CLOCK_TYPE, CONTRACT_TOPICS, DIAGNOSTICS_TYPE,
    DISTURBANCE_NAMES, EXTRA_TOPICS, FIELDS, FORCE_NAMES, GRAPH_MATCHES, GRAPH_NODES, GRAPH_TOPICS,
    JOINT_NAMES, JOINT_STATE_TYPE, PLANT, PROXY_NAMES, REFERENCE_NAMES, SAMPLED_TOPICS,
    SERVICE_ESTOP, SERVICE_RESET, TOPICS, TOPIC_ALLOCATION, TOPIC_ALLOCATION_APPLIED, TOPIC_CLOCK,
    TOPIC_DIAGNOSTICS, TOPIC_DISTURBANCE, TOPIC_DOCS, TOPIC_ESTOP, TOPIC_FORCE_CMD,
    TOPIC_JOINT_STATES, TOPIC_NOMINAL_FORCE, TOPIC_PLAN, TOPIC_PROXY, TOPIC_REFERENCE,
    TOPIC_RESET_AUTH, Topic, extra_topics, graph_matches, graph_topics, parse_status, status_name,
    topic_docs)

#: Every public name of the package's modules (test/test_contract_package.py checks it).
__all__ = [
    # topics
    'ALLOCATION_NAMES', 'APPLIED_NAMES', 'CLOCK_TYPE', 'CONTRACT_TOPICS', 'DIAGNOSTICS_TYPE',
    'DISTURBANCE_NAMES', 'EXTRA_TOPICS', 'FIELDS', 'FORCE_NAMES', 'GRAPH_MATCHES',
    'GRAPH_NODES', 'GRAPH_TOPICS', 'JOINT_NAMES', 'JOINT_STATE_TYPE', 'PLANT', 'PROXY_NAMES',
    'REFERENCE_NAMES', 'SAMPLED_TOPICS', 'SERVICE_ESTOP', 'SERVICE_RESET', 'TOPICS',
    'TOPIC_ALLOCATION', 'TOPIC_ALLOCATION_APPLIED', 'TOPIC_CLOCK', 'TOPIC_DIAGNOSTICS',
    'TOPIC_DISTURBANCE', 'TOPIC_DOCS', 'TOPIC_ESTOP', 'TOPIC_FORCE_CMD', 'TOPIC_JOINT_STATES',
    'TOPIC_NOMINAL_FORCE', 'TOPIC_PLAN', 'TOPIC_PROXY', 'TOPIC_REFERENCE', 'TOPIC_RESET_AUTH',
    'Topic',
    'extra_topics', 'graph_matches', 'graph_topics', 'parse_status', 'status_name',
    'topic_docs',
    # stamps
    'NS_PER_S', 'REASONS', 'NodeTime', 'StampGate', 'dt_to_ns',
    # codec
    'ALLOCATION', 'APPLIED', 'CODECS', 'DISTURBANCE', 'FORCE', 'JOINT_STATES', 'PLAN',
    'PROXY', 'REFERENCE', 'ClockCodec', 'JointStateCodec', 'PlanCodec',
    # lti
    'LTI_CHANNELS', 'LTI_EXTRA_TOPICS', 'LTI_GRAPH_MATCHES', 'LTI_GRAPH_NODES',
    'LTI_GRAPH_TOPICS', 'LTI_TOPICS', 'lti_codecs',
]
