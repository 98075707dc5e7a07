"""The topic contract of hfd_control, in one table, with no ROS import (docs/design_basis.md §4).

Every node, the recorder and player, the offline bag writer and ``analyze`` read the facts of the
graph from here: topic and service names, message types (as ``pkg/msg/Type`` strings), the
channel names and units of each ``sensor_msgs/JointState`` topic, who publishes and who
subscribes in the lock-step graph (:data:`TOPICS`), the sample-stamp rules (:func:`dt_to_ns`,
:class:`StampGate`, :class:`NodeTime`, :data:`REASONS`) and the pure-Python CDR codecs of the
sampled topics (:class:`JointStateCodec`, :class:`ClockCodec`). ``hfd_control.nodes.messages``
adds the rclpy part (QoS profiles, a check of the codecs against rclpy's serialization).

Every sampled topic is a ``sensor_msgs/JointState`` with named channels, stamped with the sample
time ``k * dt`` [s]. Decoding checks the channel names, the array lengths and that every used
value is finite; a check gives ``None`` for a good message or a short reason (one of
:data:`REASONS`) that the node counts on ``/hfd/diagnostics``.

Import rule: this module imports the standard library only; ``hfd_control.bag``,
``hfd_control.analyze`` and the nodes import it, never the other way round.
"""
import struct
from math import isfinite
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple

