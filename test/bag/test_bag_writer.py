"""Bag writer, audit and message definitions on their own (no ROS graph)."""
import json

import pytest
import yaml

from hfd_control.bag.audit import SequenceAudit, TopicAudit
from hfd_control.bag.errors import BagWriteError, MessageDefinitionError
from hfd_control.bag.msgdefs import message_definition, type_hash
from hfd_control.bag.writer import AUDIT_KEY, BagWriter


def audit_of(seqs):
    a = SequenceAudit()
    for s in seqs:
        a.observe(s)
    return a.result()


def test_audit_one_writer_counts_gaps_as_lost():
    assert audit_of([1, 2, 3]) == TopicAudit(published=3, written=3, writers=1)
    assert audit_of([1, 2, 5]).lost == 2          # 3 and 4 never arrived
    assert audit_of([4, 5]).lost == 3             # joined late: 1..3 published before


def test_audit_separates_interleaved_writers():
    # two writers, each numbering 1, 2, 3 (e.g. /hfd/diagnostics from two nodes)
    assert audit_of([1, 1, 2, 2, 3, 3]) == TopicAudit(published=6, written=6, writers=2)
    assert audit_of([1, 1, 2, 3, 3]).lost == 1


def test_message_definition_is_complete_ros2msg():
    text = message_definition('diagnostic_msgs/msg/DiagnosticArray')
    # top-level text first, then each dependency once after 80 '=' and 'MSG: pkg/Type'
    for dep in ('std_msgs/Header', 'builtin_interfaces/Time', 'diagnostic_msgs/DiagnosticStatus',
                'diagnostic_msgs/KeyValue'):
        assert text.count('=' * 80 + f'\nMSG: {dep}\n') == 1
    assert type_hash('sensor_msgs/msg/JointState').startswith('RIHS01_')
    with pytest.raises(MessageDefinitionError, match='not found'):
        message_definition('nope_msgs/msg/Nothing')


def test_metadata_yaml_version_9_with_audit(tmp_path):
    writer = BagWriter(tmp_path / 'b', run_data={'hfd.x': '1'})
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    with pytest.raises(BagWriteError, match='was not added'):
        writer.write('/nope', b'', 0)
    writer.close()
    info = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['b_0.mcap']
    assert json.loads(info['custom_data'][AUDIT_KEY])['/clock']['written'] == 0
    assert '&id' not in (tmp_path / 'b' / 'metadata.yaml').read_text()
    with pytest.raises(BagWriteError, match='not an empty directory'):
        BagWriter(tmp_path / 'b')


@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_chunk_writer_writes_the_stock_writers_bytes(tmp_path, compression):
    # ChunkWriter.add_message packs the Message record itself (MCAP spec "Message": opcode
    # 0x05, u64 length = 22 + len(data), u16 channel, u32 sequence, u64 log/publish time,
    # data); the file must be byte-for-byte the one mcap's own Writer.add_message writes,
    # across chunk boundaries (chunk_size 300 B: a chunk every ~4 messages) and two channels,
    # with out-of-order log times (the statistics' and chunk's min/max)
    import io

    from mcap.writer import CompressionType, Writer

    from hfd_control.bag.writer import ChunkWriter
    assert ChunkWriter._fast, 'the fast path is off: mcap is not the pinned release'

    def write(cls):
        out = io.BytesIO()
        w = cls(out, chunk_size=300, enable_data_crcs=True,
                compression={'zstd': CompressionType.ZSTD,
                             'none': CompressionType.NONE}[compression])
        w.start(profile='ros2', library='test')
        schema = w.register_schema('s', 'ros2msg', b'float64 x')
        ch = [w.register_channel(f'/t{i}', 'cdr', schema) for i in range(2)]
        for k in range(40):
            log = 1_000 + (k * 7919) % 97          # not monotonic
            w.add_message(channel_id=ch[k % 2], log_time=log, publish_time=log + 1,
                          data=bytes([k]) * (5 + k % 11), sequence=k)
        w.finish()
        return out.getvalue()

    assert write(ChunkWriter) == write(Writer)


def test_write_many_writes_what_write_writes(tmp_path):
    # BagWriter.write_many (the recorder's batch from the intra-process bus) must give the same
    # file as write() per message: same records, chunk flushes every flush_every (7 here) and
    # audit; the clock is fixed so that flush_period_s never decides; the same bag name (it is
    # in the file's rosbag2 metadata record)
    def bag(where, batched):
        name = 'bag'
        w = BagWriter(tmp_path / where / name, flush_every=7, chunk_size=500,
                      clock=lambda: 0.0)
        for t in ('/a', '/b'):
            w.add_topic(t, 'sensor_msgs/msg/JointState', [])
        entries = [('/a' if k % 3 else '/b', bytes([k % 256]) * (8 + k % 5), 10 * k, 10 * k + 1,
                    k + 1) for k in range(60)]
        if batched:
            w.write_many(entries[:25])
            w.write_many(entries[25:])
        else:
            for e in entries:
                w.write(*e)
        audit = {t: (a.published, a.written, a.lost) for t, a in w.audit().items()}
        w.close()
        return (tmp_path / where / name / f'{name}_0.mcap').read_bytes(), audit

    assert bag('one', False) == bag('many', True)
