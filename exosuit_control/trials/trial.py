# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
exosuit-trial: run a paper trial through the real node graph and summarise it.

The four nodes start as separate processes (the way ``ros2 run`` starts them) on
``ROS_DOMAIN_ID`` when it is set (so ``ros2 topic echo`` there watches the trial), else on a
free domain of their own, with discovery kept on this host; the trial runs in lockstep, then
every process is stopped, also on Ctrl-C or an error. ``--timing realtime`` runs it on the
plant's wall timer instead, and the summary tells how the loop kept time. ``--deployment``
groups nodes into shared processes (``exosuit_suit``), ``--in-process`` runs them all inside
the trial's own process; lockstep makes every figure the same whatever the deployment.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from exosuit_control.control.controllers import MODES
from exosuit_control.control.estimators import ESTIMATOR_KINDS
from exosuit_control.data.storages import STORAGES
from exosuit_control.params.table import TIMINGS
from exosuit_control.ros import interrupts
from exosuit_control.trials.cli import (
    add_deployment_arguments,
    add_gc_arguments,
    add_namespace_argument,
    add_plant_argument,
    add_sensor_arguments,
    check_deployment,
    check_node_parameters,
    check_payload_step,
    check_positive,
    domain_from_environment,
    format_bag,
    format_comparison,
    format_trial,
    run_guarded,
    TRIAL_OPTIONS,
    write_json,
)
from exosuit_control.trials.config import (
    node_parameters,
    ParameterValue,
    TrialConfig,
)
from exosuit_control.trials.live import compare, REALTIME_BAGS, run_trial
from exosuit_control.trials.summary import Comparison, TrialSummary
from exosuit_sim.reference import REFERENCE_KINDS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='exosuit-trial', description=__doc__.split('\n\n')[0],
        epilog='The trial runs on ROS_DOMAIN_ID when it is set (watch it with ros2 topic echo '
        'there; nothing else should publish the trial topics on it), else on a free domain.')
    parser.add_argument('--controller', choices=MODES, default='agc',
                        help='assistance law: none (unassisted), gc (gravity compensation, told '
                        'the payload) or agc (adaptive: learns it) (default: %(default)s)')
    parser.add_argument('--payload', type=float, default=0.0, metavar='KG',
                        help='payload held in the hand, kg (default: %(default)s)')
    parser.add_argument('--duration', type=float, default=4.0, metavar='S',
                        help='trial length, s of sim time (default: %(default)s)')
    parser.add_argument('--rate', type=float, default=1000.0, metavar='HZ',
                        help='sample and control rate, Hz (default: %(default)s)')
    parser.add_argument('--timing', choices=TIMINGS, default='lockstep',
                        help='lockstep: the plant steps when the command for the step came '
                        '(reproducible to the bit, as fast as the machine allows); realtime: on '
                        'its wall timer, --duration s of wall time, the summary says how the '
                        'loop kept time (skipped and late ticks, on-time share, latency) '
                        '(default: %(default)s)')
    parser.add_argument('--reference', choices=REFERENCE_KINDS, default='flex',
                        help='reference trajectory of the elbow (default: %(default)s)')
    parser.add_argument('--estimator', choices=ESTIMATOR_KINDS, default='least_squares',
                        help="the controller's parameter estimator (default: %(default)s)")
    parser.add_argument('--human-gravity', choices=('auto', 'on', 'off'), default='auto',
                        help='whether the simulated human also carries gravity '
                        '(auto: only when unassisted) (default: %(default)s)')
    parser.add_argument('--payload-step', type=_payload_step, metavar='T:KG',
                        help='the payload becomes KG at sim time T s (GC is told, AGC is not) '
                        '(default: no change)')
    add_gc_arguments(parser)
    add_namespace_argument(parser)
    add_sensor_arguments(parser)
    add_plant_argument(parser)
    parser.add_argument('--executor', choices=('events', 'single'), default='events',
                        help='rclpy executor of the node processes and of the trial '
                        '(default: %(default)s)')
    add_deployment_arguments(parser)
    parser.add_argument('--compare', action='store_true',
                        help="run none, gc and agc and print the paper's reductions")
    parser.add_argument('--summary-json', type=Path, metavar='PATH',
                        help='also write the summary (with --compare: the comparison) as JSON '
                        'into PATH')
    parser.add_argument('--bag', type=Path, metavar='PATH',
                        help='record the trial into this bag directory, which must not exist '
                        '(with --compare: one bag per controller in it)')
    parser.add_argument('--storage', choices=STORAGES, default='mcap',
                        help='bag storage plugin (default: %(default)s)')
    parser.add_argument('--console', action='store_true',
                        help='start an operator console (exosuit_console, docs/console.md) '
                        'beside the trial and print its URL with the token')
    parser.add_argument('--console-port', type=int, default=8080, metavar='PORT',
                        help='its port on 127.0.0.1; 0 picks a free one (default: %(default)s)')
    parser.add_argument('--foxglove', action='store_true',
                        help='with --console: the console also serves the trial on a read-only '
                        'Foxglove WebSocket endpoint, ws://127.0.0.1:8765 (docs/console.md)')
    return parser


