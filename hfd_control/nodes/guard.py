"""Who may drive the machine: the command-path checks of plant_sim and the CiA 402 driver.

The topic contract has exactly one writer of ``/hfd/force_cmd`` (the saturation node) and one
owner of time (plant_sim or a hardware driver) per ROS domain. Any other node on the domain can
publish on the same topic, and DDS without security does not say who wrote a sample. What these
checks can and cannot see (docs/faults_and_security.md, "Threat model"):

* **a second writer** of ``/hfd/force_cmd``: every received command is taken only while the
  subscription has exactly one matched publisher (``get_publisher_count()``, 0.2 µs); DDS
  matches a writer before it delivers its first sample, so a sample of a second writer is seen
  with a count of 2 and refused. The identity of the one writer (its node name) is checked at
  start and on the watchdog ticks, at least every 50 ms (:data:`WRITER_RECHECK_S`; at once
  when the matched writer count changes): a writer that *replaces* the expected one after
  it left is caught there, not per sample — only message authentication
  (:mod:`hfd_control.nodes.auth`) proves each sample's origin;
* **a reset caller** that is not a configured operator: a reset is refused while any node other
  than the operators has a client of the reset service (the request itself does not say who
  sent it, so a foreign client blocks every reset until it leaves);
* **a second graph** on the same domain: another publisher of ``/clock`` or of the joint states
  at start-up.

Node names are not authenticated: a node can call itself ``saturation``. These checks stop the
careless (a forgotten ``ros2 topic pub``, a second run on the same domain), not an attacker.
"""
import time
from fnmatch import fnmatchcase
from typing import List, Optional, Sequence

from hfd_control.nodes import messages as m

#: The writer of /hfd/force_cmd in the lock-step graph.
DEFAULT_COMMAND_WRITER = 'saturation'
#: Node name(s) allowed to call /hfd/reset by default (``python -m hfd_control.nodes.operator``).
DEFAULT_RESET_OPERATORS = 'hfd_operator'


#: rmw's node name of an endpoint whose node is not discovered yet.
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
#: [s] the longest :meth:`CommandPathGuard.writer_problem` reuses a clean identity check while
#: the matched writer count stays the same. ``get_publishers_info_by_topic`` holds the
#: interpreter lock for 0.2-1.7 ms here (measured), and the CiA 402 driver's watchdog ticks every
#: 10 ms: its cycle thread lost that much every 10 ms. Below plant_sim's 50 ms tick, so the
#: plant still checks on every tick; the driver every 40-50 ms (the bound stated above).
WRITER_RECHECK_S = 0.04


def full_name(info) -> str:
    """``/namespace/name`` of a ``TopicEndpointInfo`` (``<unknown node>`` before discovery)."""
    if info.node_name == UNKNOWN_NODE:
        return '<unknown node>'
    ns = info.node_namespace.rstrip('/')
    return f'{ns}/{info.node_name}'


def _matches(info, patterns: Sequence[str]) -> bool:
    name = full_name(info)
    for p in patterns:
        if fnmatchcase(name if '/' in p else info.node_name, p):
            return True
    return False


def split_names(text: str) -> List[str]:
    """``'a, /ns/b'`` -> ``['a', '/ns/b']`` (node names or fnmatch patterns)."""
    return [t.strip() for t in text.split(',') if t.strip()]


