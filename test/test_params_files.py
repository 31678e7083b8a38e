# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Parameter files read as rcl reads them (``ros.params_files``), checked against rcl itself.

A node made on a kept rcl node (``ros.kept``) gets its files' values from this reader, where a
new process gets them from rcl; any value typed otherwise would change a warm trial. Here rcl's
reading is what a node made with ``--params-file`` in its arguments holds.
"""

from __future__ import annotations

import math
from pathlib import Path

from exosuit_control.params.registry import NODES
from exosuit_control.ros.params import ParameterError
from exosuit_control.ros.params_files import (
    namespace_of,
    parameter_files,
    read_parameter_files,
)
import pytest
import rclpy

CONFIG = Path(__file__).resolve().parents[1] / 'config'

TRICKY = """\
/**:
  ros__parameters:
    everyone: 1
    overridden: "by the node's entry below"
/**/probe:
  ros__parameters:
    overridden: 2.5
    small: 1e-05
    big: -2.5e+10
    plain_float: 3.0
    dot_float: .5
    integer: -42
    not_a_number: nan
    infinite: inf
    minus_infinite: -inf
    yaml_infinite: .inf
    yes_word: yes
    on_word: on
    off_word: Off
    true_word: True
    quoted_number: "1"
    quoted_true: 'true'
    word: hello
    nested:
      deeper:
        value: 7
    floats: [1.0, 2e-3, -4.5]
    integers: [1, 2, 3]
    words: ["a", b]
    flags: [true, false]
/other_node:
  ros__parameters:
    everyone: 99
/ns:
  probe:
    ros__parameters:
      only_in_ns: 1.5
"""


def rcl_reading(context, files, name, namespace=''):
    """Return {name: Parameter} as rcl reads ``files`` for node ``name`` (a node's overrides)."""
    args = ['--ros-args', *[a for f in files for a in ('--params-file', str(f))]]
    node = rclpy.create_node(name, namespace=namespace or None, context=context,
                             cli_args=args, start_parameter_services=False)
    try:
        return dict(node._parameter_overrides)
    finally:
        node.destroy_node()


def same(ours, theirs):
    assert sorted(p.name for p in ours) == sorted(theirs)
    for p in ours:
        rcl = theirs[p.name]
        assert p.type_ == rcl.type_, (p.name, p.type_, rcl.type_)
        if isinstance(p.value, float) and math.isnan(p.value):
            assert math.isnan(rcl.value), p.name
        else:
            assert list(p.value) == list(rcl.value) if isinstance(p.value, (list, tuple)) \
                else p.value == rcl.value, (p.name, p.value, rcl.value)


@pytest.mark.parametrize('node', [n.name for n in NODES if (CONFIG / f'{n.name}.yaml').exists()])
def test_every_installed_config_reads_as_rcl_reads_it(context, node):
    files = [CONFIG / f'{node}.yaml']
    same(read_parameter_files(files, node), rcl_reading(context, files, node))


@pytest.mark.parametrize('namespace', ['', '/ns'])
def test_every_kind_of_value_and_key_reads_as_rcl_reads_it(context, tmp_path, namespace):
    tricky = tmp_path / 'tricky.yaml'
    tricky.write_text(TRICKY)
    later = tmp_path / 'later.yaml'  # a later file wins
    later.write_text('/**/probe:\n  ros__parameters:\n    integer: 5\n')
    files = [tricky, later]
    ours = read_parameter_files(files, 'probe', namespace)
    same(ours, rcl_reading(context, files, 'probe', namespace))
    values = {p.name: p.value for p in ours}
    assert values['integer'] == 5 and values['overridden'] == 2.5
    assert ('only_in_ns' in values) == (namespace == '/ns')


def test_a_file_that_is_not_a_parameter_file_is_refused_with_its_name(tmp_path):
    for text in ('- a list\n', '/**/probe:\n  ros__parameters:\n    mixed: [1, "a"]\n',
                 'key: [unclosed\n'):
        bad = tmp_path / 'bad.yaml'
        bad.write_text(text)
        with pytest.raises(ParameterError, match='bad.yaml'):
            read_parameter_files([bad], 'probe')
    with pytest.raises(ParameterError, match='missing.yaml'):
        read_parameter_files([tmp_path / 'missing.yaml'], 'probe')


def test_the_files_and_the_namespace_come_from_the_arguments():
    args = ['--ros-args', '-r', '__ns:=/a', '--params-file', 'x.yaml', '--params-file', 'y.yaml']
    assert parameter_files([*args, '-p', 'a:=1']) == (
        ['x.yaml', 'y.yaml'], ['--ros-args', '-r', '__ns:=/a', '-p', 'a:=1'])
    assert namespace_of(['prog', '--ros-args', '-r', '__ns:=/a']) == '/a'
    assert namespace_of(['prog', '-r', '__ns:=/a']) == ''  # not a ROS argument
    assert namespace_of(['--ros-args', '--remap', 'probe:__ns:=/b'], args) == '/a'
    assert namespace_of(['--ros-args', '-r', '__ns:=/a'], ['--ros-args', '-r', '__ns:=/c']) \
        == '/c'
