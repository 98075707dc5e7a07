"""Read a bag written by :class:`~hfd_control.bag.writer.BagWriter` (or any rosbag2 MCAP bag).

Needs no rclpy: messages stay CDR bytes (the contract's codecs decode the sampled topics, see
:mod:`hfd_control.contract`); :func:`deserialize` decodes any other message.
"""
from __future__ import annotations

import functools
import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader

from hfd_control.bag import integrity
from hfd_control.bag.audit import TopicAudit, audit_sequences
from hfd_control.bag.errors import BagReadError
from hfd_control.bag.msgdefs import full_type, message_class, message_definition
from hfd_control.bag.metadata import AUDIT_KEY, RUN_RECORD


class RawMessage(NamedTuple):
    """One recorded message, still CDR-serialized."""

    topic: str
    msgtype: str        # pkg/msg/Type
    log_time: int       # receive time [ns]
    publish_time: int   # publisher's send time [ns]
    sequence: int       # publisher's sequence number (0 if unknown)
    data: bytes         # CDR with encapsulation header


def find_mcap(path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Return ``(bag directory, .mcap file)`` for a bag directory or an ``.mcap`` path."""
    path = Path(path)
    if path.is_file() and path.suffix == '.mcap':
        return path.parent, path
    if not path.is_dir():
        raise BagReadError(f'{path} is neither a bag directory nor an .mcap file')
    meta = path / 'metadata.yaml'
    if meta.is_file():
        info = load_metadata(path)
        files = info.get('relative_file_paths') or []
        if files:
            return path, path / files[0]
    mcaps = sorted(path.glob('*.mcap'))
    if len(mcaps) != 1:
        raise BagReadError(f'{path} has no metadata.yaml and {len(mcaps)} .mcap files '
                           '(need exactly one)')
    return path, mcaps[0]


def load_metadata(path: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of ``path/metadata.yaml``."""
    try:
        data = yaml.safe_load((path / 'metadata.yaml').read_text())
        return dict(data['rosbag2_bagfile_information'])
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagReadError(f'{path}/metadata.yaml is not a rosbag2 metadata file: {exc}')


class BagReader:
    """Reader of one bag; use as a context manager or call :meth:`close`."""

    def __init__(self, path: str | os.PathLike[str], verify: bool = True) -> None:
        """``verify``: check every chunk CRC and the data-section CRC first
        (:func:`hfd_control.bag.integrity.check`; raises ``BagCorruptError``)."""
        self.path, self.mcap_path = find_mcap(path)
        self.metadata: dict[str, Any] = (load_metadata(self.path)
                                         if (self.path / 'metadata.yaml').is_file() else {})
        self._stream = open(self.mcap_path, 'rb')
        try:
            self._reader = make_reader(self._stream)
            self._summary = self._reader.get_summary()
        except McapError as exc:
            self._stream.close()
            raise BagReadError(f'{self.mcap_path} is not a readable MCAP file ({exc}); '
                               'if the recorder was killed, run '
                               f'python -m hfd_control.bag.recover {self.path}')
        if self._summary is None:
            self._stream.close()
            raise BagReadError(f'{self.mcap_path} has no summary (unfinished recording); run '
                               f'python -m hfd_control.bag.recover {self.path}')
        if verify:
            try:
                integrity.check(self.mcap_path)
            except BaseException:
                self._stream.close()
                raise

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the file."""
        self._stream.close()

    def topics(self) -> dict[str, str]:
        """Topic name -> message type (``pkg/msg/Type``)."""
        schemas = self._summary.schemas
        return {c.topic: schemas[c.schema_id].name for c in self._summary.channels.values()}

    def message_counts(self) -> dict[str, int]:
        """Messages per topic, from the MCAP statistics."""
        stats = self._summary.statistics
        counts = stats.channel_message_counts if stats else {}
        return {c.topic: counts.get(cid, 0) for cid, c in self._summary.channels.items()}

    def message_count(self, topics: Iterable[str] | None = None) -> int:
        """Number of messages on ``topics`` (all if ``None``)."""
        counts = self.message_counts()
        wanted = counts if topics is None else set(topics)
        return sum(n for t, n in counts.items() if t in wanted)

    def run_data(self) -> dict[str, str]:
        """The run description stored by the recorder (``hfd_run`` metadata record)."""
        for record in self._reader.iter_metadata():
            if record.name == RUN_RECORD:
                return dict(record.metadata)
        return {}

    def audit(self) -> dict[str, TopicAudit]:
        """Per-topic published/written counts: from metadata.yaml, else rebuilt from sequences."""
        stored = self.metadata.get('custom_data') or {}
        if AUDIT_KEY in stored:
            return {topic: TopicAudit(v['published'], v['written'], v['writers'])
                    for topic, v in json.loads(stored[AUDIT_KEY]).items()}
        sequences: dict[str, list[int]] = {t: [] for t in self.topics()}
        for msg in self.messages():
            sequences[msg.topic].append(msg.sequence)
        return audit_sequences(sequences)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Messages in log-time order (file order for equal times)."""
        wanted = None if topics is None else list(topics)
        for schema, channel, message in self._reader.iter_messages(
                topics=wanted, log_time_order=True):
            yield RawMessage(channel.topic, schema.name if schema else '', message.log_time,
                             message.publish_time, message.sequence, message.data)


def deserialize(msg: RawMessage) -> Any:
    """Decode a message to a Python object with the fields of its type.

    With rclpy: its rosidl Python object. Without rclpy: an ``mcap_ros2`` object with the same
    field names, decoded with the type's installed ``.msg`` definition (the one the writer
    stores). Either way the interface package must be installed.
    """
    try:
        from rclpy.serialization import deserialize_message
    except ImportError:
        return _ros_free_decoder(msg.msgtype)(msg.data)
    return deserialize_message(msg.data, message_class(msg.msgtype))


@functools.lru_cache(maxsize=None)
def _ros_free_decoder(msgtype: str) -> Any:
    """``bytes -> object`` decoder of ``msgtype`` from its ``.msg`` definition (mcap_ros2)."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    schema = Schema(id=1, name=full_type(msgtype), encoding='ros2msg',
                    data=message_definition(msgtype).encode())
    return DecoderFactory().decoder_for('cdr', schema)
