"""tsm-bag-recover: rebuild a readable bag from a recording that was cut short.

    tsm-bag-recover BAG [--out DIR]

A recorder killed with SIGKILL leaves no metadata.yaml and an .mcap without its summary,
perhaps ending inside a record. This reads every complete message (the chunk indexes
where they exist, the records themselves where not), writes them unchanged into a new
bag (default: BAG-recovered), and restores the run's metadata from tsm-run.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_typestore

from tsm_tools.bag import BagError, mcap_files
from tsm_tools.bag_writer import RUN_FILE, BagWriter
from tsm_tools.cli import CliError, fail
from tsm_tools.mcap_scan import McapFormatError, message_bytes, scan

PROG = 'tsm-bag-recover'


def recover(bag: Path, out: Path) -> dict[str, int]:
    if out.exists():
        raise CliError(f'{out} exists already; choose another --out')
    custom: dict[str, str] = {}
    run_file = bag / RUN_FILE if bag.is_dir() else None
    if run_file is not None and run_file.is_file():
        try:
            custom = {str(k): str(v) for k, v in json.loads(run_file.read_text()).items()}
        except ValueError:
            custom = {}
    counts: dict[str, int] = {}
    rows = []
    types: dict[str, str] = {}
    for path in mcap_files(bag):
        if path.stat().st_size == 0:
            continue
        try:
            s = scan(path)
        except McapFormatError as exc:
            raise BagError(f'{path}: {exc}') from None
        for cid, ch in s.channels.items():
            types[ch.topic] = ch.schema_name
            for part in s.parts.get(cid, []):
                for i in range(part.log_time.size):
                    rows.append((int(part.log_time[i]), ch.topic, message_bytes(part, i)))
    if not rows:
        raise BagError(f'{bag}: no complete message to recover')
    rows.sort(key=lambda r: r[0])
    custom['recovered_from'] = str(bag)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    writer = BagWriter(out, custom=custom)
    writer.open()
    conns = {t: writer.add_connection(t, ty, typestore=typestore) for t, ty in sorted(types.items())}
    for log_time, topic, raw in rows:
        writer.write(conns[topic], log_time, raw)
        counts[topic] = counts.get(topic, 0) + 1
    writer.close()
    return counts


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument('bag', type=Path)
    p.add_argument('--out', type=Path, help='the rebuilt bag (default: BAG-recovered)')
    args = p.parse_args(argv)
    try:
        out = args.out or args.bag.with_name(args.bag.name + '-recovered')
        counts = recover(args.bag, out)
        print(f'{out}: {sum(counts.values())} messages recovered')
        for topic, n in sorted(counts.items()):
            print(f'  {topic:24s} {n:8d}')
        return 0
    except (CliError, BagError) as exc:
        fail(PROG, str(exc))


if __name__ == '__main__':
    sys.exit(main())
