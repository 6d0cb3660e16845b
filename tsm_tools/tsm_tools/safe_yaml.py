"""One reader for every YAML file the tools take: parameter, scenario, sweep and tune
specs, limits files and bag metadata.

A file is refused in one line (:class:`YamlError`) before it is built into objects when
it is larger than ``max_bytes``, not UTF-8, nested deeper than ``max_depth``, or when its
aliases would expand it past ``max_nodes`` (a "billion laughs": 387 bytes can stand for
10⁹ nodes, which every walk over the result then visits). The checks run over libyaml's
event stream, which keeps its own stacks: a deep file cannot overflow the C stack there
(the composer that builds the document would, rc 139).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

# Fast when PyYAML has libyaml (a run's metadata holds every node's parameters).
_PARSER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)

MAX_BYTES = 8 * 1024 * 1024
MAX_DEPTH = 64          # a parameter file nests a few levels; the run's metadata five
MAX_NODES = 1_000_000   # after aliases are expanded


class YamlError(ValueError):
    """A YAML file refused, in one line naming it and what is wrong."""


def decode(data: bytes, source: str, *, max_bytes: int = MAX_BYTES) -> str:
    """``data`` as UTF-8 text, or a one-line refusal."""
    if len(data) > max_bytes:
        raise YamlError(f'{source}: {len(data)} bytes, more than the {max_bytes} a YAML file may hold here')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise YamlError(f'{source}: not UTF-8 text (byte {exc.start})') from None


def read_text(path: Path, source: str | None = None, *, max_bytes: int = MAX_BYTES) -> str:
    """The file's text, read at most ``max_bytes`` + 1 bytes far; OSError passes through."""
    with open(path, 'rb') as f:
        data = f.read(max_bytes + 1)
    return decode(data, source or str(path), max_bytes=max_bytes)


def check(text: str, source: str, *, max_depth: int = MAX_DEPTH, max_nodes: int = MAX_NODES) -> None:
    """Refuse ``text`` if it nests deeper than ``max_depth``, its aliases expand it past
    ``max_nodes``, or an alias refers to a collection it is inside. Syntax errors are
    left to the loader, which words them."""
    sizes: dict[str, int] = {}          # anchor -> expanded node count
    stack: list[list] = [[None, 0]]     # the stream, then each open collection: [anchor, nodes so far]
    open_anchors: set[str] = set()      # anchors of collections not yet closed
    try:
        for event in yaml.parse(text, Loader=_PARSER):
            kind = type(event)
            if kind is yaml.MappingStartEvent or kind is yaml.SequenceStartEvent:
                if len(stack) > max_depth:
                    raise YamlError(f'{source}: nested deeper than {max_depth} levels')
                stack.append([event.anchor, 1])
                if event.anchor is not None:
                    open_anchors.add(event.anchor)
                continue
            if kind is yaml.MappingEndEvent or kind is yaml.SequenceEndEvent:
                anchor, n = stack.pop()
                if anchor is not None:
                    sizes[anchor] = n
                    open_anchors.discard(anchor)
            elif kind is yaml.AliasEvent:
                if event.anchor in open_anchors:
                    raise YamlError(f'{source}: an alias refers to a collection it is inside '
                                    f'(*{event.anchor}): the document would be infinite')
                n = sizes.get(event.anchor, 1)
            elif kind is yaml.ScalarEvent:
                n = 1
                if event.anchor is not None:
                    sizes[event.anchor] = 1
            else:
                continue
            stack[-1][1] += n
            if stack[-1][1] > max_nodes:
                raise YamlError(f'{source}: its aliases expand it past {max_nodes} nodes')
    except yaml.YAMLError:
        return


def load(text: str, source: str, *, loader: type = _PARSER, max_depth: int = MAX_DEPTH,
         max_nodes: int = MAX_NODES) -> Any:
    """The checked document of ``text`` (``loader``: a PyYAML safe loader class).

    A syntax error is a one-line :class:`YamlError` naming ``source``.
    """
    check(text, source, max_depth=max_depth, max_nodes=max_nodes)
    try:
        return yaml.load(text, Loader=loader)
    except yaml.YAMLError as exc:
        raise YamlError(f'{source}: not valid YAML ({str(exc).splitlines()[0]})') from None


def load_file(path: Path, source: str | None = None, *, loader: type = _PARSER,
              max_bytes: int = MAX_BYTES) -> Any:
    """:func:`load` of a file; OSError passes through for the caller to word."""
    source = source or str(path)
    return load(read_text(path, source, max_bytes=max_bytes), source, loader=loader)
