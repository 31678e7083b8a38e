# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A transmission stalled past its DDS lease, many times over: prints how soon assistance is back.

    .venv/bin/python bench/stall.py [--runs 20] [--load 0] [--json PATH] [--keep DIR]

Runs test/test_impostors.py's stall case (SIGSTOP of the transmission for 8 s in a real-time
graph at 200 Hz, then SIGCONT) ``--runs`` times, one after another, each a pytest process of its
own, with ``--load`` busy processes of this machine's (``while True: pass``) beside it, and
prints each run's seconds from SIGCONT to the first assisted motor command (what the test prints),
then min / median / max and the runs with no assistance within the test's 30 s (lock-outs). The
issue-17 target is 3 s. The test asserts only that assistance comes back, not how soon: a loaded
machine must not fail it for being slow.

Nothing here asserts; the load average is printed with each run. Needs the installed package
(``scripts/bootstrap``) on PATH as the suite does.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import json
import os
from pathlib import Path
import re
import statistics
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]
TEST = ('test/test_impostors.py::'
        'test_a_transmission_stalled_past_its_lease_is_paired_again_and_assists')
TARGET = 3.0
"""s: issue 17's target for assistance back after SIGCONT."""
BACK = re.compile(r'assistance back ([0-9.]+) s after SIGCONT')


def run_once(keep: Path | None = None) -> tuple[float | None, str]:
    """
    Run the stall case once; return (seconds until assistance, or None, the pytest outcome).

    The output of a run that failed or took longer than ``TARGET`` is written into ``keep``
    (``run-N.txt``), if given: the test prints the nodes' logs then.
    """
    done = subprocess.run([sys.executable, '-m', 'pytest', '-p', 'no:cacheprovider', '-q', '-s',
                           TEST], cwd=ROOT, capture_output=True, text=True, check=False)
    found = BACK.search(done.stdout)
    outcome = 'passed' if done.returncode == 0 else f'failed ({done.returncode})'
    seconds = float(found.group(1)) if found else None
    if keep is not None and (done.returncode != 0 or seconds is None or seconds > TARGET):
        keep.mkdir(parents=True, exist_ok=True)
        kept = keep / f'run-{len(list(keep.glob("run-*.txt"))) + 1}.txt'
        kept.write_text(done.stdout + done.stderr)
        outcome += f', output in {kept}'
    return seconds, outcome


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--load', type=int, default=0, metavar='N',
                        help='busy processes beside the runs (default: none)')
    parser.add_argument('--json', type=Path, metavar='PATH')
    parser.add_argument('--keep', type=Path, metavar='DIR',
                        help='write the output of each run that failed or was late into DIR')
    args = parser.parse_args(argv)
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            for _ in range(args.load)]
    runs: list[dict[str, object]] = []
    try:
        for k in range(args.runs):
            seconds, outcome = run_once(args.keep)
            load = os.getloadavg()[0]
            runs.append({'seconds': seconds, 'outcome': outcome, 'load': load})
            shown = 'no assistance' if seconds is None else f'{seconds:.2f} s'
            print(f'run {k + 1}/{args.runs}: {shown}, {outcome}, load {load:.1f}', flush=True)
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()
    back = [float(str(r['seconds'])) for r in runs if r['seconds'] is not None]
    if back:
        print(f'assistance back after SIGCONT: min {min(back):.2f} s, median '
              f'{statistics.median(back):.2f} s, max {max(back):.2f} s over {len(back)} runs; '
              f'over {TARGET:g} s: {sum(s > TARGET for s in back)}; '
              f'lock-outs: {len(runs) - len(back)}')
    if args.json:
        args.json.write_text(json.dumps({'load': args.load, 'runs': runs}, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
