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


class JointStateLayout(NamedTuple):
    """Where a JointState's parts are, as offsets into the message bytes (encapsulation
    included): ``fields`` is (offset, count) of position, velocity and effort."""

    frame_id: str
    name: tuple[str, ...]
    names_start: int               # the name sequence's count
    names_end: int                 # the byte after the last name
    fields: tuple[tuple[int, int], ...]


def joint_state_layout(raw: bytes) -> JointStateLayout:
    """The layout of JointState bytes; raises :class:`CdrError` on anything malformed.

    The one JointState parser: :func:`decode_joint_state` (the nodes) and the bag
    reader's vectorized decode (tsm_tools.bag) both build on it.
    """
    try:
        _check_header(raw)
        size = len(raw)
        (n,) = _U32.unpack_from(raw, 12)
        if n == 0 or 16 + n > size or raw[16 + n - 1] != 0:
            raise CdrError('frame_id is not NUL-terminated')
        frame_id = bytes(raw[16:16 + n - 1]).decode()
        off = 16 + n
        off += _pad(off - 4, 4)        # alignment counts from the byte after the encapsulation
        names_start = off
        (count,) = _U32.unpack_from(raw, off)
        off += 4
        if count > size:
            raise CdrError(f'name count {count} exceeds the message')
        names = []
        for _ in range(count):
            off += _pad(off - 4, 4)
            (n,) = _U32.unpack_from(raw, off)
            if n == 0 or off + 4 + n > size or raw[off + 4 + n - 1] != 0:
                raise CdrError('a name is not NUL-terminated')
            names.append(bytes(raw[off + 4:off + 4 + n - 1]).decode())
            off += 4 + n
        names_end = off
        fields = []
        for _ in range(3):
            off += _pad(off - 4, 4)
            (count,) = _U32.unpack_from(raw, off)
            off += 4
            if count:
                off += _pad(off - 4, 8)
                if off + 8 * count > size:
                    raise CdrError(f'a sequence of {count} values exceeds the message')
            fields.append((off, count))
            off += 8 * count
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise CdrError(f'truncated or malformed JointState: {exc}') from None
    return JointStateLayout(frame_id, tuple(names), names_start, names_end, tuple(fields))


def decode_joint_state(raw: bytes) -> JointStateData:
    """Parse JointState bytes; raises :class:`CdrError` on anything malformed."""
    lay = joint_state_layout(raw)
    sec, nsec = _STAMP.unpack_from(raw, 4)
    seqs = [struct.unpack_from(f'<{n}d', raw, off) if n else () for off, n in lay.fields]
    return JointStateData(sec * 1_000_000_000 + nsec, lay.frame_id, lay.name, *seqs)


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
