"""Corrupt bags and a full disk (issue 13, item 7), no launch.

Before: 16 flipped bytes inside one MCAP chunk gave ``analyze`` rc 0 with changed figures and
``recover`` said "complete" (chunk CRCs were never checked); the player dumped a traceback; a full
disk killed the recorder and the run with 50-85-line tracebacks and no diagnostics.
"""
import errno
import io
import shutil
import struct
from pathlib import Path

import pytest
from mcap.data_stream import ReadDataStream
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk

from hfd_control import analyze
from hfd_control.bag import integrity
from hfd_control.nodes import player
from hfd_control.bag.errors import BagCorruptError
from hfd_control.bag.reader import BagReader
from hfd_control.bag.recover import recover
from hfd_control.bag.writer import BagWriter, FileSink
from hfd_control.nodes import messages as m

REFERENCE = Path(__file__).resolve().parents[2] / 'bags' / 'reference'
TOPIC = '/hfd/joint_states'


def chunk_records(path):
    """``[(offset, length, body)]`` of every Chunk record (MCAP spec: opcode u8, length u64)."""
    data = path.read_bytes()
    out, p = [], 8
    while p + 9 <= len(data):
        op, length = struct.unpack_from('<BQ', data, p)
        if op == integrity.OP_DATA_END:
            break
        if op == integrity.OP_CHUNK:
            out.append((p, 9 + length, data[p + 9:p + 9 + length]))
        p += 9 + length
    return out


def corrupt_copy(tmp_path, chunk=3, n=16):
    """The reference bag with ``n`` bytes flipped in the middle of chunk ``chunk``."""
    bag = tmp_path / 'corrupt'
    shutil.copytree(REFERENCE, bag)
    mcap = bag / 'reference_0.mcap'
    offset, length, _ = chunk_records(mcap)[chunk]
    data = bytearray(mcap.read_bytes())
    mid = offset + length // 2
    for i in range(n):
        data[mid + i] ^= 0xFF
    mcap.write_bytes(bytes(data))
    return bag, offset


def test_reader_names_the_corrupt_chunk_and_offset(tmp_path):
    assert integrity.scan(REFERENCE / 'reference_0.mcap').ok
    bag, offset = corrupt_copy(tmp_path)
    with pytest.raises(BagCorruptError) as exc:
        BagReader(bag)
    msg = str(exc.value)
    assert f'chunk 3 at offset {offset}' in msg and 'stored 0x' in msg
    assert 'python -m hfd_control.bag.recover' in msg


def test_analyze_and_player_report_corruption_in_one_line(tmp_path, capsys, ros):
    bag, offset = corrupt_copy(tmp_path)
    assert analyze.main([str(bag), '--json', '--no-progress']) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f'chunk 3 at offset {offset}' in err[0], err
    assert player.main(['player', str(bag), '--wait-subscribers', '0.1']) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('player:') and f'offset {offset}' in err[0], err


def test_recover_keeps_exactly_the_chunks_whose_crc_holds(tmp_path):
    bag, _ = corrupt_copy(tmp_path)
    pristine = chunk_records(REFERENCE / 'reference_0.mcap')
    body = pristine[3][2]
    chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
    lost = sum(isinstance(r, Message) for r in breakup_chunk(chunk, validate_crc=True))
    report = recover(bag)
    print(f'\nrecover: {report.chunks} chunks kept, {report.corrupt_chunks} dropped '
          f'({lost} messages); {report.problems}')
    assert not report.complete and report.corrupt_chunks == 1 and report.chunks == \
        len(pristine) - 1
    assert report.problems and report.problems[0].startswith('chunk 3 at offset')
    assert (bag / 'reference_0.mcap.corrupt').is_file()
    with BagReader(REFERENCE) as ref, BagReader(bag) as out:
        before = {(x.topic, x.log_time, x.data) for x in ref.messages()}
        after = [(x.topic, x.log_time, x.data) for x in out.messages()]
        n_before = ref.message_count()
    assert set(after) <= before                          # bit for bit, nothing invented
    assert len(after) == n_before - lost
    assert recover(bag).complete                         # the rebuilt file checks clean


def test_data_section_crc_is_written_and_checked(tmp_path):
    w = BagWriter(tmp_path / 'b', run_data={'hfd.note': 'x' * 64})
    w.add_topic(TOPIC, 'sensor_msgs/msg/JointState')
    for k in range(300):
        w.write(TOPIC, m.JOINT_STATES.encode(k * 100_000, 0.0, 0.0, 0.0, 0.0), k + 1, k + 1,
                k + 1)
    w.close()
    mcap = tmp_path / 'b' / 'b_0.mcap'
    res = integrity.scan(mcap)
    assert res.ok and res.data_crc_stored is not None and res.chunks == 3
    data = bytearray(mcap.read_bytes())
    at = data.index(b'x' * 64)                           # inside the hfd_run metadata record
    data[at] ^= 0x01
    mcap.write_bytes(bytes(data))
    res = integrity.scan(mcap)
    assert not res.bad_chunks and res.data_crc_ok is False
    with pytest.raises(BagCorruptError, match=r'data section \(offset 0\.\.\d+\): CRC'):
        integrity.check(mcap)


