# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What-if replay, the pure part: parameter overrides and how new commands differ from old ones.

The replay is open loop: the recorded plant samples (which carry the torques the *recorded*
commands produced) go to a fresh controller and cable; the plant is not simulated again, so a
changed command changes nothing downstream of it. With the recorded parameters the commands
must come out bit-identical; with others, the comparison says by how much and which way.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
import math
from typing import Any, TYPE_CHECKING

from exosuit_control.data.bags import Bag, decode
from exosuit_control.ros.recording import ESTIMATE_NAMES
from exosuit_control.ros.wire import cdr_stamp
from exosuit_control.trials.metrics import relative_error, rms

if TYPE_CHECKING:  # the tables come from the nodes; this module stays free of rclpy
    from exosuit_control.params.table import Param, Value

INPUT_TOPICS = ('/clock', '/joint_states', '/elbow/acceleration', '/human_torque',
                '/human/reference')
"""What the replay plays from the recorded bag: the plant's samples."""
OUTPUT_TOPICS = ('/assist_torque_cmd', '/agc/estimate', '/motor_torque_cmd')
"""What the fresh controller and cable publish, and the replay compares."""
OPEN_LOOP_NOTE = ('open loop: the recorded plant samples were fed to a fresh controller and '
                  'cable; the plant was not simulated again, so the samples (and the torques '
                  'they carry) are those the recorded commands produced')


def parse_override(text: str, tables: Mapping[str, Sequence[Param]]) -> tuple[str, str, Value]:
    """
    ``NAME=VALUE`` → (node, name, typed value), the node being whichever table has NAME.

    Raises ValueError with a reason a person can act on.
    """
    name, sep, raw = text.partition('=')
    if not sep or not name:
        raise ValueError(f'--param takes NAME=VALUE, got {text!r}')
    for node, table in tables.items():
        row = next((p for p in table if p.name == name), None)
        if row is None:
            continue
        value: Value
        try:
            if isinstance(row.default, bool):
                if raw.lower() not in ('true', 'false'):
                    raise ValueError
                value = raw.lower() == 'true'
            elif isinstance(row.default, int):
                value = int(raw)
            elif isinstance(row.default, float):
                value = float(raw)
            else:
                value = raw
        except ValueError:
            raise ValueError(f'{name} takes a {type(row.default).__name__}, got {raw!r}') from None
        reason = row.check(value)
        if reason:
            raise ValueError(reason)
        return node, name, value
    known = ', '.join(sorted({p.name for table in tables.values() for p in table}))
    raise ValueError(f'no node of the replay has a parameter {name!r} (known: {known})')


def first_by_stamp(bag: Bag, topic: str) -> dict[int, bytes]:
    """Each stamp's first message on ``topic`` (later ones are answers to resent samples)."""
    found: dict[int, bytes] = {}
    for m in bag.on(topic):
        stamp = cdr_stamp(m.data)
        if stamp is not None and stamp not in found:
            found[stamp] = m.data
    return found


def _values(topic: str, msgtype: str, data: bytes) -> dict[str, float]:
    msg = decode(msgtype, data)
    if topic == '/agc/estimate':
        index = {n: i for i, n in enumerate(msg.name)}
        return {n: float(msg.position[index[n]]) for n in ESTIMATE_NAMES if n in index}
    return {'torque': float(msg.wrench.torque.z)}


@dataclass(frozen=True)
class SeriesDifference:
    samples: int
    mean_recorded: float
    mean_replayed: float
    mean_difference: float
    """Replayed − recorded, averaged: which way it moved."""
    rms_difference: float
    max_abs_difference: float


def _difference(old: Sequence[float], new: Sequence[float]) -> SeriesDifference:
    diffs = [b - a for a, b in zip(old, new)]
    n = len(diffs)
    return SeriesDifference(
        samples=n,
        mean_recorded=math.fsum(old) / n if n else math.nan,
        mean_replayed=math.fsum(new) / n if n else math.nan,
        mean_difference=math.fsum(diffs) / n if n else math.nan,
        rms_difference=rms(diffs), max_abs_difference=max(map(abs, diffs), default=0.0))


