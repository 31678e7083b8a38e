# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What the trial tooling's command lines share: options, checks, guarded runs, output.

``exosuit-trial``, ``exosuit-sweep``, ``exosuit-replay`` and ``exosuit-report`` take from here
their deployment options, the check of every value that becomes a node parameter against that
node's table (before any process starts: argparse's usage and error, exit 2), their way of
stopping on Ctrl-C or an error, and their text and JSON output. Nothing here loads rclpy at
import: ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
import json
import math
import os
from pathlib import Path
import sys
from typing import TypeVar

from exosuit_control.params.common import PAYLOAD_RANGE
from exosuit_control.trials.config import (
    GC_ERROR_RANGE,
    NodeParameters,
    TrialConfig,
    TrialError,
)
from exosuit_control.trials.deployment import IN_PROCESS, NAMED, parse_deployment
from exosuit_control.trials.results import LABELS
from exosuit_control.trials.summary import (
    BagInfo,
    Comparison,
    PayloadStepTransient,
    TrialSummary,
)
from exosuit_sim.plant_backend import PLANT_MODELS

TRIAL_OPTIONS = {
    'mode': '--controller', 'payload_mass': '--payload', 'gc.payload_mass': '--payload',
    'duration': '--duration', 'rate_hz': '--rate', 'reference.kind': '--reference',
    'estimator.kind': '--estimator', 'human.gravity_feedforward': '--human-gravity',
    'payload_step_time': '--payload-step', 'payload_step_mass': '--payload-step',
    'gc.payload_step_time': '--payload-step', 'gc.payload_step_mass': '--payload-step',
    'sensors.preset': '--sensors', 'sensors.seed': '--seed', 'plant.model': '--plant',
}
"""Parameter (of ``config.node_parameters``) → the option of exosuit-trial it comes from."""


def add_deployment_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--deployment SPEC`` and ``--in-process`` (checked by ``check_deployment``)."""
    parser.add_argument('--deployment', default='separate', metavar='SPEC',
                        help='which nodes share a process: '
                        f'{", ".join(NAMED)}, {IN_PROCESS} or a list such as '
                        "'plant,controller+cable,monitor' (see exosuit_control.trials.deployment)"
                        ' (default: %(default)s)')
    parser.add_argument('--in-process', dest='deployment', action='store_const',
                        const=IN_PROCESS, help='run every node inside this process '
                        '(same as --deployment in-process)')


def check_deployment(parser: argparse.ArgumentParser, spec: str) -> None:
    """Refuse (argparse's way, exit 2) a ``--deployment`` that is not one."""
    if spec == IN_PROCESS:
        return
    try:
        parse_deployment(spec)
    except ValueError as exc:
        parser.error(f'argument --deployment: {exc}')


def check_node_parameters(parser: argparse.ArgumentParser, parameters: NodeParameters,
                          options: Mapping[str, str]) -> None:
    """
    Refuse (argparse's way, exit 2) the first value a node's parameter table refuses.

    ``options`` names the command-line option each parameter comes from (by parameter name),
    so the error names what to change: ``argument --payload: payload_mass must be within
    [0, 25] kg, got 30.0``. A node would refuse the same value at start-up, after the other
    processes had started.
    """
    from exosuit_control.params.registry import TABLES  # ROS-free, but the models' defaults

    for node, values in parameters.items():
        rows = {p.name: p for p in TABLES[node]}
        for name, value in values.items():
            row = rows.get(name)
            reason = None if row is None else row.check(value)
            if reason:
                where = options.get(name)
                parser.error(f'argument {where}: {reason}' if where
                             else f'{node} refuses its parameter {reason}')


def add_plant_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--plant``: the plant's dynamics back end (its ``plant.model``)."""
    parser.add_argument('--plant', choices=PLANT_MODELS, default=PLANT_MODELS[0],
                        help="the plant's dynamics (docs/modelling.md): rigid_1dof, the paper's "
                        "Eq. 1 with a computed-torque human, or opensim_arm26, OpenSim's arm26 "
                        'driven by six muscles (needs OpenSim 4.6) (default: %(default)s)')


def add_namespace_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--namespace', type=_namespace, default='', metavar='NS',
                        help='run the graph under this ROS namespace, e.g. /left_arm: a second '
                        'arm on the same domain uses another (default: the root)')


def _namespace(text: str) -> str:
    """Parse a ROS namespace: absolute, tokens of letters, digits and _ not led by a digit."""
    name = text.rstrip('/') if text != '/' else ''
    tokens = name.split('/')[1:] if name.startswith('/') else None
    if name and (tokens is None or not all(
            t and (t[0].isalpha() or t[0] == '_') and all(c.isalnum() or c == '_' for c in t)
            and t.isascii() for t in tokens)):
        raise argparse.ArgumentTypeError(f'expected an absolute ROS namespace such as '
                                         f'/left_arm, got {text!r}')
    return name


