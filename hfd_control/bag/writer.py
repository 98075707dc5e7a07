"""Write a rosbag2 bag directory: ``metadata.yaml`` (version 9, Jazzy) + one ``.mcap`` file.

The ``.mcap`` follows the MCAP ``ros2`` profile as rosbag2's ``mcap`` storage plugin writes it:
schemas ``pkg/msg/Type`` in ``ros2msg`` encoding with the complete definition, channels with
``cdr`` encoding and ``offered_qos_profiles`` / ``topic_type_hash`` metadata, and a ``rosbag2``
metadata record holding the serialized ``metadata.yaml`` content. Crash safety: chunks are small
and :meth:`BagWriter.write` flushes every ``flush_every`` messages or ``flush_period_s`` seconds,
so after a SIGKILL only the chunk in memory is lost and ``python -m hfd_control.bag.recover``
rebuilds the rest. Each message's MCAP ``sequence`` is the publisher's sequence number, from which
the audit (:mod:`hfd_control.bag.audit`) is rebuilt; it is also stored in ``custom_data``.
"""
from __future__ import annotations

import errno
import json
import os
import struct
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from mcap import __version__ as MCAP_VERSION
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer

from hfd_control.bag.audit import SequenceAudit, TopicAudit
from hfd_control.bag.errors import BagWriteError
from hfd_control.bag.metadata import (
    AUDIT_KEY, AUDIT_RECORD, DEFAULT_CHUNK_SIZE, RELIABLE_KEEP_ALL, ROSBAG2_RECORD, RUN_RECORD,
    TopicInfo, bag_file_name, bag_information, dump_yaml, write_metadata_yaml)
from hfd_control.bag.msgdefs import full_type, message_definition, type_hash

#: Flush (end the chunk and write it out) after this many messages [1] ...
DEFAULT_FLUSH_EVERY = 100
#: ... or after this much wall time since the last flush [s].
DEFAULT_FLUSH_PERIOD_S = 0.2


#: MCAP Message record head: opcode 0x05, record length, channel id, sequence, log and publish
#: time (MCAP spec "Message"); the record length counts 2 + 4 + 8 + 8 bytes + the data.
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_OPCODE = 0x05
_MESSAGE_FIXED = 22
_MESSAGE_INDEX_OPCODE = 0x07
#: The mcap release whose Writer internals :class:`ChunkWriter` reaches into (pinned in
#: requirements.txt); with another one the stock ``add_message`` runs.
FAST_PATH_MCAP = '1.6.0'


class PackedMessageIndex(MessageIndex):
    """``mcap.records.MessageIndex`` written with one ``struct.pack`` (mcap packs 2 values a
    record in 2 calls): opcode 0x07, u64 length = 6 + 16 n, u16 channel, u32 16 n, then
    n (u64 log time, u64 offset) (MCAP spec "Message Index")."""

    def write(self, stream: Any) -> None:
        n = len(self.records)
        stream.write(struct.pack(f'<BQHI{2 * n}Q', _MESSAGE_INDEX_OPCODE, 6 + 16 * n,
                                 self.channel_id, 16 * n,
                                 *[v for record in self.records for v in record]))


class ChunkWriter(Writer):
    """``mcap.writer.Writer`` whose :meth:`add_message` writes the Message record into the open
    chunk with one ``struct.pack`` (~1.5 µs instead of ~7 µs through mcap's record builder and
    a ``Message`` object per call) and indexes it in a :class:`PackedMessageIndex`; the file
    bytes are the same (test/bag/test_bag_writer.py
    compares them with the stock writer's). Chunked writing only, as :class:`BagWriter` uses."""

    _fast = MCAP_VERSION == FAST_PATH_MCAP

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        chunk = self._Writer__chunk_builder if self._fast else None
        if chunk is None:
            super().add_message(channel_id=channel_id, log_time=log_time, data=data,
                                publish_time=publish_time, sequence=sequence)
            return
        stats = self._Writer__statistics       # what Writer.add_message keeps, same order
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        if chunk.num_messages == 0 or log_time < chunk.message_start_time:   # ChunkBuilder's
            chunk.message_start_time = log_time
        if log_time > chunk.message_end_time:
            chunk.message_end_time = log_time
        index = chunk.message_indices.get(channel_id)
        if index is None:
            index = chunk.message_indices[channel_id] = PackedMessageIndex(
                channel_id=channel_id, records=[])
        buf = chunk.record_writer._buffer
        index.records.append((log_time, buf.tell()))
        chunk.num_messages += 1
        buf.write(_MESSAGE_HEAD.pack(_MESSAGE_OPCODE, _MESSAGE_FIXED + len(data), channel_id,
                                     sequence, log_time, publish_time))
        buf.write(data)
        if buf.tell() > self._Writer__chunk_size:
            self._Writer__finalize_chunk()


