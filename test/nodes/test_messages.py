"""Message conversion and validation (pure functions, no ROS graph).

Reference: ``rclpy.serialization`` — what our codecs write must deserialize to the same message,
and what rclpy serializes must decode to the same values (bit for bit: float64 both ways).
"""
import math
from array import array

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hfd_control.nodes import messages as m

CODECS = [
    (m.JOINT_STATES, m.JOINT_NAMES, (2, 2, 0)),
    (m.REFERENCE, m.REFERENCE_NAMES, (1, 1, 1)),
    (m.FORCE, m.FORCE_NAMES, (0, 0, 2)),
    (m.ALLOCATION, m.ALLOCATION_NAMES, (0, 0, 1)),
    (m.APPLIED, m.APPLIED_NAMES, (0, 0, 1)),
    (m.PROXY, m.PROXY_NAMES, (0, 0, 2)),
    (m.DISTURBANCE, m.DISTURBANCE_NAMES, (0, 0, 1)),
]
T_NS = 5_620_000_000 + 123   # 5.62 s + 123 ns: sec and nanosec both non-trivial


def _msg(names, pos=(), vel=(), eff=(), t_ns=T_NS, frame_id=''):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = array('d', pos)
    msg.velocity = array('d', vel)
    msg.effort = array('d', eff)
    return msg


def _split(values, counts):
    out, i = [], 0
    for n in counts:
        out.append(tuple(values[i:i + n]))
        i += n
    return out


@pytest.mark.parametrize('codec,names,counts', CODECS)
def test_encode_is_what_rclpy_deserializes(codec, names, counts):
    values = tuple(0.1 * (i + 1) - 1e-17 for i in range(sum(counts)))
    msg = deserialize_message(codec.encode(T_NS, *values), JointState)
    assert msg.name == names
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (5, 620_000_123)
    pos, vel, eff = _split(values, counts)
    assert (tuple(msg.position), tuple(msg.velocity), tuple(msg.effort)) == (pos, vel, eff)


@pytest.mark.parametrize('codec,names,counts', CODECS)
def test_encode_is_byte_identical_to_an_independent_cdr_serializer(codec, names, counts):
    # rosbags' serializer (zero padding, no bytes past the end) as the reference: rclpy's own
    # buffer carries uninitialised padding and 4 trailing bytes, which rosbags' reader rejects
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    kinds = ('sensor_msgs/msg/JointState', 'std_msgs/msg/Header', 'builtin_interfaces/msg/Time')
    JS, Header, Time = (store.types[t] for t in kinds)
    values = tuple(0.25 * (i + 1) for i in range(sum(counts)))
    pos, vel, eff = (np.array(x, dtype=np.float64) for x in _split(values, counts))
    sec, nsec = divmod(T_NS, 1_000_000_000)
    ref = store.serialize_cdr(JS(Header(Time(sec, nsec), ''), list(names), pos, vel, eff),
                              'sensor_msgs/msg/JointState')
    assert codec.encode(T_NS, *values) == bytes(ref)


@pytest.mark.parametrize('frame_id', ['', 'a', 'base', 'table_frame'])
@pytest.mark.parametrize('codec,names,counts', CODECS)
def test_decode_what_rclpy_serializes(codec, names, counts, frame_id):
    values = tuple(math.pi * (i - 2) for i in range(sum(counts)))
    pos, vel, eff = _split(values, counts)
    data = serialize_message(_msg(names, pos, vel, eff, frame_id=frame_id))
    assert codec.decode(data) == (None, T_NS, values)


def test_unused_fields_may_hold_one_entry_per_name():
    # sensor_msgs/JointState: position/velocity/effort are empty or one entry per name.
    data = serialize_message(_msg(m.FORCE_NAMES, pos=(1.0, 2.0), eff=(3.0, 4.0)))
    assert m.FORCE.decode(data) == (None, T_NS, (3.0, 4.0))


