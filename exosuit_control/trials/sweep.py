# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
exosuit-sweep: the paper's sweep through the node graph, one bag per trial, summary and plots.

Runs every condition (payload × controller, and × estimator for AGC; unassisted and GC do not
depend on the estimator and run once per payload) as a lockstep trial through the node
processes, recording each into ``DIR/bags/<trial>``, then writes ``DIR/summary.json``,
``DIR/summary.csv`` and the figures (``exosuit_control.trials.plots``) from what the trials'
observer recorded. ``exosuit-report DIR`` rebuilds the same files from the bags alone.
With several ``--sensors`` presets or ``--gc-error`` values (or a report of several sweeps)
the paper's table and figures are of the first condition, and ``DIR/study.json``,
``DIR/study.csv`` and the study figures compare them all (``results.write_study``).

The sweep is a study of the paper's grid: its trials are a ``study_spec.StudySpec``
(``paper_spec``: the paper's arm, payloads × controllers × estimators × presets × GC's errors)
expanded by the study's ``trials``, and each trial's row goes to ``DIR/table.csv`` (and its run
to ``DIR/runs.jsonl``) through the study engine's table as it finishes. By default the trials
run here, one after another (in node processes, or on one warm graph with ``--in-process``);
``--workers N`` runs them through the study engine on a local Dask cluster of N worker
processes, each trial on a fresh graph and recording its bag, and the summary and figures are
then made from the bags (as ``exosuit-report`` makes them): the same files.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
import contextlib
from dataclasses import replace
from pathlib import Path
import shutil
import time

from exosuit_control.control.controllers import MODES
from exosuit_control.control.estimators import ESTIMATOR_KINDS
from exosuit_control.data.storages import STORAGES
from exosuit_control.ros import interrupts
from exosuit_control.trials.cli import (
    add_deployment_arguments,
    add_gc_arguments,
    add_namespace_argument,
    add_plant_argument,
    add_sensor_arguments,
    check_deployment,
    check_node_parameters,
    check_positive,
    domain_from_environment,
    format_progress,
    format_swept,
    run_guarded,
    TRIAL_OPTIONS,
)
from exosuit_control.trials.config import DomainBusy, node_parameters, TrialConfig, TrialError
from exosuit_control.trials.live import record_trial, TrialResult, WarmGraph, WarmGraphs
from exosuit_control.trials.results import (
    EarlyFigures,
    load_trial,
    trial_name,
    TrialData,
    write_results,
)
from exosuit_control.trials.study_engine import (
    Add,
    Facts,
    failed_row,
    Progress,
    Row,
    row_key,
    row_of,
    run_facts,
    StudyTable,
    SWEEP_SPEC,
)
from exosuit_control.trials.study_spec import check, SpecError, StudySpec, StudyTrial
from exosuit_control.trials.study_spec import trials as study_trials
from exosuit_control.trials.summary import TrialSummary
from exosuit_sim.reference import REFERENCE_KINDS

DEFAULT_PAYLOADS = (0.0, 3.0, 5.0, 10.0)


def paper_spec(payloads: Sequence[float], controllers: Sequence[str],
               estimators: Sequence[str], base: TrialConfig, sensors: Sequence[str] = (),
               gc_errors: Sequence[float] = ()) -> StudySpec:
    """
    Return the sweep's grid as a study spec: the paper's arm (Table 2, no wearers).

    Under each of ``sensors`` (default: the base's preset); GC once for each of ``gc_errors``
    (default: the base's); ``base``'s seed, reference, duration, rate and plant back end.
    """
    return StudySpec(wearers=0, plants=(base.plant_model,),
                     payloads=tuple(float(p) for p in payloads),
                     controllers=tuple(controllers), estimators=tuple(estimators),
                     sensors=tuple(sensors or [base.sensors]), seeds=(base.seed,),
                     gc_errors=tuple(float(e) for e in gc_errors or [base.gc_error]),
                     references=(base.reference,), duration=base.duration_s, rate=base.rate_hz)