class FullDisk(FileSink):
    """A file on a disk with ``room`` bytes: the write that does not fit writes what fits and
    raises ENOSPC, as ``write(2)`` does."""

    def __init__(self, path, room):
        super().__init__(path)
        self.room = room

    def write(self, data):
        left = self.room - self.pos
        if len(data) > left:
            if left > 0:
                super().write(bytes(data[:left]))
            raise OSError(errno.ENOSPC, 'No space left on device')
        return super().write(data)


def write_until_full(tmp_path, room, n=2000):
    w = BagWriter(tmp_path / 'full', flush_every=10, compression='none',
                  sink=lambda p: FullDisk(p, room))
    w.add_topic(TOPIC, 'sensor_msgs/msg/JointState')
    sent = [m.JOINT_STATES.encode(k * 100_000, float(k), 0.0, 0.0, 0.0) for k in range(n)]
    for k, data in enumerate(sent):
        w.write(TOPIC, data, k + 1, k + 1, k + 1)        # never raises
    return w, sent


def test_disk_full_keeps_every_complete_chunk(tmp_path):
    w, sent = write_until_full(tmp_path, room=40_000)
    assert w.failed and w.error.errno == errno.ENOSPC
    kept = w.written_before_error
    line = w.error_line()
    print(f'\n{line}')
    assert '(disk full)' in line and f'the first {kept} messages' in line
    assert 0 < kept < len(sent) and kept % 10 == 0       # whole flushes of 10 messages
    assert w.dropped + kept <= len(sent)
    info = w.close()                                     # room again: index rebuilt in place
    assert info['indexed'] and info['message_count'] == kept
    with BagReader(tmp_path / 'full') as r:
        got = [x.data for x in r.messages()]
    assert got == sent[:kept]                            # nothing already written is lost


def test_disk_still_full_at_close_leaves_a_recoverable_file(tmp_path, monkeypatch):
    import hfd_control.bag.recover as rec

    def no_room(*a, **k):
        raise OSError(errno.ENOSPC, 'No space left on device')
    w, sent = write_until_full(tmp_path, room=40_000)
    kept = w.written_before_error
    monkeypatch.setattr(rec, 'recover', no_room)
    info = w.close()
    assert info['indexed'] is False and 'disk full' in info['error']
    mcap = tmp_path / 'full' / 'full_0.mcap'
    res = integrity.scan(mcap)
    assert res.ok and res.truncated_at is None           # ends on a record boundary
    monkeypatch.undo()
    report = recover(tmp_path / 'full')                  # later, with room
    assert report.messages == kept and report.bytes_dropped == 0
    with BagReader(tmp_path / 'full') as r:
        assert [x.data for x in r.messages()] == sent[:kept]


def test_recorder_on_a_full_disk_reports_error_and_keeps_running(ros, capfd, tmp_path):
    """The recorder node with a disk of 30 kB: ERROR on /hfd/diagnostics, one ERROR log line,
    no exception out of the callbacks, the complete chunks indexed at close."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from bag_helpers import spin_until
    from hfd_control.nodes.recorder import RECORDER_QOS, RecorderNode

    out = tmp_path / 'rec'
    rec = RecorderNode(output=str(out), topics={TOPIC: 'sensor_msgs/msg/JointState'},
                       context=ros.context, sink=lambda p: FullDisk(p, 30_000),
                       sequence_source='stamp', rate_hz=10_000.0,
                       parameter_overrides=[])
    tester = Node('tester', context=ros.context)
    pub = tester.create_publisher(JointState, TOPIC, RECORDER_QOS)
    diags = []
    tester.create_subscription(DiagnosticArray, m.TOPIC_DIAGNOSTICS, diags.append,
                               m.DIAGNOSTICS_QOS)
    ex = SingleThreadedExecutor(context=ros.context)
    ex.add_node(rec)
    ex.add_node(tester)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 10.0)
        n = 1500
        for k in range(n):
            pub.publish(m.JOINT_STATES.encode(k * 100_000, float(k), 0.0, 0.0, 0.0))
        assert spin_until(ex, lambda: sum(rec.counts().values()) + rec.writer.dropped >= n,
                          20.0)

        def error_seen():
            return any(st.name == 'hfd/recorder' and st.level == DiagnosticStatus.ERROR
                       for a in diags for st in a.status)
        assert spin_until(ex, error_seen, 5.0)
        info = rec.close()
    finally:
        ex.shutdown()
        rec.destroy_node()
        tester.destroy_node()
    err = capfd.readouterr().err
    lines = [x for x in err.splitlines() if 'write failed' in x]
    print(f'\n{lines[0] if lines else err}')
    assert len(lines) == 1 and 'disk full' in lines[0], err
    assert 'Traceback' not in err
    assert info['indexed'] and info['message_count'] == rec.writer.written_before_error > 0
    with BagReader(out) as r:
        assert r.message_count() == info['message_count']
