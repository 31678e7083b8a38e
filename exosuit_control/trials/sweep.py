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
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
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
from exosuit_control.trials.live import record_trial, TrialResult, WarmGraph
from exosuit_control.trials.results import load_trial, trial_name, TrialData, write_results
from exosuit_control.trials.summary import summarise
from exosuit_sim.reference import REFERENCE_KINDS

DEFAULT_PAYLOADS = (0.0, 3.0, 5.0, 10.0)


def conditions(payloads: Sequence[float], controllers: Sequence[str],
               estimators: Sequence[str], base: TrialConfig,
               sensors: Sequence[str] = (), gc_errors: Sequence[float] = ()) -> list[TrialConfig]:
    """
    Every trial of the sweep, in the order it runs.

    Under each of ``sensors`` (default: the base's preset); GC once for each of ``gc_errors``
    (default: the base's), which unassisted and AGC do not depend on (they run once, with the
    first).
    """
    configs = []
    errors = list(gc_errors) or [base.gc_error]
    for preset in sensors or [base.sensors]:
        for payload in payloads:
            for controller in MODES:
                if controller not in controllers:
                    continue
                for estimator in (estimators if controller == 'agc' else estimators[:1]):
                    for error in (errors if controller == 'gc' else errors[:1]):
                        configs.append(replace(base, controller=controller,
                                               payload_kg=float(payload), estimator=estimator,
                                               sensors=preset, gc_error=float(error)))
    return configs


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
              warm: bool = True) -> list[TrialData]:
    """
    Run ``configs`` one after another, each recorded into ``out/bags``; return their data.

    ``domain``: every trial on it (``ROS_DOMAIN_ID``); None: each on a free one of its own, and a
    trial that finds another graph on its domain (``DomainBusy``) runs once more on another.
    ``resume``: a trial whose bag is complete is read from it, not run again; an incomplete one
    (the sweep was interrupted while it ran) is run again. ``bagged`` false: no bags (the
    bench's runs without a recorder); ``on_result`` hears of each trial run.

    ``warm``: trials run one after another on one warm graph (``live.WarmGraph``: its domain,
    context, recorder and node processes kept, each trial's nodes made afresh, the same bags bit
    for bit); a trial that fails, misses a command or leaves its bag incomplete gets the next
    one a fresh warm graph.
    """
    bags = out / 'bags'
    refusal = None if resume else taken_bags(configs, out)
    if refusal is not None:
        raise TrialError(refusal)
    trials = []
    start = time.perf_counter()
    with contextlib.ExitStack() as held:
        graphs = _WarmGraphs(held, storage, domain) if warm else None
        for k, config in enumerate(configs, start=1):
            trial = _sweep_trial(k, config, configs, bags, storage, domain, log, resume,
                                 bagged, on_result, graphs)
            trials.append(trial)
    log(f'{len(configs)} trials in {time.perf_counter() - start:.0f} s', flush=True)
    return trials


class _WarmGraphs:
    """The sweep's warm graph, started for the first trial, replaced after a fault."""

    def __init__(self, held: contextlib.ExitStack, storage: str, domain: int | None) -> None:
        self.held, self.storage, self.domain = held, storage, domain
        self.graph: WarmGraph | None = None
        self._stack: contextlib.ExitStack | None = None

    def for_trial(self, config: TrialConfig) -> WarmGraph | None:
        """Return the warm graph ``config`` runs on (None: a fresh graph of its own)."""
        graph = self.graph
        if graph is not None and (graph.broken or (
                graph.namespace, graph.executor, graph.deployment) != (
                config.namespace, config.executor, config.deployment)):
            self.drop()
        if self.graph is None:
            self._stack = self.held.enter_context(contextlib.ExitStack())
            self.graph = self._stack.enter_context(WarmGraph(
                config.namespace, config.executor, self.storage, self.domain,
                config.deployment))
        return self.graph

    def drop(self) -> None:
        """Stop the warm graph: the next trial starts another."""
        if self._stack is not None:
            self._stack.close()
        self.graph, self._stack = None, None


def _sweep_trial(k: int, config: TrialConfig, configs: Sequence[TrialConfig], bags: Path,
                 storage: str, domain: int | None, log: Callable[..., object], resume: bool,
                 bagged: bool, on_result: Callable[[TrialResult], object] | None,
                 graphs: _WarmGraphs | None) -> TrialData:
    """Run (or, resumed, keep) the ``k``-th trial of the sweep; return its data."""
    name = trial_name(config)
    log(format_progress(k, len(configs), config), flush=True)
    kept = _complete_trial(bags / name) if resume else None
    if kept is not None:
        log('      kept: its bag is complete (--resume)', flush=True)
        return kept
    began = time.perf_counter()
    warm = None if graphs is None else graphs.for_trial(config)
    try:
        result = _record(config, bags / name if bagged else None, storage, domain, log,
                         warm, graphs)
    except BaseException:
        if graphs is not None:
            graphs.drop()
        raise
    if graphs is not None and (result.summary.missed_commands or (
            result.bag is not None and not (result.bag.complete and result.bag.lost == 0))):
        graphs.drop()  # a fault: nothing of this graph for the next trial
    if result.bag is not None:
        log(format_swept(result.summary, result.bag, time.perf_counter() - began),
            flush=True)
    if on_result is not None:
        on_result(result)
    return TrialData(name, config, result.recording)


def _complete_trial(bag: Path) -> TrialData | None:
    """Return a finished trial's data from its bag; None (the bag removed) if it is incomplete."""
    if not bag.exists():
        return None
    try:
        trial = load_trial(bag)
        summarise(trial.config, trial.recording)  # a bag cut short has samples missing
        return trial
    except (OSError, ValueError, TrialError):
        shutil.rmtree(bag)
        return None


def _record(config: TrialConfig, bag: Path | None, storage: str, domain: int | None,
            log: Callable[..., object], warm: WarmGraph | None = None,
            graphs: _WarmGraphs | None = None) -> TrialResult:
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_deployment(parser, args.deployment)
    base = TrialConfig(duration_s=args.duration, rate_hz=args.rate, reference=args.reference,
                       deployment=args.deployment, gc_payload=args.gc_payload, seed=args.seed,
                       namespace=args.namespace, plant_model=args.plant)
    configs = conditions(args.payloads, args.controllers, args.estimators, base,
                         sensors=list(dict.fromkeys(args.sensors)),
                         gc_errors=list(dict.fromkeys(args.gc_error)))
    options = {**TRIAL_OPTIONS, 'payload_mass': '--payloads', 'gc.payload_mass': '--payloads',
               'mode': '--controllers', 'estimator.kind': '--estimators'}
    for config in configs:
        check_node_parameters(parser, node_parameters(config), options)
    check_positive(parser, '--duration', args.duration)
    refusal = None if args.resume else taken_bags(configs, args.out)
    if refusal is not None:
        parser.error(f'argument --out: {refusal}, or add --resume to keep the complete ones')
    domain = domain_from_environment(parser)
    interrupts.install()
    print(f'exosuit-sweep: {len(configs)} trials ({args.duration:g} s at {args.rate:g} Hz, '
          f'lockstep) into {args.out}', flush=True)
    trials, status = run_guarded(lambda: run_sweep(configs, args.out, args.storage,
                                                   domain=domain, resume=args.resume,
                                                   warm=not args.fresh_graphs))
    if trials is None:
        return status
    files = write_results(args.out, trials)
    print('wrote ' + ', '.join(str(f.relative_to(args.out)) for f in files), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
