# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
exosuit-report: rebuild a sweep's summary and figures from its bags alone (no node runs).

Given a study's directory (``exosuit-study``), it draws the population figures and summary from
the study's table instead (``study_report``).

Each bag gives back its trial's configuration (the bag's custom data) and the recording a live
observer made of it (``recording.recording_from_bag``); ``results.write_results`` does the rest,
the same code the sweep runs on its live recordings.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
import sys

from exosuit_control.trials.config import TrialError
from exosuit_control.trials.results import load_trial, write_results
from exosuit_control.trials.study_report import is_study, write_report
from exosuit_control.trials.summary import summarise


def is_bag(path: Path) -> bool:
    return path.is_dir() and ((path / 'metadata.yaml').is_file()
                              or any(path.glob('*.mcap')) or any(path.glob('*.db3')))


def find_bags(paths: Sequence[Path]) -> list[Path]:
    """Bags named, or found in a named directory (or its ``bags/``), in name order."""
    found = []
    for path in paths:
        if is_bag(path):
            found.append(path)
            continue
        for folder in (path / 'bags', path):
            children = sorted(p for p in folder.iterdir() if is_bag(p)) if folder.is_dir() else []
            if children:
                found += children
                break
        else:
            raise ValueError(f'{path} is neither a bag nor a directory with bags')
    return found


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='exosuit-report', description=__doc__.split('\n\n')[0])
    parser.add_argument('paths', type=Path, nargs='+', metavar='BAG|DIR',
                        help="bags, or directories holding bags (a sweep's DIR: its DIR/bags), "
                        "or a study's DIR (exosuit-study): its population figures")
    parser.add_argument('--out', type=Path, metavar='DIR',
                        help='where to write summary.json, summary.csv and the figures '
                        '(default: the DIR given, when one DIR is given)')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    out = args.out
    if len(args.paths) == 1 and is_study(args.paths[0]):  # exosuit-study's DIR: its table
        try:
            files = write_report(args.paths[0], out)
        except (OSError, ValueError) as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 1
        print('study; wrote ' + ', '.join(str(f) for f in files))
        return 0
    if out is None:
        if len(args.paths) != 1 or is_bag(args.paths[0]):
            parser.error('argument --out: needed unless one sweep directory is given')
        out = args.paths[0]
    try:
        bags = find_bags(args.paths)
    except (OSError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    trials, bad = [], []
    for path in bags:
        print(f'reading {path} ...', flush=True)
        try:
            trial = load_trial(path)
            summarise(trial.config, trial.recording)  # a bag that cannot be summarised is bad
        except (OSError, ValueError, TrialError) as exc:
            print(f'error: {path}: {exc}', file=sys.stderr)
            bad.append(path)
            continue
        trials.append(trial)
    if not trials:
        print('error: no bag could be read', file=sys.stderr)
        return 1
    try:
        files = write_results(out, trials)
    except (OSError, ValueError, TrialError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    print(f'{len(trials)} bags; wrote ' + ', '.join(str(f) for f in files))
    if bad:
        print(f'error: {len(bad)} bad bags left out: {", ".join(str(b) for b in bad)}',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