# ---- topic and service names (absolute; /clock is global by ROS convention) ----
TOPIC_CLOCK = '/clock'
TOPIC_JOINT_STATES = '/hfd/joint_states'
TOPIC_REFERENCE = '/hfd/reference'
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
    """

    name: str
    msgtype: str
    publisher: str = ''
    subscribers: Tuple[str, ...] = ()
    names: Tuple[str, ...] = ()
    fields: Dict[str, Tuple[str, str]] = {}
    note: str = ''
    extra_readers: bool = False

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

#: Topic -> message type of every topic of the contract (the recorder's default).
CONTRACT_TOPICS: Dict[str, str] = {name: t.msgtype for name, t in TOPICS.items()}
#: Topics whose messages carry the sample stamp k*dt (every contract topic but diagnostics).
SAMPLED_TOPICS = frozenset(CONTRACT_TOPICS) - {TOPIC_DIAGNOSTICS}
#: One description per topic (type, channels, units) for the nodes' ``--help``.
TOPIC_DOCS = {name: t.doc() for name, t in TOPICS.items()}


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


def graph_matches(topics: Dict[str, Topic], nodes: Sequence[str]):
    """node status name -> (topic, matched subscribers it must report, + extra_subscribers?):
    the writer side of every hop must be matched before sample 0, or the first samples are
    lost."""
    return {status_name(node): tuple((name, len(t.subscribers), t.extra_readers)
                                     for name, t in topics.items() if t.publisher == node)
            for node in nodes}


def graph_topics(topics: Dict[str, Topic]):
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


def topic_docs(*topics: str):
    """``[(topic, description)]`` for ``--help``."""
    return [(t, TOPIC_DOCS[t]) for t in topics]


#: Reasons a message is dropped; each is a counter on /hfd/diagnostics.
REASONS = ('malformed', 'wrong_names', 'wrong_length', 'non_finite', 'out_of_order', 'stale',
           'future', 'off_grid')

NS_PER_S = 1_000_000_000

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_CDR_LE = b'\x00\x01'           # encapsulation: plain CDR, little endian
_ONE = _U32.pack(1)             # length of an empty string (its terminating NUL)


def dt_to_ns(dt: float) -> int:
    """Sample period [s] -> integer nanoseconds; raises if ``dt`` is not a whole number of ns."""
    dt_ns = round(dt * NS_PER_S)
    if dt_ns <= 0 or abs(dt_ns - dt * NS_PER_S) > 1e-3:
        raise ValueError(f'sample period must be a positive whole number of ns, got {dt!r} s')
    return dt_ns


def _align(p: int, n: int) -> int:
    """Offset ``p`` rounded up to a multiple of ``n`` relative to the CDR payload (byte 4)."""
    return p + (-(p - 4)) % n


class JointStateCodec:
    """Serialized ``sensor_msgs/JointState`` of one topic of the contract, in CDR, both ways.

    The nodes subscribe and publish the serialized bytes (rclpy ``raw=True`` and
    ``publish(bytes)``): a hop costs about half as much as with message objects, whose
    generated constructors import and allocate on every sample. The layout is the one
    ``rclpy.serialization.serialize_message`` writes (little-endian CDR, stamp, frame_id,
    name, position, velocity, effort; doubles 8-aligned from byte 4);
    ``hfd_control.nodes.messages`` checks it against rclpy when the nodes import it.

    ``n_position``, ``n_velocity``, ``n_effort`` are the lengths the topic uses (0 = unused: the
    field may be empty or hold one entry per name, and is not decoded).
    """

    def __init__(self, names: Sequence[str], n_position: int = 0, n_velocity: int = 0,
                 n_effort: int = 0) -> None:
        self.names = list(names)
        self.counts = (n_position, n_velocity, n_effort)
        self.n_values = n_position + n_velocity + n_effort
        segs = [(0, _U32.pack(len(self.names)))]
        off = 4
        for name in self.names:
            raw = name.encode() + b'\x00'
            off += (-off) % 4
            segs.append((off, _U32.pack(len(raw)) + raw))
            off += 4 + len(raw)
        self._name_segs = tuple(segs)
        self._names_len = off
        self._doubles = {n: struct.Struct(f'<{n}d') for n in set(self.counts) | {len(names)}}
        # one walk over the layout: the template of the exact CDR size with zero padding
        # (rclpy's own buffer carries uninitialised padding bytes and 4 bytes past the end,
        # which rosbags' reader rejects) and the offsets of the used fields' doubles
        o = _align(16 + 1, 4)
        # (offset, Struct) of each used field, in order
        self._write: List[Tuple[int, struct.Struct]] = []
        counts: List[Tuple[int, int]] = []
        p = o + self._names_len
        for n in self.counts:
            pad = _align(p, 4) - p
            counts.append((p + pad, n))
            p += pad + 4
            if n:
                pad = _align(p, 8) - p
                self._write.append((p + pad, self._doubles[n]))
                p += pad + 8 * n
        buf = bytearray(p)
        buf[0:4] = _CDR_LE + b'\x00\x00'  # encapsulation
        buf[12:17] = _ONE + b'\x00'        # frame_id: '' (length 1, NUL)
        for off, seg in segs:
            buf[o + off:o + off + len(seg)] = seg
        for at, n in counts:
            _U32.pack_into(buf, at, n)
        # the message as the template's constant segments between the used fields' doubles:
        # the encoder packs it in one call, the decoder's fast path compares each constant
        # segment at once and unpacks only the doubles (both without a copy of the template)
        tpl = bytes(buf)
        consts: List[Tuple[int, int, bytes]] = []      # (start, end, bytes) of each
        start = 12
        fmt_pack, fmt_vals = '<4siI', '<'
        for off, st in self._write:
            consts.append((start, off, tpl[start:off]))
            fmt_pack += f'{off - start}s{st.size // 8}d'
            fmt_vals += f'{off - start}x{st.size // 8}d'
            start = off + st.size
        self._tail = tpl[start:]
        if self._tail:
            fmt_pack += f'{len(self._tail)}s'
            consts.append((start, len(tpl), self._tail))
        self._hdr = tpl[:4]
        self._consts = tuple(consts)
        self._groups = tuple(st.size // 8 for _, st in self._write)
        self._pack = struct.Struct(fmt_pack).pack
        self._values = struct.Struct(fmt_vals).unpack_from
        self._one: Optional[bytes] = None  # the one group's constant prefix (no tail) or None
        if len(self._write) == 1 and not self._tail:
            self._one = consts[0][2]
        self._fast_len = len(tpl)
        #: (message, its decoded result) of the last good message (:meth:`decode`)
        self._last: Tuple[Any, Any] = (None, None)

    @classmethod
    def of(cls, topic: Topic) -> 'JointStateCodec':
        """The codec of a JointState topic of :data:`TOPICS`."""
        return cls(topic.names, *topic.counts())

    def encode(self, t_ns: int, *values: float) -> bytes:
        """Serialized message stamped ``t_ns`` [ns] with ``values`` (position, velocity, effort
        entries in order)."""
        sec, nsec = divmod(t_ns, NS_PER_S)
        if self._one is not None:
            return self._pack(self._hdr, sec, nsec, self._one, *values)
        args: List[Any] = [self._hdr, sec, nsec]
        i = 0
        for (_, _, const), n in zip(self._consts, self._groups):
            args.append(const)
            args.extend(values[i:i + n])
            i += n
        if self._tail:
            args.append(self._tail)
        return self._pack(*args)

    def decode(self, buf: bytes) -> Tuple[Optional[str], int, Tuple[float, ...]]:
        """``(reason, t_ns, values)`` of a serialized message; ``reason`` is ``None`` when the
        message is good, else one of :data:`REASONS` (``values`` is then empty)."""
        last = self._last
        if buf is last[0]:
            # the same message object again: the co-located readers of one sample get the
            # writer's bytes object itself (nodes/intra_process.py); bytes are immutable
            return last[1]
        if len(buf) == self._fast_len and buf[:2] == _CDR_LE:
            # fast path: the exact layout our publishers write (empty frame_id, our names,
            # the used lengths, zero padding); anything else takes the general path below
            for a, b, const in self._consts:
                if buf[a:b] != const:
                    break
            else:
                sec, nsec = _STAMP.unpack_from(buf, 4)
                t_ns = sec * NS_PER_S + nsec
                fast = self._values(buf, 12)
                for v in fast:
                    if not isfinite(v):
                        return 'non_finite', t_ns, ()
                out: Tuple[Optional[str], int, Tuple[float, ...]] = (None, t_ns, fast)
                self._last = (buf, out)     # one tuple: read and written atomically
                return out
        try:
            if buf[:2] != _CDR_LE:
                return 'malformed', 0, ()
            sec, nsec = _STAMP.unpack_from(buf, 4)
            t_ns = sec * NS_PER_S + nsec
            o = _align(16 + _U32.unpack_from(buf, 12)[0], 4)
            if len(buf) < o + self._names_len:
                return 'malformed', t_ns, ()
            for off, seg in self._name_segs:
                if buf[o + off:o + off + len(seg)] != seg:
                    return 'wrong_names', t_ns, ()
            p = o + self._names_len
            values: Tuple[float, ...] = ()
            n_names = len(self.names)
            for n in self.counts:
                p = _align(p, 4)
                count = _U32.unpack_from(buf, p)[0]
                p += 4
                if count != n and (n or count not in (0, n_names)):
                    return 'wrong_length', t_ns, ()
                if count:
                    p = _align(p, 8)
                    if n:
                        values += self._doubles[n].unpack_from(buf, p)
                    p += 8 * count
            if p > len(buf):
                return 'malformed', t_ns, ()
        except (struct.error, IndexError):
            return 'malformed', 0, ()
        for v in values:
            if not isfinite(v):
                return 'non_finite', t_ns, ()
        return None, t_ns, values


class ClockCodec:
    """Serialized ``rosgraph_msgs/Clock`` (CDR: stamp only)."""

    _pack = struct.Struct('<4siI').pack      # encapsulation, sec, nanosec
    _hdr = _CDR_LE + b'\x00\x00'

    def encode(self, t_ns: int) -> bytes:
        """Serialized clock message at ``t_ns`` [ns]."""
        sec, nsec = divmod(t_ns, NS_PER_S)
        return self._pack(self._hdr, sec, nsec)

    @staticmethod
    def decode(buf: bytes) -> Tuple[Optional[str], int]:
        """``(reason, t_ns)`` of a serialized clock message."""
        if len(buf) < 12 or buf[:2] != _CDR_LE:
            return 'malformed', 0
        sec, nsec = _STAMP.unpack_from(buf, 4)
        return None, sec * NS_PER_S + nsec


#: Codecs of the sampled topics.
JOINT_STATES = JointStateCodec.of(TOPICS[TOPIC_JOINT_STATES])     # z1, z2 [m], dz1, dz2 [m/s]
REFERENCE = JointStateCodec.of(TOPICS[TOPIC_REFERENCE])   # y_d [m], v_d [m/s], a_d [m/s^2]
FORCE = JointStateCodec.of(TOPICS[TOPIC_FORCE_CMD])       # u1, u2 (or u0_1, u0_2) [N]
ALLOCATION = JointStateCodec.of(TOPICS[TOPIC_ALLOCATION])          # v [N]
APPLIED = JointStateCodec.of(TOPICS[TOPIC_ALLOCATION_APPLIED])     # v_hat [N]
PROXY = JointStateCodec.of(TOPICS[TOPIC_PROXY])                    # u_D0, u_D [sqrt(W)]
DISTURBANCE = JointStateCodec.of(TOPICS[TOPIC_DISTURBANCE])        # d [N]
#: Topic -> its codec, for every JointState topic of the contract.
CODECS: Dict[str, JointStateCodec] = {
    TOPIC_JOINT_STATES: JOINT_STATES, TOPIC_REFERENCE: REFERENCE, TOPIC_NOMINAL_FORCE: FORCE,
    TOPIC_ALLOCATION: ALLOCATION, TOPIC_FORCE_CMD: FORCE, TOPIC_ALLOCATION_APPLIED: APPLIED,
    TOPIC_PROXY: PROXY, TOPIC_DISTURBANCE: DISTURBANCE}


class StampGate:
    """Stamp checks of one subscription against its own history and the node's time.

    A stamp ``t`` [ns] is dropped as

    * ``out_of_order`` if ``t`` is not later than the last accepted stamp on this topic,
    * ``stale`` if ``t < now - max_age``, ``future`` if ``t > now + max_lead``, where ``now`` is
      the newest stamp the node accepted on any input (:class:`NodeTime`),
    * ``off_grid`` (lock-step only) if ``t`` is not a whole number of sample periods.
    """

    __slots__ = ('clock', 'last_ns', 'grid_ns')

    def __init__(self, clock: 'NodeTime', grid_ns: int = 0) -> None:
        self.clock = clock
        self.last_ns: Optional[int] = None
        self.grid_ns = grid_ns

    def check(self, t_ns: int) -> Optional[str]:
        """Reason to drop a message stamped ``t_ns``, or ``None`` (then the stamp is taken)."""
        last = self.last_ns
        if last is not None and t_ns <= last:
            return 'out_of_order'
        clock = self.clock
        now = clock.now_ns
        if now is not None:
            if t_ns < now - clock.max_age_ns:
                return 'stale'
            if t_ns > now + clock.max_lead_ns:
                return 'future'
        if self.grid_ns and t_ns % self.grid_ns:
            return 'off_grid'
        self.last_ns = t_ns
        if now is None or t_ns > now:
            clock.now_ns = t_ns
        return None


class NodeTime:
    """The node's notion of time: the newest accepted input stamp [ns], with age/lead limits."""

    __slots__ = ('now_ns', 'max_age_ns', 'max_lead_ns')

    def __init__(self, max_age_s: float, max_lead_s: float) -> None:
        self.now_ns: Optional[int] = None
        self.set_limits(max_age_s, max_lead_s)

    def set_limits(self, max_age_s: float, max_lead_s: float) -> None:
        """Set the stale [s] and future [s] limits."""
        self.max_age_ns = round(max_age_s * NS_PER_S)
        self.max_lead_ns = round(max_lead_s * NS_PER_S)


# ---- a generic over-actuated LTI plant (plant.kind: lti, thesis §4.4) ----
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