class CommandPathGuard:
    """The checks of one time-owning node (``node``) on its force-command subscription ``sub``.

    ``writer``: node name (or ``/ns/name``, fnmatch pattern) of the one allowed writer of
    ``/hfd/force_cmd``; ``''`` = whichever single writer is there when the run starts.
    ``operators``: node names allowed to hold a client of the reset service.
    """

    def __init__(self, node, sub, writer: str = DEFAULT_COMMAND_WRITER,
                 operators: str = DEFAULT_RESET_OPERATORS,
                 reset_service: str = m.SERVICE_RESET) -> None:
        self.node = node
        self.sub = sub
        self.writer = writer
        self.operators = split_names(operators)
        self.reset_service = reset_service
        self.foreign_samples = 0
        self._gid: Optional[bytes] = None
        self._writers = sub.handle.get_publisher_count    # 0.2 µs, not the wrapper's 1 µs
        self._clean: Optional[tuple] = None     # (monotonic time, writer count) of a clean check

    # ---- the force command ----
    def sample_ok(self) -> bool:
        """Per sample: exactly one matched writer (else the sample is counted and refused)."""
        if self._writers() == 1:
            return True
        self.foreign_samples += 1
        return False

    def writers(self):
        return self.node.get_publishers_info_by_topic(m.TOPIC_FORCE_CMD)

    def writer_unidentified(self) -> bool:
        """True while a writer's node is not discovered yet (its name is unknown): the start
        waits for it, as for a missing endpoint."""
        return any(i.node_name == UNKNOWN_NODE for i in self.writers())

    def writer_problem(self) -> Optional[str]:
        """Why the writers of /hfd/force_cmd are not the one expected writer, or None.

        The first good check pins the writer's GID: a different endpoint later (the writer
        left and another took its place) is a problem even with the same node name. A clean
        result is reused for :data:`WRITER_RECHECK_S` while the matched writer count is the
        same (any change of the count checks again at once)."""
        count, now, clean = self._writers(), time.monotonic(), self._clean
        if clean is not None and clean[1] == count and now - clean[0] < WRITER_RECHECK_S:
            return None
        self._clean = None
        problem = self._writer_problem()
        if problem is None:
            self._clean = (now, count)
        return problem

    def _writer_problem(self) -> Optional[str]:
        infos = self.writers()
        names = ', '.join(sorted(full_name(i) for i in infos)) or 'none'
        expected = self.writer or 'one writer'
        if len(infos) > 1:
            return (f'{len(infos)} writers of {m.TOPIC_FORCE_CMD}: {names}; only {expected} '
                    f'may write it')
        if not infos:
            return None
        info = infos[0]
        if info.node_name == UNKNOWN_NODE:
            return None                     # not discovered yet; the count check still holds
        if self.writer and not _matches(info, [self.writer]):
            return (f'{m.TOPIC_FORCE_CMD} is written by {names}, not by the expected writer '
                    f'{self.writer} (parameter command_writer)')
        gid = bytes(info.endpoint_gid)
        if self._gid is None:
            self._gid = gid
        elif gid != self._gid:
            return (f'the writer of {m.TOPIC_FORCE_CMD} changed during the run (now {names}, '
                    f'a new endpoint)')
        return None

    # ---- reset ----
    def reset_problem(self) -> Optional[str]:
        """Why a reset must be refused now, or None."""
        topic = 'rq' + self.reset_service + 'Request'
        infos = self.node.get_publishers_info_by_topic(topic, no_mangle=True)
        foreign = sorted(full_name(i) for i in infos if not _matches(i, self.operators))
        if foreign:
            allowed = ', '.join(self.operators) or 'none'
            return (f'reset refused: {self.reset_service} has a client on {", ".join(foreign)}, '
                    f'not a configured operator (reset_operators: {allowed}); it is refused '
                    f'while such a client exists')
        return None

    # ---- another graph ----
    def other_graph(self, own_topics: Sequence[str]) -> Optional[str]:
        """Another time owner on the domain: more than this node's one publisher of any of
        ``own_topics`` (a second graph has a node of the same name, so count, not names)."""
        me = self.node.get_fully_qualified_name()
        for topic in own_topics:
            infos = self.node.get_publishers_info_by_topic(topic)
            if len(infos) > 1:
                names = sorted(full_name(i) for i in infos)
                return (f'another graph on this ROS domain: {topic} has {len(infos)} '
                        f'publishers ({", ".join(names)}; this node is {me}); give each run '
                        f'its own ROS_DOMAIN_ID')
        return None