def compare_outputs(recorded: Bag, replayed: Bag, sigma_true: float | None = None,
                    window_s: float | None = None, namespace: str = '') -> dict[str, object]:
    """
    Per output topic and field, how the replayed commands differ from the recorded ones.

    ``window_s`` limits the comparison to samples stamped before it (e.g. the learning phase).
    ``namespace``: the trial's (its topics are under it; the report names them without).
    With ``sigma_true``, also |σ̂ − σ|/σ of both at the last compared sample. ``samples``
    counts the recorded sample stamps compared, ``differing_samples`` those at which a command
    of any output topic is not the recorded one's bytes (or is missing).
    """
    report: dict[str, Any] = {'topics': {}, 'note': OPEN_LOOP_NOTE}
    compared: set[int] = set()
    differing: set[int] = set()
    for topic in OUTPUT_TOPICS:
        full = namespace + topic
        if full not in recorded.topics:
            continue
        old, new = first_by_stamp(recorded, full), first_by_stamp(replayed, full)
        stamps = sorted(s for s in old if window_s is None or s < window_s * 1e9)
        missing = [s for s in stamps if s not in new]
        common = [s for s in stamps if s in new]
        msgtype = recorded.topics[full].msgtype
        old_values = [_values(topic, msgtype, old[s]) for s in common]
        new_values = [_values(topic, msgtype, new[s]) for s in common]
        identical = sum(old[s] == new[s] for s in common)
        compared.update(stamps)
        differing.update(s for s in stamps if new.get(s) != old[s])
        fields = {}
        for name in (old_values[0] if old_values else {}):
            fields[name] = asdict(_difference([v[name] for v in old_values],
                                              [v[name] for v in new_values]))
        report['topics'][topic] = {
            'recorded_samples': len(stamps), 'replayed_samples': len(common),
            'missing_samples': len(missing), 'first_missing_ns': missing[:5],
            'identical_samples': identical,
            'identical': not missing and identical == len(stamps), 'fields': fields}
        if topic == '/agc/estimate' and sigma_true is not None and common:
            report['sigma_error'] = {
                'at_stamp_ns': common[-1],
                'recorded': relative_error(old_values[-1]['sigma'], sigma_true),
                'replayed': relative_error(new_values[-1]['sigma'], sigma_true)}
    report['identical'] = bool(report['topics']) and all(
        t['identical'] for t in report['topics'].values())
    report['samples'] = len(compared)
    report['differing_samples'] = len(differing)
    return report


def format_report(report: dict[str, Any], changes: Sequence[str] = ()) -> str:
    """
    Return the report as text.

    ``changes`` are what the replay changed (``--param`` overrides...): with none, a difference is
    not what a replay should give.
    """
    lines = []
    for topic, t in report['topics'].items():
        state = ('identical' if t['identical']
                 else f"{t['identical_samples']} of {t['recorded_samples']} identical"
                 + (f", {t['missing_samples']} missing" if t['missing_samples'] else ''))
        lines.append(f'{topic}: {t["replayed_samples"]} samples, {state}')
        for name, d in t['fields'].items():
            if name == 'prediction_error':
                continue
            lines.append(f'  {name:>8}: mean {d["mean_recorded"]:.6g} -> {d["mean_replayed"]:.6g}'
                         f'  (mean diff {d["mean_difference"]:+.3g}, RMS diff '
                         f'{d["rms_difference"]:.3g}, max |diff| {d["max_abs_difference"]:.3g})')
    if 'sigma_error' in report:
        e = report['sigma_error']
        lines.append(f"sigma^ error at {e['at_stamp_ns'] * 1e-9:g} s: recorded "
                     f"{100 * e['recorded']:.3g} %, replayed {100 * e['replayed']:.3g} %")
    samples, differing = report['samples'], report['differing_samples']
    if report['identical']:
        lines.append(f'IDENTICAL: the commands of all {samples} samples reproduce the recording '
                     'exactly')
    elif changes:
        lines.append(f'commands differ from the recording in {differing} of {samples} samples '
                     f'(expected: the replay changed {", ".join(changes)})')
    else:
        lines.append(f'commands differ from the recording in {differing} of {samples} samples, '
                     'with the recorded parameters: they should have reproduced it exactly')
    if 'plant_model' in report:
        lines.append(f"plant: {report['plant_model']}, as recorded (its samples replayed, not "
                     'simulated again)')
    lines.append(report['note'])
    return '\n'.join(lines)
