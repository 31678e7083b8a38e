# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
``--params-file`` documents read as rcl reads them, for a node made on a kept rcl node.

rcl reads a node's parameter files once, when it makes the rcl node; a node made again on a kept
one (``ros.kept``) is given its own files' values as ``parameter_overrides``, read here so that
it gets what a new process would get from the same files:

- the node's entries are those whose key matches its full name, ``/**`` and ``*`` wildcards as
  rcl has them (``/**/arm_plant``, ``/**``, ``/ns/arm_plant``, or nested ``ns: arm_plant:``),
  later files and later entries winning;
- a scalar is typed as ``rcl_yaml_param_parser`` types it, not as YAML 1.1 would: quoted is a
  string; else a bool (``true``, ``yes``, ``on``, ``y`` ... and their false), an integer, a
  double (``1e-05`` too, and ``nan``, ``inf``, ``.inf``), else a string; an array takes the
  type of its first item (mixed types are refused, as rcl refuses them).

``test_params_files`` checks this against rcl's own reading of the installed configs and of
every kind of value the sweep writes.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from pathlib import Path
import re

from exosuit_control.ros.params import ParameterError
from rclpy.parameter import Parameter
import yaml

PARAMETERS_KEY = 'ros__parameters'
_TRUE = frozenset('y Y yes Yes YES true True TRUE on On ON'.split())
_FALSE = frozenset('n N no No NO false False FALSE off Off OFF'.split())
_INTEGER = re.compile(r'[-+]?[0-9]+')
_DOUBLE = re.compile(r'[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?')
_SPECIAL = {'.nan': math.nan, '.NaN': math.nan, '.NAN': math.nan, '.inf': math.inf,
            '.Inf': math.inf, '.INF': math.inf, '-.inf': -math.inf, '-.Inf': -math.inf,
            '-.INF': -math.inf}

Value = bool | int | float | str


def parameter_files(cli_args: Sequence[str]) -> tuple[list[str], list[str]]:
    """Return the ``--params-file`` paths of ``cli_args``, in order, and the other arguments."""
    files: list[str] = []
    rest: list[str] = []
    args = iter(cli_args)
    for arg in args:
        if arg == '--params-file':
            path = next(args, None)
            if path is not None:
                files.append(path)
        else:
            rest.append(arg)
    return files, rest


def namespace_of(*arguments: Sequence[str]) -> str:
    """
    Return the namespace that ``-r __ns:=NS`` in ``arguments`` gives a node ('' : none).

    Of the ROS arguments (after ``--ros-args``) of each sequence in turn, the last one winning:
    a process's, then a node's own.
    """
    namespace = ''
    for args in arguments:
        ros = False
        for i, arg in enumerate(args):
            if arg == '--ros-args':
                ros = True
            elif arg == '--':
                ros = False
            elif ros and arg in ('-r', '--remap') and i + 1 < len(args):
                rule = args[i + 1].split(':=', 1)
                if len(rule) == 2 and rule[0].rpartition(':')[2] == '__ns':
                    namespace = rule[1]
    return namespace


def _scalar(node: yaml.ScalarNode) -> Value:
    text = node.value
    if node.style in ('"', "'"):
        return str(text)
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if _INTEGER.fullmatch(text):
        return int(text)
    if text in _SPECIAL:
        return _SPECIAL[text]
    if _DOUBLE.fullmatch(text) or text.lower().lstrip('+-') in ('nan', 'inf', 'infinity'):
        return float(text)
    return str(text)


def _value(node: yaml.Node, where: str) -> Value | list[Value]:
    if isinstance(node, yaml.ScalarNode):
        return _scalar(node)
    if isinstance(node, yaml.SequenceNode):
        items = [_value(item, where) for item in node.value]
        if not items or any(not isinstance(item, type(items[0])) or isinstance(item, list)
                            for item in items):
            raise ParameterError(f'{where}: an array is of one type of scalar, got {items!r}')
        return items  # type: ignore[return-value]
    raise ParameterError(f'{where}: not a parameter value')


def _flatten(node: yaml.Node, prefix: str, where: str,
             into: dict[str, Value | list[Value]]) -> None:
    if not isinstance(node, yaml.MappingNode):
        raise ParameterError(f'{where}: {PARAMETERS_KEY} is a mapping')
    for key, value in node.value:
        name = f'{prefix}{key.value}'
        if isinstance(value, yaml.MappingNode):
            _flatten(value, f'{name}.', where, into)
        else:
            into[name] = _value(value, f'{where}: {name}')


def _key_pattern(key: str) -> re.Pattern[str]:
    """Return the regular expression a node key (``/**/plant``, ``ns/*``) stands for."""
    parts = [p for p in key.split('/') if p]
    pattern = ''
    for part in parts:
        if part == '**':
            pattern += '(/[^/]+)*'
        else:
            pattern += '/' + re.escape(part).replace(r'\*', '[^/]*')
    return re.compile(pattern or '/')


def _entries(node: yaml.Node, path: str, where: str) -> list[tuple[str, yaml.Node]]:
    """Return (node key, its ``ros__parameters``) of a document, in order, nested keys joined."""
    if not isinstance(node, yaml.MappingNode):
        raise ParameterError(f'{where}: not a ROS parameter file')
    entries = []
    for key, value in node.value:
        if key.value == PARAMETERS_KEY:
            entries.append((path or '/', value))
        else:
            entries += _entries(value, f'{path}/{key.value}', where)
    return entries


def read_parameter_files(paths: Sequence[str | Path], name: str,
                         namespace: str = '') -> list[Parameter]:
    """
    Return the parameters that ``paths`` give node ``name`` in ``namespace``, as rcl would.

    Raises ``ParameterError`` (with the file) for a file that cannot be read or is not a ROS
    parameter file.
    """
    full_name = f'{namespace.rstrip("/")}/{name}' if namespace else f'/{name}'
    if not full_name.startswith('/'):
        full_name = '/' + full_name
    values: dict[str, Value | list[Value]] = {}
    for path in paths:
        try:
            document = yaml.compose(Path(path).read_text(), Loader=yaml.SafeLoader)
        except (OSError, yaml.YAMLError) as error:
            raise ParameterError(f'{path}: {error}') from None
        if document is None:
            continue
        for key, parameters in _entries(document, '', str(path)):
            if _key_pattern(key).fullmatch(full_name):
                _flatten(parameters, '', str(path), values)
    return [Parameter(key, value=value) for key, value in values.items()]
