# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Declarative parameter tables: one row per parameter, descriptors and validation from it.

Each node lists its parameters once (name, default, unit, range or choices, description, live
or read-only). ``declare`` declares them all with ``ParameterDescriptor``s carrying the
description and a ``FloatingPointRange``/``IntegerRange``; ``validate`` checks a set-parameters
request against the table and refuses the first bad value with a reason a person can act on.
Parameters a node does not own (``use_sim_time``, …) are never refused here; at start-up a
loop node (one with a ``timing`` row) refuses ``use_sim_time:=false`` where it would be lockstep
only by default (``control.admission.time_source_problem``).

rclpy checks a descriptor's range and read-only flag before any set-parameters callback and
answers with its own terse reason; ``ParameterSet`` checks the table first, so a person reads
``payload_mass must be within [0, 25] kg, got -3.0`` instead.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
import math
from typing import Any

from exosuit_control.control.admission import TIME_SOURCE_PARAMETER, time_source_problem
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

Value = bool | int | float | str


@dataclass(frozen=True)
class Param:
    name: str
    default: Value
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    live: bool = False
    """May change while the node runs; otherwise read-only after start-up."""
    default_from: Callable[[Mapping[str, Value]], Value] | None = None
    """The default as a function of the parameters declared before this one (e.g. a preset's
    value for it); ``default`` is then what the table documents, the default of the default."""

    def check(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable, or None."""
        expected = type(self.default)
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
            return (f'{self.name} must be a {expected.__name__}, '
                    f'got {type(value).__name__} {value!r}')
        unit = f' {self.unit}' if self.unit else ''
        if isinstance(value, float) and not math.isfinite(value):
            return f'{self.name} must be finite, got {value}'
        if (isinstance(value, (int, float)) and self.low is not None and self.high is not None
                and not self.low <= value <= self.high):
            return (f'{self.name} must be within [{_number(self.low)}, {_number(self.high)}]'
                    f'{unit}, got {value}')
        if self.choices and value not in self.choices:
            return f'{self.name} must be one of {", ".join(self.choices)}, got {value!r}'
        return None

    def descriptor(self) -> ParameterDescriptor:
        unit = f' [{self.unit}]' if self.unit else ''
        extra = f' One of: {", ".join(self.choices)}.' if self.choices else ''
        live = '' if self.live else ' Read-only at runtime.'
        d = ParameterDescriptor(name=self.name, description=f'{self.description}{unit}.{extra}'
                                f'{live}', read_only=not self.live)
        if self.choices:  # what `ros2 param describe` shows as "Constraints"
            d.additional_constraints = f'one of: {", ".join(self.choices)}'
        if isinstance(self.default, float) and self.low is not None and self.high is not None:
            d.floating_point_range = [FloatingPointRange(
                from_value=float(self.low), to_value=float(self.high), step=0.0)]
        elif (isinstance(self.default, int) and not isinstance(self.default, bool)
              and self.low is not None and self.high is not None):
            d.integer_range = [IntegerRange(
                from_value=int(self.low), to_value=int(self.high), step=1)]
        return d


def _number(x: float) -> str:
    """Format a bound as a person reads it: 0.001, 1e+06, and an integer's every digit."""
    return str(x) if isinstance(x, int) else f'{x:g}'


class ParameterError(ValueError):
    """A start-up parameter value that the node refuses."""


def declare(node: Node, table: Sequence[Param]) -> dict[str, Value]:
    """
    Declare every parameter of ``table`` on ``node``; return their values.

    Raises ``ParameterError`` naming the first bad override, so a node refuses to start on a
    bad YAML value instead of running with something nobody asked for; and, on a loop node, for
    ``use_sim_time:=false`` with the default lockstep (``control.admission``).
    """
    values: dict[str, Value] = {}
    overrides = node._parameter_overrides  # rclpy keeps --ros-args -p values here until declared
    for p in table:
        default = p.default if p.default_from is None else p.default_from(values)
        given = overrides.get(p.name)
        if (given is not None and isinstance(p.default, float)
                and given.type_ == Parameter.Type.INTEGER):
            # `-p rate_hz:=200` is an integer to the command line: a double to us, as at runtime.
            overrides[p.name] = Parameter(p.name, Parameter.Type.DOUBLE, float(given.value))
        reason = p.check(given.value) if given is not None else None
        if reason:  # before rclpy's descriptor check, whose reason is terser
            raise ParameterError(f'{node.get_name()}: {reason}')
        try:
            value = node.declare_parameter(p.name, default, p.descriptor()).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ParameterError(f'{node.get_name()}: {exc}') from None
        reason = p.check(value)
        if reason:
            raise ParameterError(f'{node.get_name()}: {reason}')
        values[p.name] = float(value) if isinstance(p.default, float) else value
    if TIMING in values:
        given = overrides.get(TIME_SOURCE_PARAMETER)
        reason = time_source_problem(
            str(values[TIMING]), TIMING in overrides,
            given.value if given is not None and given.type_ == Parameter.Type.BOOL else None)
        if reason:
            raise ParameterError(f'{node.get_name()}: {reason}')
    return values


TIMING = 'timing'
"""The row of a loop node's stepping (lockstep or realtime): with it, the time-source rule."""


def validate(table: Sequence[Param], parameters: Iterable[Parameter],
             combined: Callable[[dict[str, Value]], str | None] | None = None,
             current: dict[str, Value] | None = None) -> SetParametersResult:
    """
    Check a set-parameters request: the first bad value is refused with its reason.

    ``combined`` checks the values together (e.g. a lower bound above an upper one) on
    ``current`` updated with the request.
    """
    rows = {p.name: p for p in table}
    proposed = dict(current or {})
    for parameter in parameters:
        row = rows.get(parameter.name)
        if row is None:
            continue  # not ours (use_sim_time, qos overrides, …)
        reason = row.check(parameter.value)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        proposed[row.name] = (float(parameter.value) if isinstance(row.default, float)
                              else parameter.value)
    if combined is not None:
        reason = combined(proposed)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
    return SetParametersResult(successful=True)


def _allowed(p: Param) -> str:
    """Return the values ``p`` takes as the tables show them: its choices or its range."""
    if p.choices:
        return ', '.join(p.choices)
    if p.low is not None and p.high is not None:
        return f'[{_number(p.low)}, {_number(p.high)}]'
    return ''


def markdown_table(node_name: str, table: Sequence[Param]) -> str:
    """docs/parameters.md's table for one node, from the same rows."""
    lines = [f'**{node_name}**', '', '| name | default | unit | range | live | description |',
             '|---|---|---|---|---|---|']
    for p in table:
        allowed = _allowed(p)
        lines.append(f'| `{p.name}` | `{p.default}` | {p.unit} | {allowed} | '
                     f'{"yes" if p.live else "no"} | {p.description} |')
    return '\n'.join(lines)


def help_text(executable: str, table: Sequence[Param]) -> str:
    """
    Return a node executable's ``--help`` epilogue: how to set parameters, and every parameter.

    From the same rows as the node's declarations and docs/parameters.md.
    """
    lines = ['ROS arguments follow --ros-args, e.g.:',
             f'  {executable} --ros-args -p NAME:=VALUE --params-file FILE.yaml '
             '-r __ns:=/left_arm',
             f'live parameters also change while it runs: ros2 param set /{executable} NAME '
             'VALUE.']
    if any(p.name == TIMING for p in table):
        lines += ['timing, not use_sim_time, chooses real time (-p timing:=realtime); '
                  'use_sim_time:=false',
                  "alone is refused: the default timing, lockstep, steps on the plant's sim "
                  'time.']
    lines += ['', 'parameters (default; unit; range or choices; live or read-only):']
    for p in table:
        facts = [repr(p.default), p.unit, _allowed(p), 'live' if p.live else 'read-only']
        lines.append(f'  {p.name} ({"; ".join(f for f in facts if f)})')
        lines.append(f'      {p.description}')
    return '\n'.join(lines)


class ParameterSet:
    """
    A node's declared parameters, kept current: validated before and applied after a set.

    ``on_change(names)`` runs after a successful set, in the executor's thread, i.e. between two
    callbacks and so always at a step boundary, never in the middle of one.
    """

    def __init__(self, node: Node, table: Sequence[Param],
                 on_change: Callable[[set[str]], None] | None = None,
                 combined: Callable[[dict[str, Value]], str | None] | None = None) -> None:
        self._node = node
        self._table = tuple(table)
        self._rows = {p.name: p for p in table}
        self._on_change = on_change
        self._combined = combined
        self.values = declare(node, table)
        if combined is not None:
            reason = combined(self.values)
            if reason:
                raise ParameterError(f'{node.get_name()}: {reason}')
        node.add_pre_set_parameters_callback(self._coerce)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._applied)
        # rclpy 7.1 checks descriptors (range, read-only) before any on-set callback; check the
        # table before that, so the reason given is ours. Declarations (check_read_only=False)
        # go straight through.
        descriptor_check = node._apply_descriptors

        def checked(parameters: list[Parameter], descriptors: Any,
                    check_read_only: bool = True) -> SetParametersResult:
            if check_read_only:
                result = self._refuse(parameters)
                if result is not None:
                    node.get_logger().warning(f'refused parameter change: {result.reason}')
                    return result
            return descriptor_check(parameters, descriptors, check_read_only)

        node._apply_descriptors = checked  # type: ignore[method-assign, assignment]

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def _refuse(self, parameters: list[Parameter]) -> SetParametersResult | None:
        for parameter in parameters:
            row = self._rows.get(parameter.name)
            if row is None:
                continue
            if not row.live:
                return SetParametersResult(
                    successful=False,
                    reason=f'{row.name} is read-only while the node runs; restart it with '
                    f'--ros-args -p {row.name}:=<value>')
            reason = row.check(parameter.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return None

    def _coerce(self, parameters: list[Parameter]) -> list[Parameter]:
        # `ros2 param set /arm_plant payload_mass 4` sends an integer: accept it for a double.
        return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                if p.type_ == Parameter.Type.INTEGER and p.name in self._rows
                and isinstance(self._rows[p.name].default, float) else p
                for p in parameters]

    def _validate(self, parameters: list[Parameter]) -> SetParametersResult:
        result = validate(self._table, parameters, self._combined, self.values)
        if not result.successful:
            self._node.get_logger().warning(f'refused parameter change: {result.reason}')
        return result

    def _applied(self, parameters: list[Parameter]) -> None:
        changed = set()
        for parameter in parameters:
            row = self._rows.get(parameter.name)
            if row is None:
                continue
            value = float(parameter.value) if isinstance(row.default, float) else parameter.value
            if self.values.get(row.name) != value:
                self._node.get_logger().info(
                    f'{row.name}: {self.values.get(row.name)!r} -> {value!r}')
                self.values[row.name] = value
                changed.add(row.name)
        if changed and self._on_change is not None:
            self._on_change(changed)