def add_gc_arguments(parser: argparse.ArgumentParser, several: bool = False) -> None:
    """
    Add ``--gc-error`` and ``--gc-payload``: what GC is told differs from the plant.

    ``several``: ``--gc-error`` takes one value or more (a sweep runs GC at each).
    """
    each = ' (several: GC is run at each)' if several else ''
    parser.add_argument('--gc-error', type=_gc_error, default=[0.0] if several else 0.0,
                        nargs='+' if several else None, metavar='FRACTION',
                        help="GC's nominal forearm mass m_e and centre-of-mass distance l_c are "
                        f'off by this fraction, e.g. 0.2 = 20 %% high (AGC is told nothing)'
                        f'{each} (default: 0.0)')
    parser.add_argument('--gc-payload', type=_gc_payload, metavar='KG',
                        help='the payload GC is told, for the whole trial (default: the true '
                        'one, and its step)')


def add_sensor_arguments(parser: argparse.ArgumentParser, several: bool = False) -> None:
    """
    Add ``--sensors PRESET`` and ``--seed N``: what the controller measures.

    The figures are always of the truth. ``several``: ``--sensors`` takes one preset or more.
    """
    from exosuit_sim.sensors import SENSOR_PRESET_NAMES  # pure, numpy only

    each = ' (several: every trial under each)' if several else ''
    parser.add_argument('--sensors', choices=SENSOR_PRESET_NAMES,
                        default=['ideal'] if several else 'ideal',
                        nargs='+' if several else None,
                        help='sensor models the controller sees the plant through '
                        f'(docs/sensors.md): ideal (the truth), realistic or harsh{each} '
                        '(default: ideal)')
    parser.add_argument('--seed', type=int, default=0, metavar='N',
                        help='seed of the sensor noise: the same seed, the same trial '
                        '(default: %(default)s)')


def _gc_error(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a fraction, e.g. 0.2, got {text!r}') from None
    low, high = GC_ERROR_RANGE
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f'must be within [{low:g}, {high:g}], got {value}')
    return value


def _gc_payload(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected kg, got {text!r}') from None
    low, high = PAYLOAD_RANGE
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f'must be within [{low:g}, {high:g}] kg, got {value}')
    return value


MAX_DOMAIN_ID = 232
"""The largest ROS_DOMAIN_ID (Fast DDS's port arithmetic; see the ROS 2 docs on domain ids)."""


def domain_from_environment(parser: argparse.ArgumentParser) -> int | None:
    """
    Return ``ROS_DOMAIN_ID`` when it is set, else None.

    Set, ``ros2 topic echo`` on that domain sees the trial; None: the trial then runs on a free
    domain of its own.
    """
    text = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if not text:
        return None
    if not text.isdigit() or int(text) > MAX_DOMAIN_ID:
        parser.error(f'ROS_DOMAIN_ID must be an integer within [0, {MAX_DOMAIN_ID}], got '
                     f'{text!r}; unset it to run on a free domain')
    return int(text)


def check_positive(parser: argparse.ArgumentParser, option: str, value: float,
                   unit: str = 's') -> None:
    if not value > 0:
        parser.error(f'argument {option}: must be > 0 {unit}, got {value}')


Result = TypeVar('Result')


def check_payload_step(parser: argparse.ArgumentParser, step: tuple[float, float] | None,
                       duration_s: float) -> None:
    """Refuse a payload change that would come at or after the trial's end (exit 2)."""
    if step is not None and step[0] >= duration_s:
        parser.error(f'argument --payload-step: the change at {step[0]:g} s comes at or after '
                     f'the end of the {duration_s:g} s trial (--duration): it would never '
                     'happen')


def run_guarded(work: Callable[[], Result]) -> tuple[Result | None, int]:
    """
    Run a command's graph work; return (its result, 0), or (None, exit status) if it fails.

    On Ctrl-C/SIGTERM (None, 130), on a ``TrialError`` (None, 1), each said on stderr. The graph
    is stopped either way.
    """
    try:
        return work(), 0
    except KeyboardInterrupt:
        print('interrupted; all nodes stopped', file=sys.stderr)
        return None, 130
    except TrialError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return None, 1