def conditions(payloads: Sequence[float], controllers: Sequence[str],
               estimators: Sequence[str], base: TrialConfig,
               sensors: Sequence[str] = (), gc_errors: Sequence[float] = ()) -> list[TrialConfig]:
    """
    Every trial of the sweep, in the order it runs: the study ``paper_spec`` gives, on ``base``.

    AGC once per estimator, GC once per error; unassisted and AGC take neither GC's error nor
    the payload it is told (``study_spec.trials``).
    """
    spec = paper_spec(payloads, controllers, estimators, base, sensors, gc_errors)
    return [t.config for t in study_trials(spec, base)]


def taken_bags(configs: Sequence[TrialConfig], out: Path) -> str | None:
    """Why the sweep may not write into ``out`` (it holds a bag of one of ``configs``), or None."""
    bags = out / 'bags'
    taken = [trial_name(c) for c in configs if (bags / trial_name(c)).exists()]
    if not taken:
        return None
    return (f'{bags} already holds {", ".join(taken)} and a bag is never overwritten: choose '
            f'another --out, or delete those bags (or all of {out}) to run them again')


def run_sweep(configs: Sequence[TrialConfig], out: Path, storage: str = 'mcap',
              log: Callable[..., object] = print, domain: int | None = None,
              resume: bool = False, bagged: bool = True,
              on_result: Callable[[TrialResult], object] | None = None,
              warm: bool = True, workers: int = 0, spec: StudySpec | None = None,
              on_trial: Callable[[TrialData], object] | None = None) -> list[TrialData]:
    """
    Run ``configs``, each recorded into ``out/bags``; return their data.

    Each trial's row (``study_engine``) is appended to ``out/table.csv`` as it finishes, its
    run to ``out/runs.jsonl``; a trial run again replaces its row. ``out/sweep.yaml`` has
    ``spec``, the study the configs are of (``paper_spec``), when given.

    ``domain``: every trial on it (``ROS_DOMAIN_ID``); None: each on a free one of its own, and a
    trial that finds another graph on its domain (``DomainBusy``) runs once more on another.
    ``resume``: a trial whose bag is complete is read from it, not run again; an incomplete one
    (the sweep was interrupted while it ran) is run again. ``bagged`` false: no bags (the
    bench's runs without a recorder); ``on_result`` hears of each trial run, ``on_trial`` of
    each trial's data once it is in (run or kept; on workers, all at the end).

    ``warm``: trials run one after another on one warm graph (``live.WarmGraph``: its domain,
    context, recorder and node processes kept, each trial's nodes made afresh, the same bags bit
    for bit); a trial that fails, misses a command or leaves its bag incomplete gets the next
    one a fresh warm graph.

    ``workers`` > 0: the trials run on a local Dask cluster of that many worker processes
    (``study_dask``; each worker on a ROS domain of its own, ``domain`` unused), every trial on
    a fresh graph, bagged; their data is then read from their bags. Trials that fail are
    all run first, then a TrialError names them (``--resume`` runs them again).
    """
    bags = out / 'bags'
    refusal = None if resume else taken_bags(configs, out)
    if refusal is not None:
        raise TrialError(refusal)
    if workers and (not bagged or on_result is not None):
        raise ValueError('a sweep on workers records every bag and hears of no result')
    _save_spec(out / SWEEP_SPEC, spec, configs)
    table = StudyTable(out)
    planned = [StudyTrial(index=k, wearer=-1, config=c) for k, c in enumerate(configs)]
    start = time.perf_counter()
    kept = {t.index: found for t in planned if resume and (
        found := _complete_trial(bags / trial_name(t.config))) is not None}
    table.forget(t.key for t in planned if t.index not in kept)  # before the table is opened
    if workers:
        trials = _sweep_on_workers(planned, bags, storage, kept, table, workers)
        for data in trials:
            if on_trial is not None:
                on_trial(data)
    else:
        trials = []
        with contextlib.ExitStack() as held, table.appending() as add:
            graphs = WarmGraphs(held, storage, domain) if warm else None
            for k, trial in enumerate(planned, start=1):
                trials.append(_sweep_trial(k, trial, len(planned), bags, storage, domain, log,
                                           kept.get(trial.index), bagged, on_result, graphs,
                                           table, add))
                if on_trial is not None:
                    on_trial(trials[-1])
    log(f'{len(configs)} trials in {time.perf_counter() - start:.0f} s', flush=True)
    return trials


