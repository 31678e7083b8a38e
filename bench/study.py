# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
exosuit-study's throughput and overhead against the serial sweep, measured: prints the figures.

    .venv/bin/python bench/study.py [--trials 8] [--duration 4] [--rate 1000] [--workers 1 2]
        [--json PATH]
    .venv/bin/python bench/study.py --trials 1000 --duration 0.5 --rate 200 --workers 2 \
        --only study      # a long study to completion: wall time, client memory

The same trials (a study of ``--trials`` wearers, GC only: one trial per wearer) run

* ``serial``: one after another in this process through ``live.record_trial`` (in-process,
  a fresh graph each: ``exosuit-sweep --in-process --fresh-graphs`` per trial, no engine), the
  reference;
* ``serial sweep, warm graph``: the same through ``sweep.run_sweep`` without bags, on one warm
  graph (``exosuit-sweep --in-process``'s default);
* ``study N``: ``exosuit-study`` as a command on a local cluster of N workers (start-up and the
  cluster's included), for each N of ``--workers`` (0: the engine without Dask, serially).

Throughput is trials/minute of wall time, start-up included; the engine's overhead per trial is
(wall of ``study 1`` − wall of ``serial``) / trials, and, without the fixed start-up, the mean
of the trials' own wall time on the worker (``runs.jsonl``) against the serial mean. The
client's resident memory is sampled once a second against the rows in its table.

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
import sys
import tempfile
import time
from typing import Any

from exosuit_control.trials.graph import package_prefix
from exosuit_control.trials.study_spec import StudySpec, trials


def _load() -> str:
    return ' '.join(f'{x:.1f}' for x in os.getloadavg())


def _rss_mb(pid: int) -> float:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float('nan')


def serial(spec: StudySpec) -> dict[str, float]:
    """Run the study's trials one after another here, without the engine."""
    from exosuit_control.trials.live import record_trial

    walls = []
    began = time.perf_counter()
    for trial in trials(spec):
        start = time.perf_counter()
        record_trial(trial.config, announce=lambda _t: None)
        walls.append(time.perf_counter() - start)
    wall = time.perf_counter() - began
    return {'wall_s': wall, 'mean_trial_s': statistics.fmean(walls),
            'median_trial_s': statistics.median(walls)}


def serial_warm(spec: StudySpec) -> dict[str, float]:
    """Run the study's trials as ``exosuit-sweep --in-process`` runs them: one warm graph."""
    from exosuit_control.trials.sweep import run_sweep

    walls: list[float] = []
    began = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix='bench-study-warm-') as tmp:
        run_sweep([t.config for t in trials(spec)], Path(tmp), log=lambda *a, **k: None,
                  bagged=False, on_result=lambda _r: walls.append(time.perf_counter()))
    wall = time.perf_counter() - began
    each = [b - a for a, b in zip([began, *walls], walls)]
    return {'wall_s': wall, 'mean_trial_s': statistics.fmean(each),
            'median_trial_s': statistics.median(each)}


def study(spec: StudySpec, workers: int, out: Path) -> dict[str, Any]:
    """Run ``exosuit-study`` on ``workers`` local workers into ``out``; its wall and memory."""
    prefix = package_prefix()
    assert prefix is not None, 'run scripts/bootstrap first'
    cmd = [str(prefix / 'lib' / 'exosuit_control' / 'exosuit-study'),
           '--wearers', str(spec.wearers), '--controllers', 'gc', '--duration',
           str(spec.duration), '--rate', str(spec.rate), '--workers', str(workers),
           '--out', str(out)]
    env = os.environ.copy()
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    memory: list[tuple[int, float]] = []
    began = time.perf_counter()
    with (out.parent / f'{out.name}.log').open('w') as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            while proc.poll() is None:
                table = out / 'table.csv'
                rows = (max(0, len(table.read_bytes().splitlines()) - 1)
                        if table.is_file() else 0)
                memory.append((rows, _rss_mb(proc.pid)))
                time.sleep(1.0)
        finally:
            if proc.poll() is None:
                proc.terminate()
            proc.wait()
    wall = time.perf_counter() - began
    if proc.returncode != 0:
        raise SystemExit(f'exosuit-study failed: see {out.parent / (out.name + ".log")}')
    runs = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    return {'wall_s': wall, 'mean_trial_s': statistics.fmean(r['wall_s'] for r in runs),
            'median_trial_s': statistics.median(r['wall_s'] for r in runs),
            'trials': len(runs), 'failed': sum(r['status'] != 'ok' for r in runs),
            'memory': memory}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=8)
    parser.add_argument('--duration', type=float, default=4.0)
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--workers', type=int, nargs='+', default=[1, 2])
    parser.add_argument('--only', choices=('all', 'study'), default='all',
                        help='study: skip the serial reference')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args(argv)
    spec = StudySpec(wearers=args.trials, controllers=('gc',), duration=args.duration,
                     rate=args.rate)
    n = args.trials
    results: dict[str, Any] = {'trials': n, 'duration_s': args.duration, 'rate_hz': args.rate,
                               'load_before': _load(), 'cores': os.cpu_count()}
    print(f'{n} trials of {args.duration:g} s at {args.rate:g} Hz; load {_load()}', flush=True)
    ref: dict[str, float] | None = None
    if args.only == 'all':
        results['serial'] = ref = serial(spec)
        print(f'serial: {ref["wall_s"]:.1f} s, {60.0 * n / ref["wall_s"]:.1f} trials/min, '
              f'{ref["mean_trial_s"]:.2f} s a trial; load {_load()}', flush=True)
        results['serial_warm'] = warm = serial_warm(spec)
        print(f'serial sweep, warm graph: {warm["wall_s"]:.1f} s, '
              f'{60.0 * n / warm["wall_s"]:.1f} trials/min, {warm["mean_trial_s"]:.2f} s a '
              f'trial; load {_load()}', flush=True)
    with tempfile.TemporaryDirectory(prefix='bench-study-') as tmp:
        for workers in args.workers:
            got = study(spec, workers, Path(tmp) / f'w{workers}')
            results[f'study_{workers}'] = got
            wall, mean, memory = got['wall_s'], got['mean_trial_s'], got['memory']
            rss = [m for _, m in memory]
            line = (f'study on {workers} worker(s): {wall:.1f} s, {60.0 * n / wall:.1f} '
                    f'trials/min, {mean:.2f} s a trial on the worker, {got["failed"]} failed; '
                    f'client RSS {min(rss):.0f}–{max(rss):.0f} MB')
            if ref is not None:
                overhead = (wall - ref['wall_s']) / n
                line += (f'; {ref["wall_s"] / wall:.2f}× serial; overhead {overhead:+.2f} s a '
                         f'trial ({100.0 * overhead / ref["mean_trial_s"]:+.1f} % of a serial '
                         f'trial), on the worker {mean - ref["mean_trial_s"]:+.3f} s')
            if 'serial_warm' in results:
                line += f'; {results["serial_warm"]["wall_s"] / wall:.2f}× the warm sweep'
            print(line + f'; load {_load()}', flush=True)
    results['load_after'] = _load()
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
