# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
exosuit-replay: feed a recorded trial's plant samples to a fresh controller and cable.

What-if replay, open loop: the recorded plant samples are played in lockstep (``trial_player``)
to a new ``agc_controller`` and ``cable_transmission``, with the recorded trial's parameters
changed by ``--controller`` and ``--param``; a ``trial_recorder`` records what they command and
the replay reports how that differs from the recorded commands. The plant is not simulated
again: a different command cannot change the samples that follow it.

So a replay has no ``--plant``: its samples are those of the plant back end that recorded the
bag (``rigid_1dof`` or ``opensim_arm26``, its ``plant.model`` in the bag's trial metadata),
whichever back end this machine could run. The report names that back end, and σ̂ is compared
with its true σ (arm26's own for ``opensim_arm26``: ``exosuit_sim.plant_backend.true_arm``).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
import json
from pathlib import Path
import tempfile
import time

from exosuit_control.control.controllers import MODES
from exosuit_control.data.bags import Bag, read_bag
from exosuit_control.data.storages import STORAGES
from exosuit_control.ros import interrupts
from exosuit_control.ros.recording import trial_metadata, TRIAL_METADATA_KEY
from exosuit_control.ros.wire import cdr_stamp
from exosuit_control.trials.cli import check_positive, run_guarded, write_json
from exosuit_control.trials.config import (
    node_parameters,
    NodeParameters,
    ParameterValue,
    TrialConfig,
    TrialError,
)
from exosuit_control.trials.graph import isolated_domain, NodeGraph, ros_context
from exosuit_control.trials.live import set_parameters
from exosuit_control.trials.whatif import (
    compare_outputs,
    format_report,
    INPUT_TOPICS,
    OUTPUT_TOPICS,
    parse_override,
)
from exosuit_sim.plant_backend import true_arm

REPLAY_METADATA_KEY = 'exosuit.replay'
"""Bag custom data of a replay's bag: the source bag and the overrides (JSON)."""
REPLAYED_NODES = ('agc_controller', 'cable_transmission')
"""The nodes a replay starts afresh (and whose parameters ``--param`` may change)."""


def replay_parameters(bag: Bag, controller: str | None,
                      overrides: Sequence[str]) -> tuple[TrialConfig, NodeParameters]:
    """Return the recorded trial's config and the replay's controller and cable parameters."""
    from exosuit_control.params.registry import TABLES

    config = TrialConfig.from_json(trial_metadata(bag))
    if controller is not None:
        config = replace(config, controller=controller)
    params = node_parameters(config)
    nodes = {name: dict(params[name]) for name in REPLAYED_NODES}
    tables = {name: TABLES[name] for name in REPLAYED_NODES}
    for text in overrides:
        node, name, value = parse_override(text, tables)
        nodes[node][name] = value
    controller_changes = _changed(params['agc_controller'], nodes['agc_controller'])
    cable_changes = _changed(params['cable_transmission'], nodes['cable_transmission'])
    config = replace(config, controller=str(nodes['agc_controller']['mode']),
                     controller_params={**config.controller_params, **controller_changes},
                     cable={**config.cable, **cable_changes})
    return config, nodes


def replay_sigma(config: TrialConfig) -> float:
    """
    Return the true σ (kg·m) of the recorded trial's plant at its starting payload.

    The recorded plant's own: a bag of ``opensim_arm26`` holds arm26's samples, whose σ is its
    forearm's and payload's (``true_arm``), not the paper's arm that ``config.arm()`` is.
    """
    return true_arm(config.plant_model, config.arm()).sigma


def _changed(before: Mapping[str, ParameterValue],
             after: Mapping[str, ParameterValue]) -> dict[str, ParameterValue]:
    return {k: v for k, v in after.items() if before.get(k) != v}


def run_replay(source: Path, out: Path, config: TrialConfig, nodes: NodeParameters,
               storage: str = 'mcap', log: Callable[[str], object] = print) -> dict[str, str]:
    """
    Play ``source``'s plant samples to the nodes; record their commands into ``out``.

    Returns the player's last status (``missed``, ``resends``, ``stale`` answers).

    A trial recorded under a namespace (``config.namespace``) is replayed under it: the fresh
    nodes, the player and the recorder in that namespace, its topics as recorded.
    """
    from exosuit_control.ros.nodes.observer import TrialObserver
    from exosuit_control.ros.nodes.runner import make_executor
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    bag = read_bag(source)
    ns = config.namespace
    inputs = [ns + t for t in INPUT_TOPICS if ns + t in bag.topics]
    outputs = [ns + t for t in OUTPUT_TOPICS]
    last = max((s for m in bag.on(f'{ns}/joint_states') if (s := cdr_stamp(m.data)) is not None),
               default=0)
    timeout = 60.0 + 30.0 * max(config.duration_s, last * 1e-9)
    custom = {TRIAL_METADATA_KEY: json.dumps(config.to_json()),
              REPLAY_METADATA_KEY: json.dumps({'source': str(source), 'open_loop': True})}
    with isolated_domain() as domain, NodeGraph(
            domain, extra_args=['--executor', config.executor], namespace=ns) as graph:
        graph.start('trial_recorder', {
            'path': str(out), 'storage': storage, 'use_sim_time': True,
            'topics': ' '.join((*inputs, *outputs, '/diagnostics')),
            'custom_data': json.dumps(custom)}, remaps=[f'/clock:={ns}/clock'] if ns else [])
        graph.start('agc_controller', nodes['agc_controller'])
        graph.start('cable_transmission', nodes['cable_transmission'])
        graph.start('trial_player', {'bag': str(source), 'mode': 'lockstep',
                                     'topics': ' '.join(inputs), 'autostart': False,
                                     'lockstep_topic': f'{ns}/motor_torque_cmd',
                                     'exit_when_done': False})  # stopped with the rest
        with ros_context(domain) as context:
            watcher = TrialObserver(context=context, namespace=ns)
            executor = make_executor(config.executor, context)
            executor.add_node(watcher)
            deadline = time.monotonic() + timeout
            status = watcher.recording.diagnostics

            def spin_until(condition: Callable[[], bool], what: str,
                           limit: float | None = None) -> bool:
                end = deadline if limit is None else min(deadline, time.monotonic() + limit)
                while not condition():
                    graph.check_alive()
                    if time.monotonic() > end:
                        if limit is not None:
                            return False
                        raise TrialError(f'timed out waiting for {what}')
                    with interrupts.deferred():
                        executor.spin_once(timeout_sec=0.05)
                return True

            spin_until(lambda: status.get('trial_recorder', {}).get('ready') == 'true',
                       'the recorder and the nodes to connect')
            # Volatile, and its writer does not wait for readers (qos.STATE): it must have
            # matched the recorder and the watcher before the first sample.
            spin_until(lambda: watcher.derived_matched(True, ['/agc/estimate']),
                       "the estimate's writer to match the recorder")
            # The player is no motor stage: it does not wait for the chain to pair. So that
            # the first sample's command is not refused, wait until the controller is paired.
            spin_until(lambda: status.get('cable_transmission', {}).get('assist_paired')
                       == 'true', 'the controller paired with the transmission')
            client = AsyncParameterClient(watcher, 'trial_player')
            spin_until(client.services_are_ready, 'trial_player parameter services')
            set_parameters(client, [Parameter('autostart', value=True)], spin_until,
                           'trial_player to accept autostart')
            log(f'  replaying {len(inputs)} topics of {source} in lockstep ...')
            spin_until(lambda: status.get('trial_player', {}).get('finished') == 'true',
                       'the replay to finish')

            def recorded() -> bool:
                rec = status.get('trial_recorder', {})
                return rec.get('complete') == 'true' and all(
                    int(rec.get(f'newest {t}', -1)) >= last for t in outputs)

            if not spin_until(recorded, 'the recorder', limit=10.0):
                log('  warning: the recorder did not get every command the nodes report')
            player = dict(status.get('trial_player', {}))
            if player.get('missed', '0') != '0':
                log(f"  warning: {player['missed']} samples got no answer in time")
        graph.stop(last=('trial_recorder',))
    return player


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='exosuit-replay', description=__doc__.split('\n\n')[0],
        epilog='Open loop: the plant is not simulated again, so there is no --plant: the '
        'samples are those of the plant back end that recorded the bag (its plant.model, '
        'rigid_1dof or opensim_arm26, read from the bag and reported), and sigma^ is compared '
        "with that back end's true sigma.")
    parser.add_argument('bag', type=Path, metavar='BAG', help='a bag exosuit-trial recorded')
    parser.add_argument('--controller', choices=MODES, default=None,
                        help='assistance law of the fresh controller (default: the recorded one)')
    parser.add_argument('--param', action='append', default=[], metavar='NAME=VALUE',
                        help='override a parameter of agc_controller or cable_transmission '
                        '(repeatable; default: the recorded values)')
    parser.add_argument('--out', type=Path, metavar='BAG2',
                        help='record the replay here (default: a temporary bag, deleted)')
    parser.add_argument('--storage', choices=STORAGES, default='mcap',
                        help="storage plugin of the replay's bag (default: %(default)s)")
    parser.add_argument('--window', type=float, default=None, metavar='S',
                        help='compare only samples stamped before S seconds (default: the '
                        'whole trial)')
    parser.add_argument('--summary-json', type=Path, metavar='PATH',
                        help='also write the comparison as JSON into PATH')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from exosuit_control.params.registry import TABLES  # after parsing: --help stays fast

    tables = {name: TABLES[name] for name in REPLAYED_NODES}
    for text in args.param:  # before the bag is read: a typo is told at once
        try:
            parse_override(text, tables)
        except ValueError as exc:
            parser.error(f'argument --param: {exc}')
    if args.window is not None:
        check_positive(parser, '--window', args.window)
    if args.out is not None and args.out.exists():
        parser.error(f'argument --out: {args.out} exists; a bag is never overwritten: choose '
                     'another path or delete it')
    try:
        source = read_bag(args.bag)
        recorded = TrialConfig.from_json(trial_metadata(source))
        config, nodes = replay_parameters(source, args.controller, args.param)
    except (OSError, ValueError) as exc:
        parser.error(f'argument BAG: {exc}')
    interrupts.install()
    with tempfile.TemporaryDirectory(prefix='exosuit-replay-') as tmp:
        out = args.out or Path(tmp) / 'replay'
        player, status = run_guarded(
            lambda: run_replay(args.bag, out, config, nodes, args.storage))
        if player is None:
            return status
        report = compare_outputs(source, read_bag(out), replay_sigma(config), args.window,
                                 config.namespace)
    report['bag'] = str(args.out) if args.out else None
    report['plant_model'] = config.plant_model
    report['overrides'] = list(args.param)
    report['controller'] = config.controller
    report['player'] = {k: player.get(k) for k in ('missed', 'resends', 'stale')}
    changes = ([f'--controller {config.controller}'] if config.controller != recorded.controller
               else []) + list(args.param)
    print(format_report(report, changes))
    if args.summary_json:
        write_json(args.summary_json, report)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
