"""A fast, tolerant MCAP scanner for TSM bags.

The `mcap` library reads records one by one in Python (about 2e5 messages/s here). A TSM
bag has few channels and messages of a fixed layout per channel, so this scanner takes
each chunk's message index (one array of (log time, offset) per channel), gathers the
message bodies with numpy, and never loops over messages in Python. Chunks without an
index (the tail of a file cut short) are walked record by record. A record cut short
ends the scan: everything before it is returned, and ``truncated`` says so.

Format: https://mcap.dev/spec (records are opcode u8, length u64, body).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MAGIC = b'\x89MCAP0\r\n'
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX, OP_FOOTER, OP_DATA_END = (
    0x03, 0x04, 0x05, 0x06, 0x07, 0x02, 0x0F)
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8   # opcode, length, channel, sequence, log, publish


class McapFormatError(ValueError):
    """Not an MCAP file, or damaged before its first complete record."""


@dataclass
class Channel:
    id: int
    topic: str
    encoding: str
    schema_name: str = ''
    schema_encoding: str = ''
    schema_data: bytes = b''


@dataclass
class Part:
    """Messages of one channel in one buffer: ``data[i]`` is ``buf[start[i]:start[i] + length[i]]``."""

    buf: np.ndarray
    log_time: np.ndarray
    start: np.ndarray
    length: np.ndarray


@dataclass
class Scan:
    channels: dict[int, Channel] = field(default_factory=dict)
    parts: dict[int, list[Part]] = field(default_factory=dict)
    truncated: bool = False
    finished: bool = False

    def topic_parts(self, topic: str) -> list[Part]:
        return [p for cid, ch in self.channels.items() if ch.topic == topic
                for p in self.parts.get(cid, [])]

    def count(self, topic: str) -> int:
        return sum(p.log_time.size for p in self.topic_parts(topic))


def _string(buf: bytes, off: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, off)
    return bytes(buf[off + 4:off + 4 + n]).decode(), off + 4 + n


def _schema(body: bytes, scan: Scan, schemas: dict) -> None:
    (sid,) = _U16.unpack_from(body, 0)
    name, off = _string(body, 2)
    enc, off = _string(body, off)
    (n,) = _U32.unpack_from(body, off)
    schemas[sid] = (name, enc, bytes(body[off + 4:off + 4 + n]))


def _channel(body: bytes, scan: Scan, schemas: dict) -> None:
    cid, sid = struct.unpack_from('<HH', body, 0)
    topic, off = _string(body, 4)
    enc, off = _string(body, off)
    name, senc, data = schemas.get(sid, ('', '', b''))
    scan.channels.setdefault(cid, Channel(cid, topic, enc, name, senc, data))


def _decompress(kind: str, data: bytes, size: int) -> bytes:
    if kind == '':
        return data
    if kind == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if kind == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise McapFormatError(f'unsupported chunk compression {kind!r}')


def _message_row(body: memoryview, start: int, length: int) -> tuple[int, tuple[int, int, int]]:
    """(channel id, (log time, data start, data length)) of a message record's body."""
    (cid,) = _U16.unpack_from(body, 0)
    (log,) = _U64.unpack_from(body, 6)
    return cid, (log, start + MESSAGE_HEADER, length - 22)


def _records(raw: memoryview, start: int, scan: Scan):
    """(position, opcode, length, body) of each complete record from ``start`` on.

    A record cut short ends the walk and marks the scan truncated.
    """
    pos, end = start, len(raw)
    while pos + 9 <= end:
        op = raw[pos]
        (length,) = _U64.unpack_from(raw, pos + 1)
        if pos + 9 + length > end:
            scan.truncated = True
            return
        yield pos, op, length, raw[pos + 9:pos + 9 + length]
        pos += 9 + length


def _walk(raw: memoryview, scan: Scan, schemas: dict) -> dict[int, list[tuple[int, int, int]]]:
    """Walk records of an unindexed chunk; message bodies as (log_time, start, length)."""
    found: dict[int, list[tuple[int, int, int]]] = {}
    for pos, op, length, body in _records(raw, 0, scan):
        if op == OP_MESSAGE and length >= 22:
            cid, row = _message_row(body, pos, length)
            found.setdefault(cid, []).append(row)
        elif op == OP_SCHEMA:
            _schema(body, scan, schemas)
        elif op == OP_CHANNEL:
            _channel(body, scan, schemas)
    return found


