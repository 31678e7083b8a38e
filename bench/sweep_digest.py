# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
sha256 of a sweep's ``summary.csv`` and of its bags' messages: two sweeps compared by digest.

    .venv/bin/python bench/sweep_digest.py DIR [DIR2]

A bag's digest is over its topics in order, each topic's name and then each stamp's first
message bytes in stamp order (``whatif.first_by_stamp``: a resend repeats a sample, and whether
one happened is wall-clock timing), the wall-clock topics (``/diagnostics``,
``/parameter_events``) left out. With two directories it says whether they are the same.
"""

from __future__ import annotations

from collections.abc import Sequence
import hashlib
from pathlib import Path
import sys

from exosuit_control.data.bags import read_bag
from exosuit_control.trials.whatif import first_by_stamp

WALL_CLOCK_TOPICS = ('/diagnostics', '/parameter_events')


def bag_digest(path: Path) -> str:
    bag = read_bag(path)
    digest = hashlib.sha256()
    for topic in sorted(set(bag.topics) - set(WALL_CLOCK_TOPICS)):
        digest.update(topic.encode() + b'\0')
        for stamp, data in sorted(first_by_stamp(bag, topic).items()):
            digest.update(stamp.to_bytes(8, 'little', signed=True) + data)
    return digest.hexdigest()


def digests(out: Path) -> dict[str, str]:
    found = {'summary.csv': hashlib.sha256((out / 'summary.csv').read_bytes()).hexdigest()}
    for bag in sorted((out / 'bags').iterdir()):
        found[f'bags/{bag.name}'] = bag_digest(bag)
    return found


def main(argv: Sequence[str] | None = None) -> int:
    dirs = [Path(a) for a in (sys.argv[1:] if argv is None else argv)]
    tables = [digests(d) for d in dirs]
    for name in tables[0]:
        print(f'{name}: {"  ".join(t.get(name, "-")[:16] for t in tables)}')
    if len(tables) > 1:
        same = all(t == tables[0] for t in tables[1:])
        print('identical' if same else 'DIFFERENT')
        return 0 if same else 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
