"""Reading TSM bags: rosbag2 directories with MCAP storage, decoded straight from CDR.

JointState messages are decoded with :mod:`struct` rather than a generic deserializer:
the layout is fixed by the contract, and the analysis of an hour-long bag stays fast.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np
import yaml

from tsm_msgs_py import contract as c

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')


class BagError(ValueError):
    """A bag that cannot be read as a TSM run (one line, names the problem)."""


@dataclass
class Series:
    """One JointState topic as arrays: stamps [ns], names, and (n, len(names)) fields."""

    topic: str
    names: tuple[str, ...]
    stamps: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    def column(self, field: str, name: str) -> np.ndarray:
        if name not in self.names:
            raise BagError(f'{self.topic} has no joint {name!r} (names: {list(self.names)})')
        arr = getattr(self, field)
        if arr.shape[1] != len(self.names):
            raise BagError(f'{self.topic} carries no {field} for {name!r}')
        return arr[:, self.names.index(name)]


def decode_joint_state(raw: bytes) -> tuple[int, tuple[str, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(stamp_ns, names, position, velocity, effort) of a little-endian CDR JointState."""
    sec, nsec = _STAMP.unpack_from(raw, 4)
    off = 12
    (n,) = _U32.unpack_from(raw, off)          # header.frame_id
    off += 4 + n
    off += -off % 4
    (count,) = _U32.unpack_from(raw, off)
    off += 4
    names = []
    for _ in range(count):
        off += -off % 4
        (n,) = _U32.unpack_from(raw, off)
        names.append(raw[off + 4:off + 3 + n].decode())
        off += 4 + n
    arrays = []
    for _ in range(3):
        off += -off % 4
        (n,) = _U32.unpack_from(raw, off)
        off += 4
        if n:
            off += -(off - 4) % 8                  # float64 aligned to 8 in the CDR body
            arrays.append(struct.unpack_from(f'<{n}d', raw, off))
            off += 8 * n
        else:
            arrays.append(())
    return sec * 1_000_000_000 + nsec, tuple(names), arrays[0], arrays[1], arrays[2]


def mcap_files(bag: Path) -> list[Path]:
    """The .mcap files of a bag directory, or a one-line :class:`BagError`."""
    bag = Path(bag)
    if not bag.exists():
        raise BagError(f'{bag}: no such bag')
    if bag.is_file():
        if bag.suffix == '.mcap':
            return [bag]
        raise BagError(f'{bag}: not a bag (expected a rosbag2 directory or an .mcap file)')
    files = sorted(bag.glob('*.mcap'))
    if not files:
        raise BagError(f'{bag}: not a bag (no .mcap file in it)')
    return files


def metadata(bag: Path) -> dict:
    """The rosbag2 metadata (``rosbag2_bagfile_information``), or {} if it is missing."""
    path = Path(bag) / 'metadata.yaml'
    if not path.is_file():
        return {}
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError:
        raise BagError(f'{path}: metadata.yaml is not valid YAML') from None
    return data.get('rosbag2_bagfile_information', {}) if isinstance(data, dict) else {}


def custom_data(bag: Path) -> dict[str, str]:
    return dict(metadata(bag).get('custom_data') or {})


def iter_raw(bag: Path, topics: Iterable[str] | None = None):
    """(topic, log_time_ns, raw bytes) in file order; a damaged file is a BagError."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    wanted = None if topics is None else set(topics)
    for path in mcap_files(bag):
        if path.stat().st_size == 0:
            raise BagError(f'{path}: empty file, not an MCAP bag')
        try:
            with path.open('rb') as fh:
                reader = make_reader(fh)
                for _, channel, message in reader.iter_messages(topics=wanted, log_time_order=False):
                    yield channel.topic, message.log_time, message.data
        except (McapError, struct.error, ValueError, EOFError) as exc:
            raise BagError(f'{path}: damaged or truncated MCAP file ({exc}); '
                           'try tsm-bag-recover') from None


def read_series(bag: Path, topics: Iterable[str]) -> dict[str, Series]:
    """Decode the given JointState topics; each topic's messages sorted by stamp."""
    topics = list(topics)
    rows: dict[str, list] = {t: [] for t in topics}
    for topic, _, raw in iter_raw(bag, topics):
        rows[topic].append(decode_joint_state(raw))
    out: dict[str, Series] = {}
    for topic, msgs in rows.items():
        if not msgs:
            raise BagError(f'{bag}: no messages on {topic}')
        msgs.sort(key=lambda m: m[0])
        names = msgs[0][1]

        def arr(i: int) -> np.ndarray:
            width = max(len(m[i]) for m in msgs)
            if any(len(m[i]) != width for m in msgs):
                raise BagError(f'{topic}: messages of different layouts')
            return np.array([m[i] for m in msgs], dtype=float).reshape(len(msgs), width)

        out[topic] = Series(topic, names, np.array([m[0] for m in msgs], dtype=np.int64),
                            arr(2), arr(3), arr(4))
    return out


def tracking(bag: Path) -> dict[str, np.ndarray]:
    """Reference, joint encoder and true joint angle on the common sample stamps."""
    s = read_series(bag, [c.REFERENCE, c.ENCODERS, c.TRUTH])
    ref, enc, tru = s[c.REFERENCE], s[c.ENCODERS], s[c.TRUTH]
    stamps = np.intersect1d(np.intersect1d(ref.stamps, enc.stamps), tru.stamps)
    if stamps.size == 0:
        raise BagError(f'{bag}: reference and encoder stamps never coincide')

    def pick(series: Series, field: str, name: str) -> np.ndarray:
        idx = np.searchsorted(series.stamps, stamps)
        return series.column(field, name)[idx]

    return {'t': stamps / 1e9, 'y_r': pick(ref, 'position', 'joint'),
            'y_enc': pick(enc, 'position', 'joint'), 'y': pick(tru, 'position', 'joint')}
