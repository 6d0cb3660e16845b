"""The wire bytes of the contract's messages: JointState and Clock, CDR little-endian.

The loop nodes publish these bytes and decode what they receive from raw
subscriptions: building and converting rclpy message objects costs 10-15 us of Python
per message on each side, several times the encoding itself, and a lockstep sample
passes nine messages. The bytes are exactly what rclpy puts on the wire (the tests
compare them with ``rclpy.serialization`` and with rosbags), so any ROS 2 node reads
them and a rig driver publishing ordinary messages is read the same way.

Layout (XCDR1, encapsulation ``00 01 00 00``; alignment counts from the byte after it):
``sensor_msgs/JointState`` = stamp (int32 sec, uint32 nanosec), frame_id (uint32 length
with the NUL, bytes, NUL), name (uint32 count, then strings, each 4-aligned), position,
velocity, effort (each: 4-aligned uint32 count, then 8-aligned float64 values).
"""

from __future__ import annotations

import struct
from typing import NamedTuple, Sequence

ENCAPSULATION = b'\x00\x01\x00\x00'
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_prefixes: dict[tuple[str, ...], bytes] = {}


class JointStateData(NamedTuple):
    """A decoded JointState; ``name`` and the value fields are tuples."""

    stamp_ns: int
    frame_id: str
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class CdrError(ValueError):
    """Bytes that are not a well-formed little-endian CDR message of the expected type."""


def _pad(offset: int, align: int) -> int:
    return -offset % align


def _names_block(names: Sequence[str], offset: int) -> bytes:
    pad = _pad(offset, 4)
    out = bytearray(b'\x00' * pad + _U32.pack(len(names)))
    offset += pad + 4
    for n in names:
        raw = n.encode()
        pad = _pad(offset, 4)
        out += b'\x00' * pad + _U32.pack(len(raw) + 1) + raw + b'\x00'
        offset += pad + 4 + len(raw) + 1
    return bytes(out)


def _prefix(names: tuple[str, ...]) -> bytes:
    """Everything after the stamp up to the end of ``name``, for an empty frame_id."""
    got = _prefixes.get(names)
    if got is None:
        head = _U32.pack(1) + b'\x00'   # frame_id '' (length 1: the NUL)
        got = head + _names_block(names, 8 + len(head))
        _prefixes[names] = got
    return got


def encode_joint_state(stamp_ns: int, names: Sequence[str], *, position: Sequence[float] = (),
                       velocity: Sequence[float] = (), effort: Sequence[float] = ()) -> bytes:
    """A JointState with an empty frame_id, as the bytes rclpy would send."""
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    parts = [ENCAPSULATION, _STAMP.pack(sec, nsec), _prefix(tuple(names))]
    offset = 8 + len(parts[2])
    for values in (position, velocity, effort):
        n = len(values)
        pad = _pad(offset, 4)
        offset += pad + 4
        head = b'\x00' * pad + _U32.pack(n)
        if n:
            pad8 = _pad(offset, 8)
            parts.append(head + b'\x00' * pad8 + struct.pack(f'<{n}d', *values))
            offset += pad8 + 8 * n
        else:
            parts.append(head)
    return b''.join(parts)


def encode_clock(stamp_ns: int) -> bytes:
    """A rosgraph_msgs/Clock."""
    return ENCAPSULATION + _STAMP.pack(*divmod(stamp_ns, 1_000_000_000))


def _check_header(raw: bytes) -> None:
    if raw[:2] != ENCAPSULATION[:2]:
        raise CdrError(f'not little-endian CDR (encapsulation {bytes(raw[:4]).hex()})')


def decode_joint_state(raw: bytes) -> JointStateData:
    """Parse JointState bytes; raises :class:`CdrError` on anything malformed."""
    try:
        _check_header(raw)
        body = memoryview(raw)[4:]
        sec, nsec = _STAMP.unpack_from(body, 0)
        (n,) = _U32.unpack_from(body, 8)
        if n == 0 or body[12 + n - 1] != 0:
            raise CdrError('frame_id is not NUL-terminated')
        frame_id = bytes(body[12:12 + n - 1]).decode()
        offset = 12 + n
        offset += _pad(offset, 4)
        (count,) = _U32.unpack_from(body, offset)
        offset += 4
        if count > len(body):
            raise CdrError(f'name count {count} exceeds the message')
        names = []
        for _ in range(count):
            offset += _pad(offset, 4)
            (n,) = _U32.unpack_from(body, offset)
            if n == 0 or offset + 4 + n > len(body) or body[offset + 4 + n - 1] != 0:
                raise CdrError('a name is not NUL-terminated')
            names.append(bytes(body[offset + 4:offset + 4 + n - 1]).decode())
            offset += 4 + n
        seqs = []
        for _ in range(3):
            offset += _pad(offset, 4)
            (count,) = _U32.unpack_from(body, offset)
            offset += 4
            if count:
                offset += _pad(offset, 8)
                if offset + 8 * count > len(body):
                    raise CdrError(f'a sequence of {count} values exceeds the message')
                seqs.append(struct.unpack_from(f'<{count}d', body, offset))
                offset += 8 * count
            else:
                seqs.append(())
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise CdrError(f'truncated or malformed JointState: {exc}') from None
    return JointStateData(sec * 1_000_000_000 + nsec, frame_id, tuple(names), *seqs)


def stamp_ns(raw: bytes) -> int:
    """header.stamp of a JointState (or any stamped message), or a Clock's time, in ns.

    Unchecked: for bytes the middleware delivered on a typed topic.
    """
    sec, nsec = _STAMP.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nsec


def decode_clock(raw: bytes) -> int:
    """The time of a rosgraph_msgs/Clock, in ns."""
    try:
        _check_header(raw)
        return stamp_ns(raw)
    except struct.error as exc:
        raise CdrError(f'truncated Clock: {exc}') from None