def _with_bag(row: Row, config: TrialConfig) -> Row:
    """Return ``row`` with its bag as the sweep's DIR names it (``bags/<trial>``), if any."""
    return {**row, 'bag': f'bags/{trial_name(config)}' if row['bag'] else ''}


def _sweep_on_workers(planned: Sequence[StudyTrial], bags: Path, storage: str,
                      kept: Mapping[int, tuple[TrialData, TrialSummary]], table: StudyTable,
                      workers: int) -> list[TrialData]:
    """Run the trials not ``kept`` on ``workers`` local workers; read all the bags."""
    from exosuit_control.trials.study_dask import connect, run_dask

    to_run = [replace(t, bag=str((bags / trial_name(t.config)).resolve()))
              for t in planned if t.index not in kept]
    failed: list[str] = []
    with connect(workers, None) as client, table.appending() as add:
        for trial in planned:
            if trial.index in kept and trial.key not in table.keys:
                row, counts = row_of(trial, kept[trial.index][1],
                                     str(bags / trial_name(trial.config)))
                add(_with_bag(row, trial.config), run_facts(trial, row, 0.0, counts))
        names = {t.key: trial_name(t.config) for t in to_run}
        configs = {t.key: t.config for t in to_run}

        def append(row: Row, facts: Facts) -> bool:
            if row['status'] != 'ok':
                failed.append(f'{names[row_key(row)]}: {row["error"]}')
            return add(_with_bag(row, configs[row_key(row)]), facts)

        run_dask(client, to_run, append, Progress(total=len(planned), already=len(kept)),
                 storage=storage)
    if failed:
        raise TrialError(f'{len(failed)} of {len(to_run)} trials failed ({"; ".join(failed)}); '
                         'their rows in the table say so, and --resume runs them again')
    return [kept[t.index][0] if t.index in kept else load_trial(bags / trial_name(t.config))
            for t in planned]


def _sweep_trial(k: int, trial: StudyTrial, count: int, bags: Path, storage: str,
                 domain: int | None, log: Callable[..., object],
                 found: tuple[TrialData, TrialSummary] | None, bagged: bool,
                 on_result: Callable[[TrialResult], object] | None,
                 graphs: WarmGraphs | None, table: StudyTable, add: Add) -> TrialData:
    """Run (or keep, ``found`` in its complete bag) the sweep's ``k``-th trial; add its row."""
    config = trial.config
    name = trial_name(config)
    log(format_progress(k, count, config), flush=True)
    if found is not None:
        log('      kept: its bag is complete (--resume)', flush=True)
        kept, summary = found
        if trial.key not in table.keys:  # a sweep from before the table: its row from the bag
            row, counts = row_of(trial, summary, str(bags / name))
            add(_with_bag(row, config), run_facts(trial, row, 0.0, counts))
        return kept
    began = time.perf_counter()
    bag = bags / name if bagged else None
    warm = None if graphs is None else graphs.for_trial(config, bag)
    try:
        result = _record(config, bag, storage, domain, log, warm, graphs)
    except BaseException as exc:
        if graphs is not None:
            graphs.drop()
        if isinstance(exc, Exception):  # the sweep ends; its row says why
            row = failed_row(trial, f'{type(exc).__name__}: {exc}'.strip())
            add(row, run_facts(trial, row, time.perf_counter() - began, {}))
        raise
    if graphs is not None:
        graphs.after(result)
    wall = time.perf_counter() - began
    if result.bag is not None:
        log(format_swept(result.summary, result.bag, wall), flush=True)
    row, counts = row_of(trial, result.summary, str(bags / name) if bagged else None)
    add(_with_bag(row, config), run_facts(trial, row, wall, counts))
    if on_result is not None:
        on_result(result)
    return TrialData(name, config, result.recording, replace(result.summary, run=None))


