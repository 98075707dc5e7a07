"""Message conversion and validation for the hfd_control topic contract (pure functions).

Every sampled topic is a ``sensor_msgs/JointState`` with named channels, stamped with the sample
time ``k * dt`` [s]. The nodes move serialized CDR bytes (:class:`JointStateCodec`,
:class:`ClockCodec`): encoding writes the stamp and the values into a pre-built message, decoding
checks the channel names, the array lengths and that every used value is finite. rclpy only
checks fields when ``ROS_PYTHON_CHECK_FIELDS=1``; here every received message is checked before a
value reaches a core block, and :class:`StampGate` checks its stamp.

A check gives ``None`` for a good message or a short reason (one of :data:`REASONS`) that the
node counts on ``/hfd/diagnostics``.
"""
import operator
import struct
from math import isfinite
from typing import Optional, Sequence, Tuple

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

# ---- topic names (absolute; /clock is global by ROS convention) ----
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

#: One description per topic (type, channels, units) for the nodes' ``--help``.
TOPIC_DOCS = {
    TOPIC_CLOCK: 'rosgraph_msgs/Clock: simulated time k*dt',
    TOPIC_JOINT_STATES: 'sensor_msgs/JointState [screw, table]: position [m], velocity [m/s]',
    TOPIC_REFERENCE: 'sensor_msgs/JointState [table]: position y_d [m], velocity v_d [m/s], '
                     'effort a_d [m/s^2]',
    TOPIC_NOMINAL_FORCE: 'sensor_msgs/JointState [screw_drive, linear_motor]: effort u0 [N]',
    TOPIC_ALLOCATION: 'sensor_msgs/JointState [v]: effort v [N]',
    TOPIC_FORCE_CMD: 'sensor_msgs/JointState [screw_drive, linear_motor]: effort u [N]',
    TOPIC_ALLOCATION_APPLIED: 'sensor_msgs/JointState [v_applied]: effort [N]',
    TOPIC_PROXY: 'sensor_msgs/JointState [u_D0, u_D]: effort [sqrt(W)]',
    TOPIC_DISTURBANCE: 'sensor_msgs/JointState [table]: effort d [N] (simulated cut force)',
    TOPIC_DIAGNOSTICS: 'diagnostic_msgs/DiagnosticArray',
}


def topic_docs(*topics: str):
    """``[(topic, description)]`` for ``--help``."""
    return [(t, TOPIC_DOCS[t]) for t in topics]


# ---- channel names of each topic ----
JOINT_NAMES = ['screw', 'table']                  # position [z1, z2] [m], velocity [m/s]
REFERENCE_NAMES = ['table']                       # y_d [m], v_d [m/s], effort = a_d [m/s^2]
FORCE_NAMES = ['screw_drive', 'linear_motor']     # effort [u1, u2] or [u0_1, u0_2] [N]
ALLOCATION_NAMES = ['v']                          # effort [v] [N]
APPLIED_NAMES = ['v_applied']                     # effort [v_hat] [N]
PROXY_NAMES = ['u_D0', 'u_D']                     # effort [u_D0, u_D] [sqrt(W)]
DISTURBANCE_NAMES = ['table']                     # effort [d] [N]

#: Reasons a message is dropped; each is a counter on /hfd/diagnostics.
REASONS = ('malformed', 'wrong_names', 'wrong_length', 'non_finite', 'out_of_order', 'stale',
           'future', 'off_grid')