def _add(scan: Scan, buf: np.ndarray, found: dict[int, list[tuple[int, int, int]]]) -> None:
    for cid, rows in found.items():
        arr = np.array(rows, dtype=np.int64).reshape(-1, 3)
        scan.parts.setdefault(cid, []).append(Part(buf, arr[:, 0], arr[:, 1], arr[:, 2]))


def scan(path: Path) -> Scan:
    """Index every message of an MCAP file without decoding it."""
    data = np.fromfile(path, dtype=np.uint8)
    raw = memoryview(data)
    if data.size < len(MAGIC) or bytes(raw[:len(MAGIC)]) != MAGIC:
        raise McapFormatError('not an MCAP file (bad magic)')
    out = Scan()
    schemas: dict[int, tuple[str, str, bytes]] = {}
    pending: tuple[np.ndarray, memoryview] | None = None     # last chunk, until its index
    indexes: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    u64 = np.dtype('<u8')

    def flush() -> None:
        nonlocal pending, indexes
        if pending is None:
            return
        cbuf, craw = pending
        if indexes:
            # Schemas and channels sit inside the chunk before its messages: read them.
            _walk_definitions(craw, out, schemas)
            for cid, (times, offs) in indexes.items():
                starts = offs.astype(np.int64)
                lens = np.frombuffer(cbuf[(starts[:, None] + np.arange(1, 9)).ravel()].tobytes(),
                                     dtype=u64).astype(np.int64) - 22
                out.parts.setdefault(cid, []).append(
                    Part(cbuf, times.astype(np.int64), starts + MESSAGE_HEADER, lens))
        else:
            _add(out, cbuf, _walk(craw, out, schemas))
        pending, indexes = None, {}

    for pos, op, length, body in _records(raw, len(MAGIC), out):
        if op == OP_CHUNK:
            flush()
            (usize,) = _U64.unpack_from(body, 16)
            comp, off = _string(body, 28)
            (rlen,) = _U64.unpack_from(body, off)
            rec = body[off + 8:off + 8 + rlen]
            if comp == '':
                cbuf = data[pos + 9 + off + 8:pos + 9 + off + 8 + rlen]
            else:
                cbuf = np.frombuffer(_decompress(comp, bytes(rec), usize), dtype=np.uint8)
            pending = (cbuf, memoryview(cbuf))
        elif op == OP_MESSAGE_INDEX and pending is not None:
            (cid,) = _U16.unpack_from(body, 0)
            (n,) = _U32.unpack_from(body, 2)
            pairs = np.frombuffer(body[6:6 + n], dtype=u64).reshape(-1, 2)
            indexes[cid] = (pairs[:, 0], pairs[:, 1])
        elif op in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
            flush()
            if op == OP_SCHEMA:
                _schema(body, out, schemas)
            elif op == OP_CHANNEL:
                _channel(body, out, schemas)
            else:
                cid, row = _message_row(body, pos, length)
                _add(out, data, {cid: [row]})
        elif op in (OP_DATA_END, OP_FOOTER):
            flush()
            out.finished = True
            break
        else:
            flush()
    if not out.finished:
        out.truncated = True     # no data-end record: the writer never closed the file
    if pending is not None:
        # A chunk whose message index never got written: only its records can tell.
        if not indexes:
            out.truncated = True
        flush()
    return out


def _walk_definitions(raw: memoryview, scan: Scan, schemas: dict) -> None:
    """Schema and channel records at the head of a chunk (rosbags writes them there)."""
    for _, op, _, body in _records(raw, 0, Scan()):
        if op == OP_SCHEMA:
            _schema(body, scan, schemas)
        elif op == OP_CHANNEL:
            _channel(body, scan, schemas)
        elif op == OP_MESSAGE:
            return


def message_bytes(part: Part, i: int) -> bytes:
    s = int(part.start[i])
    return part.buf[s:s + int(part.length[i])].tobytes()