@pytest.mark.parametrize('msg,reason', [
    (_msg(m.FORCE_NAMES, eff=(1.0, math.nan)), 'non_finite'),
    (_msg(m.FORCE_NAMES, eff=(math.inf, 1.0)), 'non_finite'),
    (_msg(m.FORCE_NAMES, eff=(1.0,)), 'wrong_length'),
    (_msg(m.FORCE_NAMES, eff=(1.0, 2.0, 3.0)), 'wrong_length'),
    (_msg(m.FORCE_NAMES, pos=(1.0,), eff=(1.0, 2.0)), 'wrong_length'),
    (_msg(['linear_motor', 'screw_drive'], eff=(1.0, 2.0)), 'wrong_names'),
    (_msg(['screw_drive'], eff=(1.0, 2.0)), 'wrong_names'),
    (_msg(['screw_drive', 'linear_motor', 'x'], eff=(1.0, 2.0)), 'wrong_names'),
])
def test_bad_force_commands_are_named(msg, reason):
    assert m.FORCE.decode(serialize_message(msg))[0] == reason


def test_truncated_or_foreign_bytes_are_malformed():
    # layout: stamp 4..12, frame_id 12..20, names 20..60, counts 60..72, effort doubles 76..92
    # (Fast DDS sizes the buffer at 100 bytes; the last 8 are padding)
    data = m.FORCE.encode(T_NS, 1.0, 2.0)
    for cut in (0, 3, 11, 20, 50, 70, 91):
        assert m.FORCE.decode(data[:cut])[0] == 'malformed'
    assert m.FORCE.decode(b'\x00\x00' + data[2:])[0] == 'malformed'   # big-endian CDR


def test_clock_codec_round_trip():
    msg = deserialize_message(m.ClockCodec().encode(T_NS), Clock)
    assert (msg.clock.sec, msg.clock.nanosec) == (5, 620_000_123)
    assert m.ClockCodec.decode(serialize_message(msg)) == (None, T_NS)
    assert m.ClockCodec.decode(b'\x00\x01')[0] == 'malformed'


def test_dt_to_ns():
    assert m.dt_to_ns(1e-4) == 100_000          # 10 kHz
    with pytest.raises(ValueError):
        m.dt_to_ns(1e-10 / 3)


class TestStampGate:
    DT = 100_000   # 10 kHz [ns]

    def _gates(self, age_s=0.01, lead_s=0.01, grid=DT):
        clock = m.NodeTime(age_s, lead_s)
        return clock, m.StampGate(clock, grid), m.StampGate(clock, grid)

    def test_in_order_samples_pass(self):
        clock, a, b = self._gates()
        for k in range(5):
            assert a.check(k * self.DT) is None
            assert b.check(k * self.DT) is None
        assert clock.now_ns == 4 * self.DT

    def test_repeat_and_older_are_out_of_order(self):
        _, a, _ = self._gates()
        assert a.check(10 * self.DT) is None
        assert a.check(10 * self.DT) == 'out_of_order'
        assert a.check(9 * self.DT) == 'out_of_order'

    def test_stale_against_the_node_time(self):
        # b at 0.02 s makes the node's time 0.02 s; a at 0.001 s is 19 ms old > 10 ms: stale
        _, a, b = self._gates()
        assert b.check(200 * self.DT) is None
        assert a.check(10 * self.DT) == 'stale'
        assert a.check(100 * self.DT) is None     # exactly 10 ms old: allowed

    def test_future_against_the_node_time(self):
        _, a, b = self._gates()
        assert a.check(0) is None
        assert b.check(101 * self.DT) == 'future'   # 10.1 ms ahead > 10 ms
        assert b.check(100 * self.DT) is None

    def test_off_grid_in_lockstep_only(self):
        _, a, _ = self._gates()
        assert a.check(self.DT + 1) == 'off_grid'
        _, free, _ = self._gates(grid=0)
        assert free.check(self.DT + 1) is None

    def test_rejected_stamp_does_not_move_time(self):
        clock, a, b = self._gates()
        assert a.check(50 * self.DT) is None
        assert b.check(10_000 * self.DT) == 'future'
        assert clock.now_ns == 50 * self.DT
        assert b.check(51 * self.DT) is None