def _complete_trial(bag: Path) -> tuple[TrialData, TrialSummary] | None:
    """Return a finished trial's data and summary from its bag; None (removed) if incomplete."""
    if not bag.exists():
        return None
    try:
        trial = load_trial(bag)
        summary = trial.summary  # a bag cut short has samples missing: it raises
        return trial, summary
    except (OSError, ValueError, TrialError):
        shutil.rmtree(bag)
        return None


def _record(config: TrialConfig, bag: Path | None, storage: str, domain: int | None,
            log: Callable[..., object], warm: WarmGraph | None = None,
            graphs: WarmGraphs | None = None) -> TrialResult:
    """Record one trial; on a domain another graph turned out to share, once more elsewhere."""
    try:
        return record_trial(config, bag, storage, domain, warm=warm)
    except DomainBusy as busy:
        if domain is not None:  # the user's domain: not ours to leave
            raise
        log(f'      {busy}; running it again on another domain', flush=True)
        if graphs is not None:
            graphs.drop()  # its recorder closes the bag; the next warm graph elsewhere
        if bag is not None and bag.exists():
            shutil.rmtree(bag)
        return record_trial(config, bag, storage)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='exosuit-sweep', description=__doc__.split('\n\n')[0])
    parser.add_argument('--payloads', type=float, nargs='+', default=list(DEFAULT_PAYLOADS),
                        metavar='KG', help='payloads held in the hand, kg (default: '
                        f'{" ".join(f"{p:g}" for p in DEFAULT_PAYLOADS)})')
    parser.add_argument('--controllers', nargs='+', choices=MODES, default=list(MODES),
                        help=f'assistance laws to run (default: {" ".join(MODES)})')
    parser.add_argument('--estimators', nargs='+', choices=ESTIMATOR_KINDS,
                        default=['least_squares'], help='parameter estimators: one AGC trial '
                        'per payload and estimator (default: least_squares)')
    parser.add_argument('--duration', type=float, default=4.0, metavar='S',
                        help='length of each trial, s of sim time (default: %(default)s)')
    parser.add_argument('--rate', type=float, default=1000.0, metavar='HZ',
                        help='sample and control rate, Hz (default: %(default)s)')
    parser.add_argument('--reference', choices=REFERENCE_KINDS, default='flex',
                        help='reference trajectory of the elbow (default: %(default)s)')
    add_gc_arguments(parser, several=True)
    add_sensor_arguments(parser, several=True)
    add_plant_argument(parser)
    parser.add_argument('--storage', choices=STORAGES, default='mcap',
                        help='bag storage plugin (default: %(default)s)')
    add_deployment_arguments(parser)
    add_namespace_argument(parser)
    parser.add_argument('--out', type=Path, required=True, metavar='DIR',
                        help='where to write: DIR/bags/<trial>, DIR/summary.json, '
                        'DIR/summary.csv and the figures (required)')
    parser.add_argument('--fresh-graphs', action='store_true',
                        help='start a fresh graph (domain, node processes or context, '
                        'recorder) for every trial instead of one warm graph for the sweep; '
                        'the same results and bags, slower')
    parser.add_argument('--resume', action='store_true',
                        help='go on with a sweep into DIR that was interrupted or failed: '
                        'trials whose bags are complete are kept, the others run')
    parser.add_argument('--workers', type=int, default=0, metavar='N',
                        help='run the trials on a local Dask cluster of N worker processes (the '
                        "study engine's, docs/studies.md), each on a fresh graph and a ROS "
                        'domain of its own (ROS_DOMAIN_ID unused); 0: here, one after another '
                        '(default: %(default)s)')
    return parser


