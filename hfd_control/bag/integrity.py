"""Integrity of an ``.mcap`` file: every chunk's CRC, the data-section CRC, truncation.

``mcap``'s readers check no CRC by default: 16 flipped bytes inside one chunk gave ``analyze``
rc 0 with changed figures. :func:`scan` walks the records of the data section itself (opcode,
length, body), so each problem comes with the chunk's number and byte offset:

* a chunk whose records do not decompress, or whose uncompressed CRC-32 differs from the stored
  ``uncompressed_crc`` (MCAP spec, Chunk record; 0 = not stored);
* the data-section CRC of the DataEnd record (CRC-32 of every byte before it; 0 = not stored —
  :class:`~hfd_control.bag.writer.BagWriter` stores it);
* a record that runs past the end of the file (truncated: the recorder was killed).

:func:`check` raises :class:`~hfd_control.bag.errors.BagCorruptError` naming them. Summary-section
records are not checked (they are rebuilt by ``recover``).
"""
from __future__ import annotations

import mmap
import os
import struct
import zlib
from pathlib import Path
from typing import List, NamedTuple, Optional

from hfd_control.bag.errors import BagCorruptError

MAGIC = b'\x89MCAP0\r\n'
OP_FOOTER, OP_CHUNK, OP_DATA_END = 0x02, 0x06, 0x0F
_HEAD = struct.Struct('<BQ')          # opcode, record length
_CHUNK = struct.Struct('<QQQI')        # start time, end time, uncompressed size, CRC


class ChunkProblem(NamedTuple):
    """One bad chunk: its number in the file (0-based), offset of its record [byte], why."""

    index: int
    offset: int
    length: int
    reason: str

    def describe(self) -> str:
        return f'chunk {self.index} at offset {self.offset} ({self.length} bytes): {self.reason}'


class Integrity(NamedTuple):
    """What :func:`scan` found."""

    path: Path
    chunks: int                         # chunk records seen [1]
    bad_chunks: List[ChunkProblem]
    data_crc_stored: Optional[int]      # None: no DataEnd (unfinished) or CRC 0 (not stored)
    data_crc_computed: Optional[int]
    truncated_at: Optional[int]         # offset of a record that runs past the end [byte]
    data_end: Optional[int]             # offset of the DataEnd record [byte]

    @property
    def data_crc_ok(self) -> Optional[bool]:
        if self.data_crc_stored is None:
            return None
        return self.data_crc_stored == self.data_crc_computed

    @property
    def ok(self) -> bool:
        return not self.bad_chunks and self.data_crc_ok is not False

    def problems(self) -> List[str]:
        out = [p.describe() for p in self.bad_chunks]
        if self.data_crc_ok is False:
            out.append(f'data section (offset 0..{self.data_end}): CRC 0x'
                       f'{self.data_crc_computed:08x}, stored 0x{self.data_crc_stored:08x}')
        return out


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise ValueError(f'unknown compression {compression!r}')


def _check_chunk(body: memoryview) -> Optional[str]:
    """Why the chunk record ``body`` is bad, or None."""
    try:
        _, _, size, crc = _CHUNK.unpack_from(body, 0)
        p = _CHUNK.size
        (n,) = struct.unpack_from('<I', body, p)
        compression = bytes(body[p + 4:p + 4 + n]).decode()
        p += 4 + n
        (length,) = struct.unpack_from('<Q', body, p)
        p += 8
        if p + length > len(body):
            return f'records length {length} runs past the chunk'
        data = _decompress(compression, bytes(body[p:p + length]), size)
    except Exception as exc:   # noqa: BLE001 - any decoder error means a corrupt chunk
        return f'cannot decode ({type(exc).__name__}: {exc})'
    if len(data) != size:
        return f'{len(data)} bytes after decompression, stored size {size}'
    if crc != 0:
        actual = zlib.crc32(data)
        if actual != crc:
            return f'CRC 0x{actual:08x}, stored 0x{crc:08x}'
    return None


def scan(path: str | os.PathLike[str]) -> Integrity:
    """Walk the data section of ``path`` and check it (see the module doc)."""
    path = Path(path)
    size = path.stat().st_size
    bad: List[ChunkProblem] = []
    chunks = 0
    stored = computed = truncated = data_end = None
    with open(path, 'rb') as f:
        if size < len(MAGIC):
            return Integrity(path, 0, [], None, None, 0, None)
        buf = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            view = memoryview(buf)
            if bytes(view[:8]) != MAGIC:
                raise BagCorruptError(f'{path}: not an MCAP file (no magic at offset 0)')
            p = len(MAGIC)
            while p < size:
                if p + _HEAD.size > size:
                    truncated = p
                    break
                op, length = _HEAD.unpack_from(view, p)
                end = p + _HEAD.size + length
                if end > size:
                    truncated = p
                    break
                if op == OP_CHUNK:
                    reason = _check_chunk(view[p + _HEAD.size:end])
                    if reason:
                        bad.append(ChunkProblem(chunks, p, end - p, reason))
                    chunks += 1
                elif op == OP_DATA_END:
                    data_end = p
                    (crc,) = struct.unpack_from('<I', view, p + _HEAD.size)
                    if crc:
                        stored, computed = crc, zlib.crc32(view[:p])
                    break
                elif op == OP_FOOTER:
                    break
                p = end
            view.release()
        finally:
            buf.close()
    return Integrity(path, chunks, bad, stored, computed, truncated, data_end)


def check(path: str | os.PathLike[str]) -> Integrity:
    """:func:`scan`, raising :class:`BagCorruptError` with every problem and the way out."""
    result = scan(path)
    if not result.ok:
        raise BagCorruptError(
            f'{path} is corrupt: ' + '; '.join(result.problems())
            + f'; python -m hfd_control.bag.recover {Path(path).parent} keeps the chunks whose '
            'CRC holds')
    return result
