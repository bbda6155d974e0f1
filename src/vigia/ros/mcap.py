"""MCAP files checked before rosbags reads them, and a cut one read up to its last whole chunk.

rosbags trusts the length fields of an MCAP file: a 58-byte file whose header record claims
4.4e18 bytes makes it try to read that much. :func:`scan` walks the records first (each an opcode,
a length and its body), and refuses a length that passes the end of the file or a chunk that
would decompress past the memory budget, before rosbags sees the file.

A file that a crash cut short has no footer. What it holds up to its last whole record (vigia's
recorder closes a chunk every second, :mod:`vigia.ros.recorder`) is still good: :func:`readable`
gives a copy of that prefix with an empty summary and a footer, which rosbags reads by scanning.
"""

from __future__ import annotations

import struct
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from vigia.core.io import Budget, Cost
from vigia.errors import VigiaError

MAGIC = b"\x89MCAP0\r\n"
_FOOTER, _CHUNK, _DATA_END = 0x02, 0x06, 0x0F
_FOOTER_SIZE = 1 + 8 + 20 + len(MAGIC)
#: A chunk's bytes when decompressed, in memory (rosbags holds one chunk at a time).
_CHUNK_BYTE = (2, 0.0)


class BagError(VigiaError):
    """A recording that cannot be read as robot telemetry (defined here, the lowest module of
    the bag reader; :mod:`vigia.ros.bag` is where it is used)."""


@dataclass(frozen=True)
class Layout:
    """What :func:`scan` found: the file's size, whether the writer closed it (a footer), and
    for a cut file where its last whole record ends and how many whole chunks it holds."""

    size: int
    closed: bool
    data_end: int
    chunks: int


def scan(path: Path, budget: Budget | None = None) -> Layout:
    """Check every record length of the MCAP file ``path``; :class:`BagError` names the byte
    where one is wrong. A cut file (no footer) is scanned up to its last whole record."""
    budget = budget or Budget.default()
    with path.open("rb") as f:
        size = f.seek(0, 2)
        f.seek(0)
        start = f.read(len(MAGIC))
        if len(start) < len(MAGIC) and MAGIC.startswith(start):
            return Layout(size, False, 0, 0)  # cut before anything was written
        if start != MAGIC:
            raise BagError(f"{path}: not an MCAP file (it does not start with the MCAP magic)")
        closed = size >= len(MAGIC) + _FOOTER_SIZE and _ends_with_footer(f, size)
        end = size - _FOOTER_SIZE if closed else size
        pos, chunks, data_end = len(MAGIC), 0, len(MAGIC)
        while pos < end:
            head = _read_at(f, pos, 9)
            if len(head) < 9:
                break
            op, length = head[0], struct.unpack("<Q", head[1:])[0]
            if length > end - pos - 9:
                if closed:
                    raise BagError(f"{path}: the record at byte {pos} (opcode 0x{op:02x}) "
                                    f"claims {length:,} bytes; the file has {end - pos - 9:,} "
                                    "after it")
                break  # cut in this record
            if op == _DATA_END and not closed:
                break  # the summary began; the data before it is whole
            if op == _CHUNK:
                _check_chunk(f, path, pos + 9, length, budget)
                chunks += 1
            pos += 9 + length
            data_end = pos
        return Layout(size, closed, data_end, chunks)


def _ends_with_footer(f: BinaryIO, size: int) -> bool:
    tail = _read_at(f, size - _FOOTER_SIZE, _FOOTER_SIZE)
    return tail[-len(MAGIC):] == MAGIC and tail[0] == _FOOTER and tail[1:9] == b"\x14" + 7 * b"\0"


def _read_at(f: BinaryIO, pos: int, n: int) -> bytes:
    f.seek(pos)
    return f.read(n)


def _check_chunk(f: BinaryIO, path: Path, start: int, length: int, budget: Budget) -> None:
    """A chunk: start and end times, the uncompressed size, a CRC, the compression, the
    records' length; uncompressed records are walked too."""
    fixed = _read_at(f, start, 8 * 3 + 4 + 4)
    if length < len(fixed) + 8 or len(fixed) < 32:
        raise BagError(f"{path}: the chunk at byte {start - 9} is too short for its header")
    uncompressed, name_length = struct.unpack("<Q", fixed[16:24])[0], struct.unpack(
        "<I", fixed[28:32])[0]
    if 32 + name_length + 8 > length:
        raise BagError(f"{path}: the chunk at byte {start - 9} has a compression name of "
                        f"{name_length:,} bytes, longer than the chunk")
    compression = _read_at(f, start + 32, name_length)
    records = struct.unpack("<Q", _read_at(f, start + 32 + name_length, 8))[0]
    body = start + 32 + name_length + 8
    if records != length - (body - start):
        raise BagError(f"{path}: the chunk at byte {start - 9} says its records take "
                        f"{records:,} bytes; it has {length - (body - start):,}")
    budget.check(str(path), f"the chunk at byte {start - 9}",
                 [Cost("bytes when decompressed", uncompressed, *_CHUNK_BYTE)])
    if compression:
        return
    if uncompressed != records:
        raise BagError(f"{path}: the uncompressed chunk at byte {start - 9} says it holds "
                        f"{uncompressed:,} bytes of records; it has {records:,}")
    pos, end = body, body + records
    while pos < end:
        head = _read_at(f, pos, 9)
        inner = struct.unpack("<Q", head[1:])[0] if len(head) == 9 else end
        if len(head) < 9 or inner > end - pos - 9:
            raise BagError(f"{path}: the record at byte {pos} inside the chunk at byte "
                            f"{start - 9} passes the chunk's end")
        pos += 9 + inner


@contextmanager
def readable(path: Path, layout: Layout) -> Iterator[Path]:
    """``path`` itself when it was closed; else a copy of its whole records with an empty
    summary and a footer (rosbags then scans it), removed afterwards."""
    if layout.closed:
        yield path
        return
    with tempfile.TemporaryDirectory(prefix="vigia-cut-bag-") as folder:
        copy = Path(folder) / path.name
        with path.open("rb") as src, copy.open("wb") as dst:
            remaining = layout.data_end
            while remaining:
                block = src.read(min(remaining, 1 << 20))
                if not block:
                    break
                dst.write(block)
                remaining -= len(block)
            dst.write(bytes([_DATA_END]) + struct.pack("<QI", 4, 0))
            dst.write(bytes([_FOOTER]) + struct.pack("<QQQI", 20, 0, 0, 0) + MAGIC)
        yield copy