SPEC_OPTIONS = {'payloads': '--payloads', 'controllers': '--controllers',
                'estimators': '--estimators', 'sensors': '--sensors', 'seeds': '--seed',
                'gc_errors': '--gc-error', 'references': '--reference',
                'duration': '--duration', 'rate': '--rate', 'plants': '--plant'}
"""The option each of the sweep's spec fields comes from."""


def _save_spec(path: Path, spec: StudySpec | None, configs: Sequence[TrialConfig]) -> None:
    """
    Write ``DIR/sweep.yaml``: the sweep's spec (if it has one), and what says it is a sweep.

    ``exosuit-report DIR`` of a DIR with it makes the paper's report from the bags, not a
    study's from the table.
    """
    import yaml

    path.parent.mkdir(parents=True, exist_ok=True)
    base = configs[0] if configs else TrialConfig()
    told = '' if base.gc_payload is None else f', GC told {base.gc_payload:g} kg'
    path.write_text(f"# exosuit-sweep: the paper's grid as a study spec (docs/studies.md), "
                    f'{len(configs)} trials, deployment {base.deployment}, namespace '
                    f"'{base.namespace}'{told}\n"
                    + ('' if spec is None else yaml.safe_dump(spec.to_json(), sort_keys=False)))


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_deployment(parser, args.deployment)
    base = TrialConfig(duration_s=args.duration, rate_hz=args.rate, reference=args.reference,
                       deployment=args.deployment, gc_payload=args.gc_payload, seed=args.seed,
                       namespace=args.namespace, plant_model=args.plant)
    spec = paper_spec(args.payloads, args.controllers, args.estimators, base,
                      sensors=list(dict.fromkeys(args.sensors)),
                      gc_errors=list(dict.fromkeys(args.gc_error)))
    configs = [t.config for t in study_trials(spec, base)]
    options = {**TRIAL_OPTIONS, 'payload_mass': '--payloads', 'gc.payload_mass': '--payloads',
               'mode': '--controllers', 'estimator.kind': '--estimators'}
    for config in configs:
        check_node_parameters(parser, node_parameters(config), options)
    check_positive(parser, '--duration', args.duration)
    try:  # what the nodes accept, a study may still refuse (a trial over 600 s)
        check(spec)
    except SpecError as exc:
        field, why = str(exc).split(':', 1)
        parser.error(f'argument {SPEC_OPTIONS.get(field, field)}:{why}')
    if args.workers < 0:
        parser.error(f'argument --workers: must be >= 0, got {args.workers}')
    refusal = None if args.resume else taken_bags(configs, args.out)
    if refusal is not None:
        parser.error(f'argument --out: {refusal}, or add --resume to keep the complete ones')
    domain = domain_from_environment(parser)
    interrupts.install()
    print(f'exosuit-sweep: {len(configs)} trials ({args.duration:g} s at {args.rate:g} Hz, '
          f'lockstep) into {args.out}', flush=True)
    from exosuit_control.trials.drawing import FIGURE_HELPERS, FigureHelper, Helpers

    # The helpers draw each payload's Fig. 6 once its trials are in, and the rest at the end.
    with contextlib.ExitStack() as held:
        helpers = Helpers([held.enter_context(FigureHelper()) for _ in range(FIGURE_HELPERS)])
        early = EarlyFigures(args.out, configs, helpers)
        trials, status = run_guarded(lambda: run_sweep(configs, args.out, args.storage,
                                                       domain=domain, resume=args.resume,
                                                       warm=not args.fresh_graphs,
                                                       workers=args.workers, spec=spec,
                                                       on_trial=early.add))
        if trials is None:
            return status
        files = write_results(args.out, trials, helpers, early)
    print('wrote ' + ', '.join(str(f.relative_to(args.out)) for f in files), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
