"""Topics of the contract: names, message types, channels and units, and who writes and reads.

The facts of the lock-step graph of the feed drive in one table (:data:`TOPICS`), with what is
derived from it: the recorder's topic list (:data:`CONTRACT_TOPICS`, :data:`SAMPLED_TOPICS`), the
plant's start-up checks (:data:`GRAPH_MATCHES`, :data:`GRAPH_TOPICS`, :data:`EXTRA_TOPICS`), the
nodes' ``--help`` lines (:data:`TOPIC_DOCS`, :func:`topic_docs`) and the names of the nodes'
statuses on ``/hfd/diagnostics`` (:func:`status_name`). Message types are ``pkg/msg/Type``
strings: nothing here needs the message classes.

Import rule: the standard library only, and no other module of :mod:`hfd_control.contract`
(``codec`` and ``lti`` build on this one). Never rclpy, a message package, numpy or the rest of
``hfd_control`` (``test/test_layers.py`` and ``test/bag/test_bag_has_no_ros.py`` check it).
"""
from typing import Any, Dict, List, NamedTuple, Sequence, Tuple

# ---- topic and service names (absolute; /clock is global by ROS convention) ----
TOPIC_CLOCK = '/clock'
TOPIC_JOINT_STATES = '/hfd/joint_states'
TOPIC_REFERENCE = '/hfd/reference'
TOPIC_PLAN = '/hfd/plan'                # the whole planned move, once, latched
TOPIC_NOMINAL_FORCE = '/hfd/nominal_force'
TOPIC_ALLOCATION = '/hfd/allocation'
TOPIC_FORCE_CMD = '/hfd/force_cmd'
TOPIC_ALLOCATION_APPLIED = '/hfd/allocation_applied'
TOPIC_PROXY = '/hfd/proxy'
TOPIC_DISTURBANCE = '/hfd/disturbance'
TOPIC_DIAGNOSTICS = '/hfd/diagnostics'
TOPIC_ESTOP = '/hfd/estop'              # std_msgs/Bool into cia402_driver (True = pressed)
TOPIC_RESET_AUTH = '/hfd/reset_auth'    # std_msgs/String: signed reset token (nodes.auth)
SERVICE_ESTOP = '/hfd/estop'            # std_srvs/Trigger of cia402_driver
SERVICE_RESET = '/hfd/reset'            # std_srvs/Trigger of cia402_driver (faults latch)

# ---- message types ----
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'

# ---- channel names of each JointState topic ----
JOINT_NAMES = ['screw', 'table']                  # position [z1, z2] [m], velocity [m/s]
REFERENCE_NAMES = ['table']                       # y_d [m], v_d [m/s], effort = a_d [m/s^2]
FORCE_NAMES = ['screw_drive', 'linear_motor']     # effort [u1, u2] or [u0_1, u0_2] [N]
ALLOCATION_NAMES = ['v']                          # effort [v] [N]
APPLIED_NAMES = ['v_applied']                     # effort [v_hat] [N]
PROXY_NAMES = ['u_D0', 'u_D']                     # effort [u_D0, u_D] [sqrt(W)]
DISTURBANCE_NAMES = ['table']                     # effort [d] [N]

#: JointState fields in message order.
FIELDS = ('position', 'velocity', 'effort')
#: The plant (or the CiA 402 driver that replaces it), publisher of the sampled plant topics.
PLANT = 'plant_sim'
#: Nodes of the lock-step graph besides the plant, in the order of a sample.
GRAPH_NODES = ('trajectory', 'controller', 'allocator', 'saturation')


class Topic(NamedTuple):
    """One topic of the contract.

    ``fields`` maps each used JointState field to ``(symbol, unit)``: the field then holds one
    value per channel name (``symbol`` may be empty). ``subscribers`` are the readers in the
    lock-step graph the plant waits for before sample 0 (the optimal allocator reads
    ``/hfd/joint_states`` too, :func:`hfd_sim.plant_node.state_readers`); ``extra_readers``
    marks the topics recorders and probes read (the plant's ``extra_subscribers``).
    ``latched``: published once, transient-local (``/hfd/plan``): not a sampled topic, not
    recorded (:data:`CONTRACT_TOPICS`) and not in the plant's start-up checks.
    """

    name: str
    msgtype: str
    publisher: str = ''
    subscribers: Tuple[str, ...] = ()
    names: Tuple[str, ...] = ()
    fields: Dict[str, Tuple[str, str]] = {}
    note: str = ''
    extra_readers: bool = False
    latched: bool = False

    def counts(self) -> Tuple[int, int, int]:
        """Values per JointState field (position, velocity, effort); 0 = unused."""
        n = len(self.names)
        p, v, e = (n if f in self.fields else 0 for f in FIELDS)
        return p, v, e

    def doc(self) -> str:
        """One line for the nodes' ``--help``: type, channels, fields and units."""
        text = self.msgtype.replace('/msg/', '/')
        if self.names:
            text += f' [{", ".join(self.names)}]'
        parts = [f'{f} {sym} [{unit}]' if sym else f'{f} [{unit}]'
                 for f, (sym, unit) in self.fields.items()]
        if parts:
            text += ': ' + ', '.join(parts) + (f' ({self.note})' if self.note else '')
        elif self.note:
            text += f': {self.note}'
        return text