#: QoS of every sampled topic: lock-step must lose nothing (SPEC §4). KEEP_ALL ignores the
#: depth, but rmw_fastrtps clips the number of "new message" events it reports to the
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
#: QoS of /hfd/diagnostics (low rate, a late subscriber needs no history).
DIAGNOSTICS_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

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
    name, position, velocity, effort; doubles 8-aligned from byte 4).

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
        # which rosbags' reader rejects), the encoder's write offsets and the decoder's format
        o = _align(16 + 1, 4)
        self._write = []                   # (offset, Struct) of each used field, in order
        counts, p = [], o + self._names_len
        self._fast_off = p
        fmt, idx, count_idx, value_idx = '<', 0, [], []
        for n in self.counts:
            pad = _align(p, 4) - p
            counts.append((p + pad, n))
            fmt += 'x' * pad + 'I'
            p += pad + 4
            count_idx.append(idx)
            idx += 1
            if n:
                pad = _align(p, 8) - p
                self._write.append((p + pad, self._doubles[n]))
                fmt += 'x' * pad + 'd' * n
                p += pad + 8 * n
                value_idx += range(idx, idx + n)
                idx += n
        buf = bytearray(p)
        buf[0:4] = _CDR_LE + b'\x00\x00'  # encapsulation
        buf[12:17] = _ONE + b'\x00'        # frame_id: '' (length 1, NUL)
        for off, seg in segs:
            buf[o + off:o + off + len(seg)] = seg
        for at, n in counts:
            _U32.pack_into(buf, at, n)
        from rclpy.serialization import deserialize_message
        back = deserialize_message(bytes(buf), JointState)
        if (list(back.name) != self.names or len(back.position) != n_position
                or len(back.velocity) != n_velocity or len(back.effort) != n_effort):
            raise AssertionError('JointState layout differs from rclpy serialization')
        self._buf = buf
        # fast path: the exact layout our publishers write (empty frame_id, used lengths)
        self._fast_len = len(self._buf)
        self._fast_names = tuple((o + off, o + off + len(seg), seg) for off, seg in segs)
        self._fast = struct.Struct(fmt)
        self._fast_counts = operator.itemgetter(*count_idx)
        self._fast_values = (operator.itemgetter(*value_idx) if len(value_idx) > 1
                             else lambda t, i=value_idx[0]: (t[i],))

    def encode(self, t_ns: int, *values: float) -> bytes:
        """Serialized message stamped ``t_ns`` [ns] with ``values`` (position, velocity, effort
        entries in order)."""
        buf = self._buf
        _STAMP.pack_into(buf, 4, *divmod(t_ns, NS_PER_S))
        i = 0
        for off, st in self._write:
            j = i + st.size // 8
            st.pack_into(buf, off, *values[i:j])
            i = j
        return bytes(buf)

    def decode(self, buf: bytes) -> Tuple[Optional[str], int, Tuple[float, ...]]:
        """``(reason, t_ns, values)`` of a serialized message; ``reason`` is ``None`` when the
        message is good, else one of :data:`REASONS` (``values`` is then empty)."""
        if len(buf) == self._fast_len and buf[12:16] == _ONE and buf[:2] == _CDR_LE:
            sec, nsec = _STAMP.unpack_from(buf, 4)
            t_ns = sec * NS_PER_S + nsec
            for a, b, seg in self._fast_names:
                if buf[a:b] != seg:
                    return 'wrong_names', t_ns, ()
            t = self._fast.unpack_from(buf, self._fast_off)
            if self._fast_counts(t) == self.counts:
                values = self._fast_values(t)
                for v in values:
                    if not isfinite(v):
                        return 'non_finite', t_ns, ()
                return None, t_ns, values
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

    _buf = bytearray(_CDR_LE + b'\x00\x00' + bytes(8))

    def encode(self, t_ns: int) -> bytes:
        """Serialized clock message at ``t_ns`` [ns]."""
        _STAMP.pack_into(self._buf, 4, *divmod(t_ns, NS_PER_S))
        return bytes(self._buf)

    @staticmethod
    def decode(buf: bytes) -> Tuple[Optional[str], int]:
        """``(reason, t_ns)`` of a serialized clock message."""
        if len(buf) < 12 or buf[:2] != _CDR_LE:
            return 'malformed', 0
        sec, nsec = _STAMP.unpack_from(buf, 4)
        return None, sec * NS_PER_S + nsec


#: Codecs of the sampled topics.
JOINT_STATES = JointStateCodec(JOINT_NAMES, 2, 2, 0)        # z1, z2 [m], dz1, dz2 [m/s]
REFERENCE = JointStateCodec(REFERENCE_NAMES, 1, 1, 1)       # y_d [m], v_d [m/s], a_d [m/s^2]
FORCE = JointStateCodec(FORCE_NAMES, 0, 0, 2)               # u1, u2 (or u0_1, u0_2) [N]
ALLOCATION = JointStateCodec(ALLOCATION_NAMES, 0, 0, 1)     # v [N]
APPLIED = JointStateCodec(APPLIED_NAMES, 0, 0, 1)           # v_hat [N]
PROXY = JointStateCodec(PROXY_NAMES, 0, 0, 2)               # u_D0, u_D [sqrt(W)]
DISTURBANCE = JointStateCodec(DISTURBANCE_NAMES, 0, 0, 1)   # d [N]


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