def _payload_step(text: str) -> tuple[float, float]:
    try:
        at, mass = (float(part) for part in text.split(':'))
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected T:KG, e.g. 2.0:5, got {text!r}') from None
    if at < 0 or mass < 0:
        raise argparse.ArgumentTypeError(f'T and KG must be >= 0, got {text!r}')
    return at, mass


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_deployment(parser, args.deployment)
    config = TrialConfig(controller=args.controller, payload_kg=args.payload,
                         duration_s=args.duration, rate_hz=args.rate, reference=args.reference,
                         estimator=args.estimator, gravity_feedforward=args.human_gravity,
                         executor=args.executor, deployment=args.deployment,
                         payload_step=args.payload_step, gc_error=args.gc_error,
                         gc_payload=args.gc_payload, sensors=args.sensors, seed=args.seed,
                         namespace=args.namespace, timing=args.timing,
                         plant_model=args.plant)
    check_node_parameters(parser, node_parameters(config), TRIAL_OPTIONS)
    check_positive(parser, '--duration', args.duration)
    check_payload_step(parser, args.payload_step, args.duration)
    domain = domain_from_environment(parser)
    if args.bag is not None and args.timing != 'lockstep':
        parser.error(f'argument --bag: {REALTIME_BAGS}')
    if args.bag is not None:
        bags = [args.bag / c for c in MODES] if args.compare else [args.bag]
        taken = [str(b) for b in bags if b.exists()]
        if taken:
            parser.error(f'argument --bag: {", ".join(taken)} exists; a bag is never '
                         'overwritten: choose another path or delete it')
    if args.console and args.compare:
        parser.error('argument --console: not with --compare (one console, one graph)')
    if not 0 <= args.console_port <= 65535:
        parser.error(f'argument --console-port: must be within [0, 65535], got '
                     f'{args.console_port}')
    if args.foxglove and not args.console:
        parser.error('argument --foxglove: the console serves it: add --console')
    console: dict[str, ParameterValue] | None = (
        {'port': args.console_port, **({'foxglove': True} if args.foxglove else {})}
        if args.console else None)
    interrupts.install()

    def work() -> TrialSummary | Comparison:
        if args.compare:
            print(f'exosuit-trial --compare at {args.payload:g} kg '
                  f'({args.duration:g} s at {args.rate:g} Hz, {args.estimator})')
            comparison = compare(config, bag_dir=args.bag, storage=args.storage, domain=domain)
            print(format_comparison(comparison))
            return comparison
        summary = run_trial(config, bag=args.bag, storage=args.storage, domain=domain,
                            console=console)
        print(format_trial(summary))
        if summary.run is not None and summary.run.bag is not None:
            print(format_bag(summary.run.bag))
        return summary

    result, status = run_guarded(work)
    if result is None:
        return status
    if args.summary_json:
        write_json(args.summary_json, result.to_json())
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