def write_json(path: Path, doc: Mapping[str, object]) -> None:
    """Write ``doc`` as indented JSON into ``path`` (NaN as ``NaN``, as Python's json does)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2) + '\n')


def format_trial(s: TrialSummary) -> str:
    text = (f'{s.controller:>4} {s.payload_kg:>5g} kg'
            f'  RMS tau_h {s.rms_human_torque_nm:7.3f} N·m'
            f'  peak {s.peak_human_torque_nm:7.3f}'
            f'  RMS e {s.rms_tracking_error_rad:.4f} rad'
            f'  sigma^ {s.sigma_hat_final:.4f}/{s.sigma_true:.4f}'
            f'  E {s.metabolic_energy_j:7.2f} J  missed {s.missed_commands}')
    if s.loop is None:
        text += f'  {s.lockstep_steps_per_s:.0f} steps/s'
    else:
        loop = s.loop
        text += (f'\n      real time: {loop.stamp_span_s:.3f} s of stamps, skipped ticks '
                 f'{loop.skipped_ticks}, late {loop.late_ticks}, on time '
                 f'{loop.on_time_pct:.1f} %, latency p50 {loop.latency_p50_ms:.2f} ms, '
                 f'p99 {loop.latency_p99_ms:.2f} ms, tick jitter p99 '
                 f'{loop.tick_jitter_p99_ms:.2f} ms')
    if s.sensors != 'ideal':
        text += f'  sensors {s.sensors} (seed {s.sensor_seed})'
    if s.plant_model != PLANT_MODELS[0]:
        text += (f'\n      plant {s.plant_model}: muscles spent '
                 f'{s.probe_metabolic_energy_j:.2f} J (Umberger 2010 probe; the monitor '
                 f'estimates {s.metabolic_energy_j:.2f} J)')
    if s.dynamics_faults:
        text += (f'\n      PLANT DYNAMICS FAULTS: {s.dynamics_faults} (restarted from the last '
                 f'good state, motor torque zeroed); last: {s.dynamics_fault}')
    step = s.payload_step
    if step is not None:
        text += f'\n      payload -> {step.payload_kg:g} kg at {step.time_s:g} s: ' + \
            payload_step_figures(step, s.duration_s - step.time_s)
    return text


def payload_step_figures(step: PayloadStepTransient, left_s: float) -> str:
    """Describe a payload change's figures; one that could not be computed says why."""
    error = (f'sigma^ error 1 s later {100 * step.sigma_error_1s_after:.2f} %'
             if left_s >= 1.0 else
             f'sigma^ error 1 s later: not reached (the trial ends {left_s:.3g} s after the '
             'change)')
    settle = (f'within 5 % after {step.sigma_settle_time_s:.3f} s'
              if math.isfinite(step.sigma_settle_time_s) else
              f'within 5 %: not reached (sigma^ is not within 5 % of the new sigma at the '
              f'end of the trial, {left_s:.3g} s after the change)')
    window = 'that second' if left_s >= 1.0 else f'the {left_s:.3g} s left'
    return (f'{error}, {settle}, human torque in {window} peak '
            f'{step.peak_human_torque_1s_after_nm:.2f} N·m, RMS '
            f'{step.rms_human_torque_1s_after_nm:.2f} N·m')


def format_progress(k: int, count: int, config: TrialConfig) -> str:
    """Return the line the sweep prints as trial ``k`` of ``count`` starts."""
    what = [config.estimator] if config.controller == 'agc' else []
    what += [f'{config.sensors} sensors'] if config.sensors != 'ideal' else []
    if config.controller == 'gc' and config.gc_error:
        what.append(f'told the arm {100.0 * config.gc_error:+g} %')
    if config.controller == 'gc' and config.gc_payload is not None:
        what.append(f'told {config.gc_payload:g} kg')
    detail = f' ({", ".join(what)})' if what else ''
    return (f'[{k}/{count}] {LABELS[config.controller]} at {config.payload_kg:g} kg'
            f'{detail} ...')


def format_swept(s: TrialSummary, bag: BagInfo, seconds: float) -> str:
    """Return the line the sweep prints when a trial is done: its figures, bag and wall time."""
    loss = '' if bag.complete else f'  INCOMPLETE BAG: {bag.lost} messages lost'
    return (f'      RMS tau_h {s.rms_human_torque_nm:.3f} N·m, '
            f'E {s.metabolic_energy_j:.2f} J, sigma^ {s.sigma_hat_final:.4f}/'
            f'{s.sigma_true:.4f}, missed {s.missed_commands}; bag {bag.messages} '
            f'messages, {bag.size_bytes / 1e6:.1f} MB; {seconds:.1f} s{loss}')


def format_bag(info: BagInfo) -> str:
    loss = ('every message its publishers reported is in it' if info.complete
            else f'INCOMPLETE: {info.lost} messages lost')
    return (f'bag {info.path} ({info.storage}): {info.messages} messages, '
            f'{info.size_bytes / 1e6:.1f} MB; {loss}')


def format_comparison(c: Comparison) -> str:
    lines = [format_trial(t) for t in c.trials.values()]
    paper = c.paper_table_5_pct
    lines.append('')
    lines.append(f'Reduction vs unassisted at {c.payload_kg:g} kg '
                 '(paper: Table 5 for RMS human torque, Fig. 8 for metabolic cost)')
    lines.append('       RMS human torque          metabolic energy')
    lines.append('       ours      paper           ours      paper (high payloads)')
    for ctrl in ('gc', 'agc'):
        r = c.reduction[ctrl]
        p = f'{paper[ctrl]:5.0f} %' if paper else '    -  '
        fig8 = c.paper_fig_8_high_payload_pct[ctrl]
        lines.append(f'  {ctrl:>3}  {r.human_torque_rms_pct:6.1f} %  {p}        '
                     f'{r.metabolic_pct:6.1f} %  {fig8:5.0f} %')
    return '\n'.join(lines)
