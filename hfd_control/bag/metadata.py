"""The rosbag2 side of a bag: ``metadata.yaml`` (version 9, Jazzy), the record names and keys
this package stores, the recorder's QoS profile as metadata, and the file name.

Shared by the writer (:mod:`hfd_control.bag.writer`), the recovery (:mod:`hfd_control.bag.recover`,
which rebuilds ``metadata.yaml`` from the chunks) and the reader; it imports neither of them.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import yaml

#: MCAP chunk size [byte]: small, so a crash loses little (rosbag2 default is 768 KiB).
DEFAULT_CHUNK_SIZE = 128 * 1024
#: ``custom_data`` key of the per-topic audit (JSON), and the MCAP metadata record names.
AUDIT_KEY = 'hfd.audit'
RUN_RECORD = 'hfd_run'
AUDIT_RECORD = 'hfd_audit'
ROSBAG2_RECORD = 'rosbag2'
#: Infinite duration as rosbag2 writes it in QoS profiles.
_INFINITE = {'sec': 2147483647, 'nsec': 4294967295}

#: The recorder's own QoS (RELIABLE, KEEP_ALL, VOLATILE) as a metadata version 9 profile.
RELIABLE_KEEP_ALL = {
    'history': 'keep_all', 'depth': 0, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': _INFINITE, 'lifespan': _INFINITE, 'liveliness': 'automatic',
    'liveliness_lease_duration': _INFINITE, 'avoid_ros_namespace_conventions': False,
}


class _NoAliasDumper(yaml.SafeDumper):
    """Safe YAML dumper that writes repeated values in full (no ``&id001`` anchors)."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def dump_yaml(data: Any) -> str:
    """YAML text of ``data`` in document order, without anchors or aliases."""
    return yaml.dump(data, Dumper=_NoAliasDumper, sort_keys=False)


class TopicInfo(NamedTuple):
    """One recorded topic."""

    name: str
    msgtype: str            # pkg/msg/Type
    channel_id: int
    offered_qos_profiles: list[dict[str, Any]]
    type_hash: str


def bag_file_name(path: Path) -> str:
    """rosbag2's file name for the first (only) storage file of bag directory ``path``."""
    return f'{path.name}_0.mcap'


def bag_information(path: Path, topics: Sequence[TopicInfo], counts: Mapping[str, int],
                    t_min: int | None, t_max: int | None,
                    custom_data: Mapping[str, str]) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of metadata.yaml version 9."""
    start = t_min or 0
    duration = (t_max - t_min) if t_min is not None and t_max is not None else 0
    total = sum(counts.values())
    file_name = bag_file_name(path)
    return {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.msgtype, 'serialization_format': 'cdr',
                                'offered_qos_profiles': t.offered_qos_profiles,
                                'type_description_hash': t.type_hash},
             'message_count': counts.get(t.name, 0)}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': total}],
        'custom_data': dict(custom_data),
        'ros_distro': 'jazzy',
    }


def write_metadata_yaml(path: Path, info: Mapping[str, Any]) -> None:
    """Write ``path/metadata.yaml`` atomically (temporary file + rename)."""
    tmp = path / 'metadata.yaml.tmp'
    tmp.write_text(dump_yaml({'rosbag2_bagfile_information': dict(info)}))
    tmp.replace(path / 'metadata.yaml')
