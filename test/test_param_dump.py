# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Every node's parameters round-trip through ``ros2 param dump`` and ``--params-file``.

The dump is made the way the ``ros2 param dump`` verb makes it (ros2param, Jazzy): every listed
parameter's value, nested by its dots, written by PyYAML's ``yaml.dump`` with
``default_flow_style=False``; rcl's own YAML parser then reads it when the node starts from it.
A string value that rcl reads as another type (``nan`` as a double, ``on`` as a bool) makes the
node refuse to start: no parameter may have one.
"""

from __future__ import annotations

import math
from typing import Any

from exosuit_control.params.registry import TABLES
from exosuit_control.ros.nodes.registry import node_class
from exosuit_control.ros.nodes.trial_player import TrialPlayerNode
from exosuit_control.ros.nodes.trial_recorder import TrialRecorderNode
import pytest
import yaml

CLASSES = {name: node_class(name) for name in ('arm_plant', 'agc_controller',
                                               'cable_transmission', 'metabolic_monitor')}
CLASSES.update(trial_recorder=TrialRecorderNode, trial_player=TrialPlayerNode)


def _dump(node: Any) -> str:
    """Return what ``ros2 param dump /NODE`` prints for ``node``."""
    names = sorted(node._parameters)  # what list_parameters answers
    tree: dict[str, Any] = {}
    for name in names:
        here = tree
        for part in name.split('.')[:-1]:
            here = here.setdefault(part, {})
        here[name.split('.')[-1]] = node.get_parameter(name).value
    return yaml.dump({node.get_name(): {'ros__parameters': tree}}, default_flow_style=False)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


@pytest.mark.parametrize('name', CLASSES)
def test_a_dump_of_a_node_restarts_it_unchanged(name, context, tmp_path):
    # The recorder never overwrites a bag: its second start is told another path (after the
    # dump, which wins otherwise). The player plays a bag: the recorder's, empty.
    overrides, again = {}, {}
    if name in ('trial_recorder', 'trial_player'):
        recorder = TrialRecorderNode(context=context, cli_args=[
            '--ros-args', '-p', f'path:={tmp_path / "bag"}'])
        recorder.destroy_node()
        if name == 'trial_recorder':
            overrides, again = {'path': tmp_path / 'bag2'}, {'path': tmp_path / 'bag3'}
        else:
            overrides = {'bag': tmp_path / 'bag'}
    args = ['--ros-args', *(a for k, v in overrides.items() for a in ('-p', f'{k}:={v}'))]
    first = CLASSES[name](context=context, cli_args=args)
    try:
        dumped = _dump(first)
        before = {n: first.get_parameter(n).value for n in first._parameters}
    finally:
        first.destroy_node()
    params_file = tmp_path / f'{name}.yaml'
    params_file.write_text(dumped)
    second = CLASSES[name](context=context, cli_args=[
        '--ros-args', '--params-file', str(params_file),
        *(a for k, v in again.items() for a in ('-p', f'{k}:={v}'))])
    try:
        after = {n: second.get_parameter(n).value for n in second._parameters}
    finally:
        second.destroy_node()
    changed = {n: (before[n], after.get(n)) for n in before
               if n not in again and not _same(before[n], after.get(n))}
    assert not changed, f'{name}: changed by the round trip through\n{dumped}'
    assert set(TABLES[name]) and all(p.name in after for p in TABLES[name])


# rcl_yaml_param_parser's typing of a plain (unquoted) scalar: these words are booleans, and
# what strtol/strtod read whole is an integer or a double (nan and inf among them).
RCL_BOOLEANS = {'y', 'Y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON',
                'n', 'N', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF'}


def _rcl_reads_as_another_type(text: str) -> bool:
    if text in RCL_BOOLEANS:
        return True
    try:
        float(text)  # covers int too; Python's float() takes nan, inf, infinity like strtod
    except ValueError:
        return False
    return True


@pytest.mark.parametrize('name', TABLES)
def test_no_string_value_of_a_parameter_reads_as_another_type(name):
    for p in TABLES[name]:
        if isinstance(p.default, str):
            for value in (p.default, *p.choices):
                assert not _rcl_reads_as_another_type(value), f'{name} {p.name}: {value!r}'


def test_the_check_knows_what_rcl_reads_as_another_type():
    assert all(_rcl_reads_as_another_type(v) for v in ('nan', 'inf', '-1', '1e3', 'on', 'no'))
    assert not any(_rcl_reads_as_another_type(v) for v in ('not_finite', 'none', 'lockstep', ''))
