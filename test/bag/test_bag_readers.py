"""Independent readers open our bags and decode every message with the embedded definitions."""
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from hfd_control.bag.writer import BagWriter

REFERENCE = Path(__file__).resolve().parents[2] / 'bags' / 'reference'


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    """A bag with all three message types of the contract, diagnostics included."""
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    path = tmp_path_factory.mktemp('readers') / 'bag'
    writer = BagWriter(path)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    writer.add_topic('/hfd/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
    for k in range(50):
        stamp = t['builtin_interfaces/msg/Time'](sec=0, nanosec=k * 100_000)
        writer.write('/clock', bytes(store.serialize_cdr(
            t['rosgraph_msgs/msg/Clock'](clock=stamp), 'rosgraph_msgs/msg/Clock')), k, k, k + 1)
    status = t['diagnostic_msgs/msg/DiagnosticStatus'](
        level=1, name='hfd/saturation', message='running', hardware_id='hfd',
        values=[t['diagnostic_msgs/msg/KeyValue'](key='infeasible_samples', value='0')])
    arr = t['diagnostic_msgs/msg/DiagnosticArray'](
        header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=1, nanosec=0),
                                        frame_id=''), status=[status])
    writer.write('/hfd/diagnostics', bytes(store.serialize_cdr(
        arr, 'diagnostic_msgs/msg/DiagnosticArray')), 100, 100, 1)
    writer.close()
    return path


def bags(bag):
    return [bag] + ([REFERENCE] if (REFERENCE / 'metadata.yaml').is_file() else [])


def test_rosbags_reader_decodes_every_message_with_the_embedded_definitions(bag):
    for path in bags(bag):
        with Reader(path) as reader:
            store = get_typestore(Stores.EMPTY)       # only what the bag itself defines
            for conn in reader.connections:
                store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
            counts = {c.topic: c.msgcount for c in reader.connections}
            n = 0
            for conn, _, raw in reader.messages():
                store.deserialize_cdr(raw, conn.msgtype)
                n += 1
            assert n == reader.message_count == sum(counts.values()) > 0


def test_rosbags_reader_sees_version_9_and_the_qos(bag):
    with Reader(bag) as reader:
        conn = next(c for c in reader.connections if c.topic == '/clock')
        assert conn.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'
        assert conn.digest.startswith('RIHS01_')


def test_mcap_ros2_decoder_decodes_every_message(bag):
    for path in bags(bag):
        mcap_file = next(path.glob('*.mcap'))
        with open(mcap_file, 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            assert reader.get_header().profile == 'ros2'
            assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
            assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
            n = sum(1 for _ in reader.iter_decoded_messages())
        assert n == summary.statistics.message_count > 0
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        decoded = [d for _, c, _, d in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
            if c.topic == '/hfd/diagnostics']
    assert decoded[0].status[0].values[0].key == 'infeasible_samples'