_JS = JOINT_STATE_TYPE
#: The contract, one row per topic (the recorder subscribes them in this order).
TOPICS: Dict[str, Topic] = {t.name: t for t in (
    Topic(TOPIC_CLOCK, CLOCK_TYPE, PLANT, ('trajectory',), note='simulated time k*dt'),
    Topic(TOPIC_JOINT_STATES, _JS, PLANT, ('controller',), tuple(JOINT_NAMES),
          {'position': ('', 'm'), 'velocity': ('', 'm/s')}, extra_readers=True),
    Topic(TOPIC_REFERENCE, _JS, 'trajectory', ('controller',), tuple(REFERENCE_NAMES),
          {'position': ('y_d', 'm'), 'velocity': ('v_d', 'm/s'), 'effort': ('a_d', 'm/s^2')},
          extra_readers=True),
    Topic(TOPIC_PLAN, _JS, 'trajectory', (), tuple(REFERENCE_NAMES),
          {'position': ('y_d', 'm'), 'velocity': ('v_d', 'm/s'), 'effort': ('a_d', 'm/s^2')},
          note='one value per sample of the whole move, once, transient-local; stamp = its '
               'sample 0, frame_id dt_ns=<sample period in ns>; read by the optimal allocator '
               'with allocator.optimal.plan topic', latched=True),
    Topic(TOPIC_NOMINAL_FORCE, _JS, 'controller', ('saturation', 'allocator'),
          tuple(FORCE_NAMES), {'effort': ('u0', 'N')}, extra_readers=True),
    Topic(TOPIC_ALLOCATION, _JS, 'allocator', ('saturation',), tuple(ALLOCATION_NAMES),
          {'effort': ('v', 'N')}),
    Topic(TOPIC_FORCE_CMD, _JS, 'saturation', (PLANT, 'allocator'), tuple(FORCE_NAMES),
          {'effort': ('u', 'N')}, extra_readers=True),
    Topic(TOPIC_ALLOCATION_APPLIED, _JS, 'saturation', ('allocator',), tuple(APPLIED_NAMES),
          {'effort': ('', 'N')}),
    Topic(TOPIC_PROXY, _JS, 'allocator', (), tuple(PROXY_NAMES), {'effort': ('', 'sqrt(W)')},
          extra_readers=True),
    Topic(TOPIC_DISTURBANCE, _JS, PLANT, (), tuple(DISTURBANCE_NAMES), {'effort': ('d', 'N')},
          note='simulated cut force'),
    Topic(TOPIC_DIAGNOSTICS, DIAGNOSTICS_TYPE, 'every node'),
)}

#: Topic -> message type of every topic of the contract but the latched plan (the recorder's
#: default).
CONTRACT_TOPICS: Dict[str, str] = {name: t.msgtype for name, t in TOPICS.items()
                                   if not t.latched}
#: Topics whose messages carry the sample stamp k*dt (every contract topic but diagnostics).
SAMPLED_TOPICS = frozenset(CONTRACT_TOPICS) - {TOPIC_DIAGNOSTICS}
#: One description per topic (type, channels, units) for the nodes' ``--help``.
TOPIC_DOCS = {name: t.doc() for name, t in TOPICS.items()}


def topic_docs(*topics: str) -> List[Tuple[str, str]]:
    """``[(topic, description)]`` for ``--help``."""
    return [(t, TOPIC_DOCS[t]) for t in topics]


def status_name(node: str) -> str:
    """Name of ``node``'s ``DiagnosticStatus`` on ``/hfd/diagnostics`` (``hfd/<node>``)."""
    return f'hfd/{node}'


def parse_status(status: Any) -> Dict[str, str]:
    """``KeyValue`` list of a ``DiagnosticStatus`` as a dict (for tests and tools)."""
    return {kv.key: kv.value for kv in status.values}


# ---- the lock-step graph, as the plant checks it before sample 0 ----
def extra_topics(topics: Dict[str, Topic]) -> Tuple[str, ...]:
    """Topics of ``topics`` that recorders and probes (``extra_subscribers``) subscribe to."""
    return tuple(name for name, t in topics.items() if t.extra_readers)


def graph_matches(topics: Dict[str, Topic],
                  nodes: Sequence[str]) -> Dict[str, Tuple[Tuple[str, int, bool], ...]]:
    """node status name -> (topic, matched subscribers it must report, + extra_subscribers?):
    the writer side of every hop must be matched before sample 0, or the first samples are
    lost."""
    return {status_name(node): tuple((name, len(t.subscribers), t.extra_readers)
                                     for name, t in topics.items()
                                     if t.publisher == node and not t.latched)
            for node in nodes}


def graph_topics(topics: Dict[str, Topic]) -> Tuple[Tuple[str, int, int, str], ...]:
    """(topic, min publishers, min subscribers, who) - the endpoints the lock-step graph needs;
    the plant's own topics name only their readers."""
    return tuple((name, 1, len(t.subscribers),
                  ', '.join(t.subscribers) if t.publisher == PLANT
                  else f'{t.publisher} -> {", ".join(t.subscribers)}')
                 for name, t in topics.items() if t.subscribers)


#: :func:`extra_topics`, :func:`graph_matches` and :func:`graph_topics` of :data:`TOPICS`.
EXTRA_TOPICS = extra_topics(TOPICS)
GRAPH_MATCHES = graph_matches(TOPICS, GRAPH_NODES)
GRAPH_TOPICS = graph_topics(TOPICS)
