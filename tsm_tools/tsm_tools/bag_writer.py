"""Writing TSM bags: rosbags' rosbag2 writer with small, flushed MCAP chunks.

rosbags keeps a chunk in memory until it holds 1 MiB (about 7 s of a TSM run) and
leaves the file to Python's buffering. A recorder killed with SIGKILL would lose all of
that. Here a chunk is closed and flushed to the OS every 64 KiB (under half a second of
sim time), so a killed recording keeps all but its last fraction of a second; the run's
metadata also goes to ``tsm-run.json`` beside the .mcap at start, so
``tsm-bag-recover`` can restore it.
"""

from __future__ import annotations

import json
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter

CHUNK_BYTES = 64 * 1024
RUN_FILE = 'tsm-run.json'


class _FlushingMcapWriter(McapWriter):
    def write(self, connection, timestamp: int, data) -> None:
        super().write(connection, timestamp, data)
        if self.chunk.bio.tell() >= CHUNK_BYTES:
            self.close_chunk()
            self.bio.flush()


class BagWriter(Writer):
    """A rosbag2 (version 9, MCAP) writer whose data survives a killed process."""

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _FlushingMcapWriter}

    def __init__(self, path: Path, *, custom: dict[str, str] | None = None) -> None:
        super().__init__(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._custom = dict(custom or {})
        for key, value in self._custom.items():
            self.set_custom_data(key, value)

    def open(self) -> None:
        super().open()
        (Path(self.path) / RUN_FILE).write_text(json.dumps(self._custom, indent=1))
