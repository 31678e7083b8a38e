# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
exosuit-study: a study over wearers, payloads, controllers, sensors and seeds, on Dask.

The study (``study_spec.StudySpec``) comes from a YAML file (``--spec``) and/or the options,
and is checked before anything runs. Every trial runs in-process (private context, lockstep) on
a Dask worker: by default those of a local cluster of ``--workers`` processes (127.0.0.1 only),
or of an existing cluster (``--scheduler tcp://HOST:8786``); ``--workers 0`` runs them here, one
after another. Each row is appended to ``DIR/table.csv`` as its trial finishes;
``--resume`` runs what is missing. At the end ``DIR/table.parquet`` and the population figures
(``study_report``) are written. docs/studies.md tells the rest.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from concurrent.futures import CancelledError
import contextlib
from dataclasses import replace
import os
from pathlib import Path
import sys
import time
from typing import TYPE_CHECKING

from exosuit_control.control.controllers import MODES
from exosuit_control.control.estimators import ESTIMATOR_KINDS
from exosuit_control.ros import interrupts
from exosuit_control.trials.study_engine import Progress, run_serial, SPEC, StudyTable, TABLE
from exosuit_control.trials.study_spec import (
    BAG_CHOICES,
    load_spec,
    spec_from_mapping,
    SpecError,
    StudySpec,
)
from exosuit_control.trials.study_spec import (
    trials as expand,
)
from exosuit_sim.plant_backend import PLANT_MODELS
from exosuit_sim.reference import REFERENCE_KINDS
from exosuit_sim.sensors import SENSOR_PRESETS

if TYPE_CHECKING:
    from distributed import Client  # only with a cluster: Dask is imported then

OPTIONS = {'wearers': '--wearers', 'seed': '--seed', 'plants': '--plants',
           'payloads': '--payloads',
           'controllers': '--controllers', 'estimators': '--estimators',
           'sensors': '--sensors', 'seeds': '--seeds', 'gc_errors': '--gc-error',
           'references': '--reference', 'duration': '--duration', 'rate': '--rate',
           'sample': '--sample'}
"""Each spec field's option."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='exosuit-study', description=__doc__.split('\n\n')[0])
    parser.add_argument('--spec', type=Path, metavar='FILE',
                        help='the study as YAML (its keys: the options below without --, '
                        'gc_errors for --gc-error, references for --reference); options given '
                        'as well win')
    add = parser.add_argument
    add('--wearers', type=int, metavar='N', help='simulated wearers drawn from the adult '
        "population (0: the paper's arm alone; default: 0)")
    add('--seed', type=int, metavar='S', help="the population's seed (default: 0)")
    add('--plants', nargs='+', metavar='MODEL', help=f'plant back ends, of '
        f'{", ".join(PLANT_MODELS)}; {PLANT_MODELS[1]} with --wearers 0 only (arm26 is one '
        f'arm) (default: {PLANT_MODELS[0]})')
    add('--payloads', type=float, nargs='+', metavar='KG', help='payloads, kg (default: 0)')
    add('--controllers', nargs='+', metavar='LAW', help=f'of {", ".join(MODES)} '
        '(default: gc agc)')
    add('--estimators', nargs='+', metavar='KIND', help=f'AGC\'s, of {", ".join(ESTIMATOR_KINDS)}'
        ' (default: least_squares)')
    add('--sensors', nargs='+', metavar='PRESET', help=f'of {", ".join(SENSOR_PRESETS)} '
        '(default: ideal)')
    add('--seeds', type=int, nargs='+', metavar='N', help='sensor noise seeds (default: 0)')
    add('--gc-error', type=float, nargs='+', metavar='FRACTION', help="GC's m_e and l_c off by "
        'this fraction of what it is told (default: 0)')
    add('--reference', nargs='+', metavar='KIND', help=f'of {", ".join(REFERENCE_KINDS)} '
        '(default: flex)')
    add('--duration', type=float, metavar='S', help='each trial, s of sim time (default: 4)')
    add('--rate', type=float, metavar='HZ', help='sample and control rate (default: 1000)')
    add('--sample', type=int, metavar='K', help="a random K of the grid's trials, drawn with "
        '--seed (default: 0, all of them)')
    add('--out', type=Path, required=True, metavar='DIR',
        help='the study directory: table.csv, table.parquet, runs.jsonl, figures, bags/')
    add('--resume', action='store_true',
        help='complete the study in DIR: run only the trials missing from its table')
    add('--workers', type=int, default=os.cpu_count() or 1, metavar='N',
        help='worker processes of the local cluster; 0 runs the trials here, one after '
        'another (default: one per core, %(default)s)')
    add('--scheduler', metavar='ADDRESS',
        help='run on this Dask scheduler (tcp://HOST:8786) instead of a local cluster')
    add('--bags', choices=BAG_CHOICES, default='none',
        help='record bags (where the worker runs, DIR/bags/<key>): none, failed trials only '
        '(run again with a bag), or all (default: %(default)s)')
    return parser


def spec_of(parser: argparse.ArgumentParser, args: argparse.Namespace) -> StudySpec:
    """Return the study the file and the options say; argparse's error naming the field."""
    doc: dict[str, object] = {}
    try:
        if args.spec is not None:
            doc = load_spec(args.spec).to_json()
        saved = args.out / SPEC
        if args.resume and args.spec is None and saved.is_file():
            doc = load_spec(saved).to_json()
        given = {field: getattr(args, option[2:].replace('-', '_'))
                 for field, option in OPTIONS.items()}
        doc.update({k: v for k, v in given.items() if v is not None})
        return spec_from_mapping(doc)
    except SpecError as exc:
        field = str(exc).split(':', 1)[0]
        where = OPTIONS.get(field, '--spec')
        parser.error(f'{field} ({where}): {str(exc).split(":", 1)[1].strip()}'
                     if field in OPTIONS else str(exc))
    raise AssertionError('unreachable')


def _save_spec(path: Path, spec: StudySpec) -> None:
    import yaml

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(spec.to_json(), sort_keys=False))


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    spec = spec_of(parser, args)
    if args.workers < 0:
        parser.error(f'argument --workers: must be >= 0, got {args.workers}')
    out: Path = args.out
    if (out / TABLE).is_file() and not args.resume:
        parser.error(f'argument --out: {out} holds a study already: --resume completes it '
                     '(or choose another --out)')
    saved = out / SPEC
    if args.resume and saved.is_file():
        try:
            before = load_spec(saved)
        except SpecError as exc:
            parser.error(f'argument --resume: {saved}: {exc}')
        if before != spec:
            changed = [k for k, v in spec.to_json().items() if before.to_json()[k] != v]
            parser.error(f'argument --resume: the study differs from {saved} in '
                         f'{", ".join(changed)}; resume it as it was, or use another --out')
    trials = expand(spec)
    bags = (out / 'bags').resolve()
    if args.bags != 'none':
        trials = [replace(t, bag=str(bags / t.key), record_failed=args.bags == 'failed')
                  for t in trials]
    try:
        table = StudyTable(out)
    except ValueError as exc:
        parser.error(f'argument --out: {exc}')
    missing = [t for t in trials if t.key not in table.keys]
    interrupts.install()
    where = (f'the scheduler at {args.scheduler}' if args.scheduler
             else 'this process' if args.workers == 0
             else f'a local cluster of {args.workers} workers')
    client_ctx: contextlib.AbstractContextManager[Client] | None = None
    try:
        if args.scheduler is not None or args.workers > 0:
            from exosuit_control.trials.study_dask import connect

            client_ctx = connect(args.workers, args.scheduler)
            try:
                client = client_ctx.__enter__()
            except OSError as exc:
                client_ctx = None
                parser.error(f'argument --scheduler: {exc}')
        _save_spec(saved, spec)
        print(f'exosuit-study: {len(trials)} trials ({len(missing)} to run) of '
              f'{max(spec.wearers, 1)} wearer(s), {spec.duration:g} s at {spec.rate:g} Hz, on '
              f'{where}; table {out / TABLE}', flush=True)
        progress = Progress(total=len(trials), already=len(trials) - len(missing))
        began = time.monotonic()
        with table.appending() as append:
            if client_ctx is None:
                run_serial(missing, append, progress)
            else:
                from exosuit_control.trials.study_dask import dashboard_link, run_dask

                link = dashboard_link(client)
                if link:
                    print(f'dashboard: {link}', flush=True)
                run_dask(client, missing, append, progress)
        print(f'{len(missing)} trials in {time.monotonic() - began:.1f} s, '
              f'{progress.failed} failed', flush=True)
    except KeyboardInterrupt:
        print(f'\ninterrupted: {len(table.keys)} of {len(trials)} trials are in {out / TABLE}; '
              f'`exosuit-study --out {out} --resume` runs the rest', file=sys.stderr)
        return 130
    except (OSError, CancelledError) as exc:  # the cluster went away: not the trials' failure
        print(f'\nerror: the cluster failed ({type(exc).__name__}: {exc}): {len(table.keys)} '
              f'of {len(trials)} trials are in {out / TABLE}; `exosuit-study --out {out} '
              '--resume` runs the rest', file=sys.stderr)
        return 1
    finally:
        if client_ctx is not None:
            client_ctx.__exit__(None, None, None)
    files = [table.write_parquet()]
    from exosuit_control.trials.study_report import write_report

    files += write_report(out)
    print('wrote ' + ', '.join(str(f.relative_to(out)) for f in files), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
