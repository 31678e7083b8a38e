# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What a sweep's trial costs beside its stepping, phase by phase (issue 23): prints the figures.

    .venv/bin/python bench/trial_overhead.py [--trials 3] [--duration 1] [--rate 1000]
        [--modes separate,in-process] [--bag both] [--domain fresh|fixed] [--fresh-graphs]
        [--json PATH]

For each deployment of ``--modes`` (``separate``: the four node processes; ``in-process``)
and with and without a bag, ``--trials`` trials (the sweep's controllers in turn at 3 kg, then
4 kg, ...) run one after another the way ``exosuit-sweep`` runs them (``sweep.run_sweep``);
``--domain fixed`` puts them all on one ROS domain, as a sweep on ``ROS_DOMAIN_ID`` does,
``fresh`` gives each a free one. In-process trials share the sweep's warm graph
(``live.WarmGraph``) unless ``--fresh-graphs``. Per trial it reports the wall time of each
phase (``LiveTrial.phases``), the stepping time (steps / the plant's ``lockstep_steps_per_s``)
and the overhead (the trial's wall time − stepping); the table gives the mean and the range
over the trials. In-process the plant steps inside the ``started`` phase (the spin that sends
autostart runs every node), so ``started`` + ``finished`` hold the stepping there.

Nothing here is a test: it prints what it measures. The machine is shared: the load average is
printed with the figures.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace
import json
import os
from pathlib import Path
import statistics
import tempfile
import time
from typing import Any

from exosuit_control.control.controllers import MODES
from exosuit_control.ros import interrupts
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.graph import isolated_domain
from exosuit_control.trials.live import TrialResult
from exosuit_control.trials.sweep import run_sweep


def _load() -> str:
    return ' '.join(f'{x:.1f}' for x in os.getloadavg())


def measure(mode: str, bag: bool, trials: int, duration: float, rate: float,
            domain: int | None, warm: bool = True) -> list[dict[str, Any]]:
    """Run ``trials`` trials as a sweep; return each one's phases, stepping and wall time."""
    base = TrialConfig(payload_kg=3.0, duration_s=duration, rate_hz=rate,
                       deployment='in-process' if mode == 'in-process' else 'separate')
    configs = [replace(base, controller=MODES[k % len(MODES)], payload_kg=3.0 + k // len(MODES))
               for k in range(trials)]
    rows: list[dict[str, Any]] = []
    results: list[TrialResult] = []
    with tempfile.TemporaryDirectory(prefix='exosuit-overhead-') as tmp:
        # The same loop exosuit-sweep runs; its progress lines are not printed.
        run_sweep(configs, Path(tmp), domain=domain, log=lambda *a, **k: None, bagged=bag,
                  on_result=results.append, warm=warm)
    for config, result in zip(configs, results):
        phases = dict(result.phases)
        wall = sum(phases.values())
        stepping = config.steps / result.summary.lockstep_steps_per_s
        rows.append({'controller': config.controller, 'phases': phases, 'wall': wall,
                     'stepping': stepping, 'overhead': wall - stepping})
    return rows


def report(label: str, rows: Sequence[dict[str, Any]]) -> None:
    longest = max(rows, key=lambda row: len(row['phases']))['phases']  # in the trial's order
    phases = list(dict.fromkeys([*longest, *(p for row in rows for p in row['phases'])]))
    print(f'\n{label}: {len(rows)} trials (load {_load()})')
    print('| phase | mean s | min s | max s |\n|---|---|---|---|')  # a phase absent: 0 s
    for name, values in ([(p, [row['phases'].get(p, 0.0) for row in rows]) for p in phases]
                         + [(k, [row[k] for row in rows])
                            for k in ('wall', 'stepping', 'overhead')]):
        print(f'| {name} | {statistics.fmean(values):.2f} | {min(values):.2f} | '
              f'{max(values):.2f} |')


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=3)
    parser.add_argument('--duration', type=float, default=1.0, metavar='S')
    parser.add_argument('--rate', type=float, default=1000.0, metavar='HZ')
    parser.add_argument('--modes', default='separate,in-process')
    parser.add_argument('--bag', choices=('both', 'yes', 'no'), default='both')
    parser.add_argument('--domain', choices=('fresh', 'fixed'), default='fresh',
                        help='fresh: each trial on a free ROS domain; fixed: all on one, as '
                        'a sweep on ROS_DOMAIN_ID (default: %(default)s)')
    parser.add_argument('--fresh-graphs', action='store_true',
                        help="in-process: a fresh graph per trial, not the sweep's warm one")
    parser.add_argument('--json', type=Path, metavar='PATH')
    args = parser.parse_args(argv)
    interrupts.install()
    bags = {'both': (True, False), 'yes': (True,), 'no': (False,)}[args.bag]
    found: dict[str, Any] = {'load_before': _load(), 'runs': {}}
    print(f'trial_overhead: {args.trials} trials of {args.duration:g} s at {args.rate:g} Hz, '
          f'{args.domain} domain, load {_load()}')
    for mode in args.modes.split(','):
        for bag in bags:
            label = f'{mode}, {"bag" if bag else "no bag"}'
            began = time.perf_counter()
            if args.domain == 'fixed':
                with isolated_domain() as domain:
                    rows = measure(mode, bag, args.trials, args.duration, args.rate, domain,
                                   not args.fresh_graphs)
            else:
                rows = measure(mode, bag, args.trials, args.duration, args.rate, None,
                               not args.fresh_graphs)
            report(f'{label} ({time.perf_counter() - began:.1f} s in all)', rows)
            found['runs'][label] = rows
    if args.json:
        args.json.write_text(json.dumps(found, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
