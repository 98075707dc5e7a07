"""Recover a bag whose recorder was killed: ``python -m hfd_control.bag.recover BAG``.

A killed recorder leaves an ``.mcap`` without summary or footer and no ``metadata.yaml``. The
recorder flushes every chunk as soon as it is complete (every 100 messages or 0.2 s), so the file
holds a run of complete chunks, possibly followed by a partly written one. Recovery reads the
records in order with ``mcap``'s streaming reader, keeps every chunk that is complete and whose
CRC checks, stops at the first truncated or unreadable record, and writes a new, indexed ``.mcap``
with the same schemas, channels, messages and run metadata, plus ``metadata.yaml`` whose
``custom_data`` holds the audit rebuilt from the messages' sequence numbers and a
``hfd.recovered`` entry (messages and chunks recovered, bytes dropped). The original is kept
beside it as ``<name>.mcap.truncated`` unless ``--no-backup`` is given. A finished file (with a
footer) whose chunks all pass their CRC is left alone ("complete"); one with chunks that fail it
is rebuilt from the others (the original kept as ``<name>.mcap.corrupt``).
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import sys
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer

from hfd_control.bag.audit import audit_sequences
from hfd_control.bag.errors import BagReadError, RecoveryError
from hfd_control.bag.integrity import scan
from hfd_control.bag.metadata import (
    AUDIT_KEY, DEFAULT_CHUNK_SIZE, ROSBAG2_RECORD, RUN_RECORD, TopicInfo, bag_file_name,
    bag_information, write_metadata_yaml)

RECOVERED_KEY = 'hfd.recovered'


class RecoveryReport(NamedTuple):
    """What :func:`recover` found and kept."""

    mcap_path: Path
    complete: bool          # the file already had a footer: nothing was done
    messages: int           # messages in the recovered file [1]
    chunks: int             # complete chunks kept [1]
    corrupt_chunks: int     # chunks dropped for a bad CRC or undecodable content [1]
    bytes_dropped: int      # bytes after the last complete record [byte]
    counts: dict[str, int]  # messages per topic
    problems: tuple = ()    # the dropped chunks: number, offset, reason (integrity.scan)


def _find_mcap(bag: Path) -> Path:
    if bag.is_file():
        return bag
    name = bag / bag_file_name(bag)
    if name.is_file():
        return name
    mcaps = sorted(p for p in bag.glob('*.mcap'))
    if len(mcaps) != 1:
        raise BagReadError(f'{bag}: expected one .mcap file, found {len(mcaps)}')
    return mcaps[0]


class _Scan(NamedTuple):
    records: list[Any]   # schemas, channels, messages, metadata in file order
    good_end: int        # offset after the last complete record [byte]
    chunks: int
    corrupt_chunks: int
    complete: bool       # a footer was found


def _scan(path: Path) -> _Scan:
    """Records of the data section up to the first truncated or unreadable record."""
    size = path.stat().st_size
    records: list[Any] = []
    good_end = 0
    chunks = corrupt = 0
    complete = False
    with open(path, 'rb') as stream:
        reader = StreamReader(stream, emit_chunks=True, validate_crcs=False,
                              record_size_limit=size)
        try:
            for record in reader.records:
                if isinstance(record, Footer):
                    complete = True
                    break
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception:   # noqa: BLE001 - any decoder error: corrupt (reported
                        # with its offset by integrity.scan)
                        corrupt += 1
                        good_end = stream.tell()
                        continue
                    chunks += 1
                    records.extend(inner)
                else:
                    records.append(record)
                good_end = stream.tell()
        except (McapError, ValueError, struct.error, EOFError, MemoryError):
            pass
    return _Scan(records, good_end, chunks, corrupt, complete)


def recover(bag: str | os.PathLike[str], *, backup: bool = True,
            chunk_size: int = DEFAULT_CHUNK_SIZE) -> RecoveryReport:
    """Rebuild an indexed ``.mcap`` and ``metadata.yaml`` for a truncated bag (see module doc).

    Raises:
        BagReadError: no ``.mcap`` file in ``bag``.
        RecoveryError: the file holds no MCAP header / no schema or channel.
    """
    bag = Path(bag)
    path = _find_mcap(bag)
    bag_dir = path.parent
    size = path.stat().st_size
    records, good_end, chunks, corrupt, complete = _scan(path)
    problems = tuple(p.describe() for p in scan(path).bad_chunks) if corrupt else ()
    if complete and not corrupt:
        return RecoveryReport(path, True, sum(isinstance(r, Message) for r in records),
                              chunks, corrupt, 0, {})
    if complete:                  # finished, but chunks fail their CRC: rebuild without them
        good_end = size
    schemas = {r.id: r for r in records if isinstance(r, Schema)}
    channels = {r.id: r for r in records if isinstance(r, Channel)}
    messages = [r for r in records if isinstance(r, Message) and r.channel_id in channels]
    metadata = [r for r in records if isinstance(r, Metadata)
                and r.name not in (ROSBAG2_RECORD,)]
    if not channels:
        raise RecoveryError(f'{path}: no channel survived ({size} bytes); nothing to recover')

    tmp = path.with_name(path.name + '.recovering')
    with open(tmp, 'wb') as out:
        writer = Writer(out, chunk_size=chunk_size)
        writer.start(profile='ros2', library='hfd_control.bag.recover (mcap python)')
        schema_ids = {old: writer.register_schema(s.name, s.encoding, s.data)
                      for old, s in sorted(schemas.items())}
        channel_ids: dict[int, int] = {}
        topics: list[TopicInfo] = []
        for old, ch in sorted(channels.items()):
            channel_ids[old] = writer.register_channel(
                ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0), dict(ch.metadata))
            schema = schemas.get(ch.schema_id)
            qos = yaml.safe_load(ch.metadata.get('offered_qos_profiles', '')) or []
            topics.append(TopicInfo(ch.topic, schema.name if schema else '', channel_ids[old],
                                    qos, ch.metadata.get('topic_type_hash', '')))
        run_data: dict[str, str] = {}
        for record in metadata:
            writer.add_metadata(record.name, dict(record.metadata))
            if record.name == RUN_RECORD:
                run_data = dict(record.metadata)
        sequences: dict[str, list[int]] = {t.name: [] for t in topics}
        counts = {t.name: 0 for t in topics}
        t_min = t_max = None
        for msg in messages:
            writer.add_message(channel_ids[msg.channel_id], msg.log_time, msg.data,
                               msg.publish_time, msg.sequence)
            topic = channels[msg.channel_id].topic
            sequences[topic].append(msg.sequence)
            counts[topic] += 1
            t_min = msg.log_time if t_min is None else min(t_min, msg.log_time)
            t_max = msg.log_time if t_max is None else max(t_max, msg.log_time)
        audit = {name: a.as_dict() for name, a in audit_sequences(sequences).items()}
        recovered = {'messages': len(messages), 'chunks': chunks, 'corrupt_chunks': corrupt,
                     'bytes_dropped': size - good_end, 'original_size': size}
        custom = dict(run_data)
        custom[AUDIT_KEY] = json.dumps(audit, sort_keys=True)
        custom[RECOVERED_KEY] = json.dumps(recovered, sort_keys=True)
        info = bag_information(bag_dir, topics, counts, t_min, t_max, custom)
        info['relative_file_paths'] = [path.name]
        info['files'][0]['path'] = path.name
        writer.add_metadata('hfd_audit', {k: json.dumps(v) for k, v in audit.items()})
        writer.finish()
        out.flush()
        os.fsync(out.fileno())
    if backup:
        path.replace(path.with_name(path.name + ('.corrupt' if complete else '.truncated')))
    tmp.replace(path)
    write_metadata_yaml(bag_dir, info)
    return RecoveryReport(path, False, len(messages), chunks, corrupt, size - good_end, counts,
                          problems)


def main(argv: list[str] | None = None) -> int:
    """Command line: recover each bag given; exit 1 if one could not be recovered."""
    parser = argparse.ArgumentParser(
        prog='python -m hfd_control.bag.recover',
        description='Rebuild index and metadata.yaml of a bag whose recorder was killed.')
    parser.add_argument('bags', nargs='+', help='bag directory or .mcap file')
    parser.add_argument('--no-backup', action='store_true',
                        help='do not keep the original file as <name>.mcap.truncated')
    args = parser.parse_args(argv)
    status = 0
    for bag in args.bags:
        try:
            report = recover(bag, backup=not args.no_backup)
        except (BagReadError, RecoveryError, OSError) as exc:
            print(f'{bag}: {exc}', file=sys.stderr)
            status = 1
            continue
        if report.complete:
            print(f'{report.mcap_path}: complete (has a footer, every chunk CRC holds), nothing '
                  'to recover')
            continue
        for problem in report.problems:
            print(f'{report.mcap_path}: dropped {problem}', file=sys.stderr)
        per_topic = ', '.join(f'{t} {n}' for t, n in sorted(report.counts.items()))
        print(f'{report.mcap_path}: recovered {report.messages} messages in {report.chunks} '
              f'chunks ({report.corrupt_chunks} corrupt dropped, {report.bytes_dropped} bytes '
              f'after the last complete record dropped): {per_topic}')
    return status


if __name__ == '__main__':
    sys.exit(main())