class FileSink:
    """Unbuffered output file for ``mcap``'s Writer: every ``write`` goes to the OS at once
    (``os.write``), so the file always ends where :attr:`pos` says — after a failed write (disk
    full) the writer truncates it back to the end of the last complete chunk."""

    def __init__(self, path: Path) -> None:
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.pos = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        total = len(view)
        while view:
            n = os.write(self.fd, view)
            self.pos += n
            view = view[n:]
        return total

    def tell(self) -> int:
        return self.pos

    def flush(self) -> None:
        pass

    def fileno(self) -> int:
        return self.fd

    def truncate(self, size: int) -> None:
        os.ftruncate(self.fd, size)
        os.lseek(self.fd, size, os.SEEK_SET)
        self.pos = size

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


class BagWriter:
    """Writer of one bag directory. Not thread-safe: call from one thread (or under a lock).

    Args:
        path: bag directory to create; must not exist or be empty.
        chunk_size: MCAP chunk size [byte].
        flush_every: write the chunk out after this many messages [1].
        flush_period_s: ... or when this long [s] has passed since the last flush.
        compression: ``'zstd'``, ``'lz4'`` or ``'none'`` (per chunk).
        run_data: string key/values describing the run (scenario etc.), stored at once in an
            MCAP metadata record ``hfd_run`` (survives a crash) and in ``custom_data``.
        clock: monotonic clock [s] used for ``flush_period_s``.
        sink: factory of the output file (:class:`FileSink`; tests pass one that fills up).

    A failed write (``OSError``: disk full, I/O error) does not raise: the file is cut back to
    the end of the last complete chunk, :attr:`error` says what happened, later messages are
    counted in :attr:`dropped`, and :meth:`close` rebuilds index and metadata from the complete
    chunks when there is room (``hfd_control.bag.recover``), else leaves them for it.
    """

    def __init__(self, path: str | os.PathLike[str], *,
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_every: int = DEFAULT_FLUSH_EVERY,
                 flush_period_s: float = DEFAULT_FLUSH_PERIOD_S,
                 compression: str = 'zstd',
                 run_data: Mapping[str, str] | None = None,
                 clock: Callable[[], float] = time.monotonic,
                 sink: Callable[[Path], Any] = FileSink) -> None:
        if chunk_size <= 0 or flush_every <= 0 or flush_period_s <= 0.0:
            raise BagWriteError(
                'chunk_size, flush_every and flush_period_s must be > 0, got '
                f'{chunk_size}, {flush_every}, {flush_period_s}')
        compressions = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                        'none': CompressionType.NONE}
        if compression not in compressions:
            raise BagWriteError(f'compression must be one of {sorted(compressions)}, '
                                f'got {compression!r}')
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagWriteError(f'bag path {self.path} exists and is not an empty directory')
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / bag_file_name(self.path)
        self._stream = sink(self.mcap_path)
        self._writer = ChunkWriter(self._stream, chunk_size=chunk_size,
                                   compression=compressions[compression], enable_data_crcs=True)
        self._writer.start(profile='ros2', library='hfd_control.bag (mcap python)')
        self._compression = compression
        self._flush_every = flush_every
        self._flush_period_s = flush_period_s
        self._clock = clock
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, TopicInfo] = {}
        self._audits: dict[str, SequenceAudit] = {}
        self._custom_data: dict[str, str] = dict(run_data or {})
        self._pending = 0
        self._last_flush = clock()
        self._t_min: int | None = None
        self._t_max: int | None = None
        self.closed = False
        self.error: OSError | None = None     # the failed write, if any
        self.dropped = 0                      # messages not written after it
        self.written_before_error = 0
        if run_data:
            self._writer.add_metadata(RUN_RECORD, dict(run_data))
        self._stream.flush()
        self._good_end = self._stream.tell()  # end of the last complete record group [byte]

    @property
    def failed(self) -> bool:
        return self.error is not None

    def _fail(self, exc: OSError) -> None:
        """Keep what is complete: cut the file back to the last complete chunk."""
        self.error = exc
        self.written_before_error = sum(a.written for a in self._audits.values()) - self._pending
        try:
            self._stream.truncate(self._good_end)
        except (OSError, AttributeError):
            pass

    def error_line(self) -> str:
        """One line for stderr/diagnostics about the failed write (empty if none)."""
        if self.error is None:
            return ''
        what = os.strerror(self.error.errno) if self.error.errno else str(self.error)
        full = ' (disk full)' if self.error.errno == errno.ENOSPC else ''
        return (f'bag {self.path}: write failed{full}: {what}; the first '
                f'{self.written_before_error} messages ({self._good_end} bytes) are kept, '
                f'{self.dropped} later message(s) dropped')

    # -- topics ---------------------------------------------------------------------------
    def add_topic(self, name: str, msgtype: str,
                  offered_qos_profiles: Sequence[Mapping[str, Any]] = (RELIABLE_KEEP_ALL,),
                  ) -> TopicInfo:
        """Register topic ``name`` of type ``msgtype``; its schema is embedded once per type."""
        self._check_open()
        if name in self.topics:
            raise BagWriteError(f'topic {name} already added')
        if self.failed:      # registered for the counts only
            profiles = [dict(p) for p in offered_qos_profiles]
            info = TopicInfo(name, full_type(msgtype), -1, profiles, '')
            self.topics[name] = info
            self._audits[name] = SequenceAudit()
            return info
        msgtype = full_type(msgtype)
        rihs01 = type_hash(msgtype)
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding='ros2msg', data=message_definition(msgtype).encode())
        profiles = [dict(p) for p in offered_qos_profiles]
        channel_id = self._writer.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[msgtype],
            metadata={'offered_qos_profiles': dump_yaml(profiles),
                      'topic_type_hash': rihs01})
        info = TopicInfo(name, msgtype, channel_id, profiles, rihs01)
        self.topics[name] = info
        self._audits[name] = SequenceAudit()
        return info

    # -- messages -------------------------------------------------------------------------
    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Write one CDR-serialized message.

        Args:
            topic: a topic added with :meth:`add_topic`.
            data: CDR bytes including the 4-byte encapsulation header (as rclpy ``raw=True``).
            log_time: receive time [ns].
            publish_time: publisher's send time [ns]; ``log_time`` if unknown.
            sequence: publisher's sequence number of the message (0 if unknown).
        """
        self._check_open()
        info = self.topics.get(topic)
        if info is None:
            raise BagWriteError(f'topic {topic} was not added; added: {sorted(self.topics)}')
        if self.failed:
            self.dropped += 1
            return
        try:
            self._writer.add_message(
                channel_id=info.channel_id, log_time=log_time, data=data,
                publish_time=log_time if publish_time is None else publish_time,
                sequence=sequence & 0xFFFFFFFF)
        except OSError as exc:     # a full chunk went out and failed
            self._audits[topic].observe(sequence)
            self._pending += 1
            self._fail(exc)
            return
        self._audits[topic].observe(sequence)
        if self._t_min is None or log_time < self._t_min:
            self._t_min = log_time
        if self._t_max is None or log_time > self._t_max:
            self._t_max = log_time
        if self._stream.tell() != self._good_end:
            # mcap wrote out a chunk that reached chunk_size (this message included)
            self._good_end = self._stream.tell()
            self._pending = 0
            return
        self._pending += 1
        if self._pending >= self._flush_every:
            self.flush()
        elif self._pending and self._clock() - self._last_flush >= self._flush_period_s:
            self.flush()

    def write_many(self, entries: Sequence[tuple[str, bytes, int, int, int]]) -> None:
        """:meth:`write` of each ``(topic, data, log_time, publish_time, sequence)``, in order:
        the same records, audit, flushes and failure handling, with the lookups done once (the
        recorder's batch from the intra-process bus)."""
        self._check_open()
        topics, audits = self.topics, self._audits
        add = self._writer.add_message
        stream = self._stream
        flush_every, period, clock = self._flush_every, self._flush_period_s, self._clock
        for topic, data, log_time, publish_time, sequence in entries:
            info = topics.get(topic)
            if info is None:
                raise BagWriteError(f'topic {topic} was not added; added: {sorted(topics)}')
            if self.error is not None:
                self.dropped += 1
                continue
            try:
                add(info.channel_id, log_time, data, publish_time, sequence & 0xFFFFFFFF)
            except OSError as exc:     # a full chunk went out and failed
                audits[topic].observe(sequence)
                self._pending += 1
                self._fail(exc)
                continue
            audits[topic].observe(sequence)
            if self._t_min is None or log_time < self._t_min:
                self._t_min = log_time
            if self._t_max is None or log_time > self._t_max:
                self._t_max = log_time
            end = stream.tell()
            if end != self._good_end:
                self._good_end = end       # mcap wrote out a chunk that reached chunk_size
                self._pending = 0
                continue
            self._pending += 1
            if self._pending >= flush_every or clock() - self._last_flush >= period:
                self.flush()

    def flush_if_due(self) -> None:
        """Flush if messages have waited ``flush_period_s`` or longer (call from a timer)."""
        if not self.closed and not self.failed and self._pending and \
                self._clock() - self._last_flush >= self._flush_period_s:
            self.flush()

    def flush(self) -> None:
        """End the current chunk and write it, with its index, to the file."""
        self._check_open()
        if self.failed:
            return
        try:
            self._writer.flush()
        except OSError as exc:
            self._fail(exc)
            return
        self._pending = 0
        self._last_flush = self._clock()
        self._good_end = self._stream.tell()

    # -- results --------------------------------------------------------------------------
    def audit(self) -> dict[str, TopicAudit]:
        """Per-topic published/written counts so far."""
        return {name: a.result() for name, a in self._audits.items()}

    def counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return {name: a.written for name, a in self._audits.items()}

    def close(self) -> dict[str, Any]:
        """Finish the ``.mcap`` (indexes, summary) and write ``metadata.yaml``.

        Returns:
            The ``rosbag2_bagfile_information`` dict written.
        """
        self._check_open()
        if self.failed:
            return self._close_failed()
        audit = {name: a.as_dict() for name, a in self.audit().items()}
        self._custom_data[AUDIT_KEY] = json.dumps(audit, sort_keys=True)
        info = bag_information(
            self.path, list(self.topics.values()), self.counts(), self._t_min, self._t_max,
            self._custom_data)
        self._writer.add_metadata(AUDIT_RECORD, {k: json.dumps(v) for k, v in audit.items()})
        self._writer.add_metadata(ROSBAG2_RECORD, {
            'serialized_metadata': dump_yaml(info), 'ROS_DISTRO': 'jazzy'})
        try:
            self._writer.finish()
            self._stream.flush()
            os.fsync(self._stream.fileno())
        except OSError as exc:
            self._fail(exc)
            return self._close_failed()
        self._stream.close()
        self.closed = True
        try:
            write_metadata_yaml(self.path, info)
        except OSError as exc:
            self.error = exc
            self.written_before_error = sum(a.written for a in self._audits.values())
        return info

    def _close_failed(self) -> dict[str, Any]:
        """After a failed write: the file ends with the last complete chunk; rebuild index and
        metadata.yaml from it if the disk has room again (else ``recover`` can, later)."""
        from hfd_control.bag.errors import BagError
        from hfd_control.bag.recover import recover
        try:
            self._stream.truncate(self._good_end)
        except (OSError, AttributeError):
            pass
        self._stream.close()
        self.closed = True
        try:
            report = recover(self.path, backup=False)
        except (OSError, BagError):
            tmp = self.mcap_path.with_name(self.mcap_path.name + '.recovering')
            tmp.unlink(missing_ok=True)
            return {'message_count': 0, 'error': self.error_line(), 'indexed': False}
        return {'message_count': report.messages, 'error': self.error_line(), 'indexed': True}

    def _check_open(self) -> None:
        if self.closed:
            raise BagWriteError(f'bag {self.path} is already closed')
