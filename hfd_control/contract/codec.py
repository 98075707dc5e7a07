"""The pure-Python CDR codecs of the contract's sampled topics, both ways, with no ROS.

:class:`JointStateCodec` serializes and checks the ``sensor_msgs/JointState`` of one topic (its
channel names and used fields from :data:`~hfd_control.contract.topics.TOPICS`), stamped with
the sample time; :class:`ClockCodec` the ``rosgraph_msgs/Clock``. Decoding checks the channel
names, the array lengths and that every used value is finite, and gives ``None`` for a good
message or a short reason (one of :data:`~hfd_control.contract.stamps.REASONS`).
:data:`CODECS` holds one codec per JointState topic of the feed drive; the module-level codecs
(:data:`JOINT_STATES`, :data:`FORCE`, ...) are the ones the nodes, the offline bag writer and the
bag read-back share. ``hfd_control.nodes.messages`` checks every codec against rclpy's
serialization when the nodes import it.

Import rule: the standard library (``struct``, ``math``) and
:mod:`hfd_control.contract.topics` / :mod:`~hfd_control.contract.stamps` only. Never rclpy, a
message package, numpy or the rest of ``hfd_control``: bags are read with it where no ROS is
installed.
"""
import struct
from math import isfinite
from typing import Any, Dict, List, Optional, Sequence, Tuple

from hfd_control.contract.stamps import NS_PER_S
from hfd_control.contract.topics import (
    TOPIC_ALLOCATION, TOPIC_ALLOCATION_APPLIED, TOPIC_DISTURBANCE, TOPIC_FORCE_CMD,
    TOPIC_JOINT_STATES, TOPIC_NOMINAL_FORCE, TOPIC_PLAN, TOPIC_PROXY, TOPIC_REFERENCE, TOPICS,
    Topic)

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_CDR_LE = b'\x00\x01'           # encapsulation: plain CDR, little endian
_ONE = _U32.pack(1)             # length of an empty string (its terminating NUL)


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


class PlanCodec:
    """The whole planned move on ``/hfd/plan``: a ``sensor_msgs/JointState`` whose
    ``position``, ``velocity`` and ``effort`` hold ``y_d`` [m], ``v_d`` [m/s] and ``a_d``
    [m/s²] of every sample (one channel, ``table``, and ``n`` values per field),
    ``header.stamp`` the stamp of its sample 0 and ``header.frame_id`` ``dt_ns=<sample period
    in ns>``. Decoding checks the name, the frame id, equal lengths (>= 1) and finite values."""

    PREFIX = 'dt_ns='

    def __init__(self, names: Sequence[str] = tuple(TOPICS[TOPIC_PLAN].names)) -> None:
        self.names = list(names)
        self._names = _U32.pack(len(self.names))
        off = 4
        for name in self.names:
            raw = name.encode() + b'\x00'
            pad = (-off) % 4
            self._names += b'\x00' * pad + _U32.pack(len(raw)) + raw
            off += pad + 4 + len(raw)

    def encode(self, start_ns: int, dt_ns: int, y: Sequence[float], v: Sequence[float],
               a: Sequence[float]) -> bytes:
        """The plan ``(y, v, a)`` (equal lengths) of samples ``start_ns + k dt_ns`` [ns]."""
        n = len(y)
        if len(v) != n or len(a) != n:
            raise ValueError(f'a plan needs y_d, v_d, a_d of equal length, got {n}, {len(v)}, '
                             f'{len(a)}')
        sec, nsec = divmod(int(start_ns), NS_PER_S)
        frame = f'{self.PREFIX}{int(dt_ns)}'.encode() + b'\x00'
        buf = bytearray(_CDR_LE + b'\x00\x00')
        buf += _STAMP.pack(sec, nsec) + _U32.pack(len(frame)) + frame
        buf += b'\x00' * (_align(len(buf), 4) - len(buf)) + self._names
        doubles = struct.Struct(f'<{n}d')
        for values in (y, v, a):
            buf += b'\x00' * (_align(len(buf), 4) - len(buf)) + _U32.pack(n)
            buf += b'\x00' * (_align(len(buf), 8) - len(buf)) + doubles.pack(*values)
        return bytes(buf)

    def decode(self, buf: bytes) -> Tuple[Optional[str], int, int, Tuple[Tuple[float, ...], ...]]:
        """``(reason, start_ns, dt_ns, (y, v, a))``; ``reason`` None for a good plan, else
        what is wrong with it (a sentence)."""
        try:
            if buf[:2] != _CDR_LE:
                return 'not little-endian CDR', 0, 0, ()
            sec, nsec = _STAMP.unpack_from(buf, 4)
            start_ns = sec * NS_PER_S + nsec
            n_frame = _U32.unpack_from(buf, 12)[0]
            frame = bytes(buf[16:16 + n_frame]).rstrip(b'\x00').decode()
            if not frame.startswith(self.PREFIX) or not frame[len(self.PREFIX):].isdigit() or \
                    int(frame[len(self.PREFIX):]) <= 0:
                return (f'header.frame_id must be {self.PREFIX}<sample period in ns > 0>, got '
                        f'{frame!r}'), start_ns, 0, ()
            dt_ns = int(frame[len(self.PREFIX):])
            p = _align(16 + n_frame, 4)
            if bytes(buf[p:p + len(self._names)]) != self._names:
                return f'name must be {self.names}', start_ns, dt_ns, ()
            p += len(self._names)
            fields = []
            for field in ('position', 'velocity', 'effort'):
                p = _align(p, 4)
                n = _U32.unpack_from(buf, p)[0]
                p = _align(p + 4, 8)
                if n == 0 or p + 8 * n > len(buf):
                    return f'{field} must hold one value per sample (>= 1), got {n}', \
                        start_ns, dt_ns, ()
                fields.append(struct.unpack_from(f'<{n}d', buf, p))
                p += 8 * n
        except (struct.error, IndexError, UnicodeDecodeError):
            return 'malformed', 0, 0, ()
        lengths = {len(f) for f in fields}
        if len(lengths) != 1:
            return (f'position, velocity and effort must have one length, got '
                    f'{[len(f) for f in fields]}'), start_ns, dt_ns, ()
        for field, values in zip(('y_d', 'v_d', 'a_d'), fields):
            if not all(isfinite(x) for x in values):
                return f'{field} holds a non-finite value', start_ns, dt_ns, ()
        return None, start_ns, dt_ns, tuple(fields)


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


#: Codec of the latched plan (/hfd/plan).
PLAN = PlanCodec()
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
