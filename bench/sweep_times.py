# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
How long the sweep command takes, whole, and what of it is stepping (issue 23): prints figures.

    .venv/bin/python bench/sweep_times.py [--payloads 0 3 5 10] [--modes separate,in-process]
        [--repeat N] [--json PATH]

Runs ``exosuit-sweep --payloads ... --out DIR`` (and with ``--in-process``) as a user does, one
after the other, and reads back what the sweep wrote: each trial's wall time (``runs.jsonl``,
from its start to its row, the warm graph's start-up in the first) and stepping time (its steps
at the plant's own ``lockstep_steps_per_s``, ``summary.json``). Reported per command: the
command's wall time (Python's start and the figures included), the trials', the stepping, and
the overhead of each trial (its wall time − its stepping). ``--repeat N`` runs the modes in
turn N times (separate, in-process, separate, ...): this shared machine's speed drifts by half
between two minutes, so one run says little; each command's median run (by its wall time) is
what the README and docs/performance.md show, with the range of the others, rendered from the
JSON (``tools/generate_docs.py``).

Nothing here is a test: it prints what it measures. The machine is shared: the load average is
printed with the figures.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import json
import os
from pathlib import Path
import statistics
import subprocess
import tempfile
import time
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _load() -> str:
    return ' '.join(f'{x:.1f}' for x in os.getloadavg())


def sweep_command() -> list[str]:
    """Return the installed ``exosuit-sweep``, where ``ros2 run`` finds it."""
    from exosuit_control.trials.graph import executable

    try:
        return executable('exosuit-sweep')
    except KeyError:  # not in the ROS layout, and no module to run instead
        raise SystemExit('exosuit-sweep is not installed: run ./scripts/bootstrap') from None


def measure(payloads: Sequence[str], in_process: bool) -> dict[str, Any]:
    """Run the sweep once; return its figures."""
    with tempfile.TemporaryDirectory(prefix='exosuit-sweep-times-') as tmp:
        out = Path(tmp, 'sweep')
        cmd = [*sweep_command(), '--payloads', *payloads, '--out', str(out),
               *(['--in-process'] if in_process else [])]
        load = _load()
        began = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - began
        trials = json.loads((out / 'summary.json').read_text())['trials']
        runs = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    stepping = [t['summary']['steps'] / t['summary']['lockstep_steps_per_s'] for t in trials]
    walls = [float(r['wall_s']) for r in runs]
    return {'command': ' '.join(['exosuit-sweep', '--payloads', *payloads, '--out', 'DIR',
                                 *(['--in-process'] if in_process else [])]),
            'load_before': load, 'wall_s': wall, 'trials_s': sum(walls),
            'stepping_s': sum(stepping), 'trials': len(trials),
            'overhead_s': [w - s for w, s in zip(walls, stepping)]}


def report(figures: dict[str, Any]) -> None:
    overhead = figures['overhead_s']
    print(f"{figures['command']} (load {figures['load_before']}): "
          f"{figures['wall_s']:.1f} s in all, {figures['trials_s']:.1f} s for "
          f"{figures['trials']} trials, {figures['stepping_s']:.1f} s stepping; overhead a "
          f'trial {statistics.fmean(overhead):.2f} s (first {overhead[0]:.2f} s, then '
          f'{min(overhead[1:], default=0):.2f}–{max(overhead[1:], default=0):.2f} s)')


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--payloads', nargs='+', default=['0', '3', '5', '10'])
    parser.add_argument('--modes', default='separate,in-process')
    parser.add_argument('--repeat', type=int, default=1, metavar='N')
    parser.add_argument('--json', type=Path, metavar='PATH')
    args = parser.parse_args(argv)
    found: list[dict[str, Any]] = []
    for _ in range(args.repeat):
        for mode in args.modes.split(','):
            figures = measure(args.payloads, mode == 'in-process')
            report(figures)
            found.append(figures)
    if args.json:
        args.json.write_text(json.dumps({'date': time.strftime('%Y-%m-%d'), 'runs': found,
                                         'load_after': _load()}, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
