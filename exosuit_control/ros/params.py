# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The parameter tables on the ROS side: descriptors, declaration and validation from the rows.

Each node lists its parameters once, ROS-free (``exosuit_control.params``: name, default, unit,
range or choices, description, live or read-only). ``declare`` declares them all with
``ParameterDescriptor``s carrying the description and a ``FloatingPointRange``/``IntegerRange``;
``validate`` checks a set-parameters request against the table and refuses the first bad
value with a reason a person can act on.
Parameters a node does not own (``use_sim_time``, …) are never refused here; at start-up a
loop node (one with a ``timing`` row) refuses ``use_sim_time:=false`` where it would be lockstep
only by default (``control.admission.time_source_problem``).

rclpy checks a descriptor's range and read-only flag before any set-parameters callback and
answers with its own terse reason; ``ParameterSet`` checks the table first, so a person reads
``payload_mass must be within [0, 25] kg, got -3.0`` instead.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any, Generic

from exosuit_control.control.admission import TIME_SOURCE_PARAMETER, time_source_problem
from exosuit_control.params.table import field_names, Param, TIMING, Typed, typed_values, Value
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter


def descriptor(p: Param) -> ParameterDescriptor:
    """Return the ``ParameterDescriptor`` of row ``p``: description, unit, range, read-only."""
    unit = f' [{p.unit}]' if p.unit else ''
    extra = f' One of: {", ".join(p.choices)}.' if p.choices else ''
    live = '' if p.live else ' Read-only at runtime.'
    d = ParameterDescriptor(name=p.name, description=f'{p.description}{unit}.{extra}{live}',
                            read_only=not p.live)
    if p.choices:  # what `ros2 param describe` shows as "Constraints"
        d.additional_constraints = f'one of: {", ".join(p.choices)}'
    if isinstance(p.default, float) and p.low is not None and p.high is not None:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(p.low), to_value=float(p.high), step=0.0)]
    elif (isinstance(p.default, int) and not isinstance(p.default, bool)
          and p.low is not None and p.high is not None):
        d.integer_range = [IntegerRange(
            from_value=int(p.low), to_value=int(p.high), step=1)]
    return d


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
            value = node.declare_parameter(p.name, default, descriptor(p)).value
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


class ParameterSet(Generic[Typed]):
    """
    A node's declared parameters, kept current: validated before and applied after a set.

    ``current`` is the node's typed parameters (``typed``, a frozen dataclass of
    ``params.typed``), a fresh instance after each accepted change; nodes read
    ``current.payload_mass``, never a string key. ``combined`` checks the values together on
    the typed parameters a request would give. ``on_change(names)`` runs after a successful
    set, in the executor's thread, i.e. between two callbacks and so always at a step boundary,
    never in the middle of one; ``names`` are the changed parameters' names on the wire.
    """

    def __init__(self, node: Node, table: Sequence[Param], typed: Callable[..., Typed],
                 on_change: Callable[[set[str]], None] | None = None,
                 combined: Callable[[Typed], str | None] | None = None) -> None:
        self._node = node
        self._table = tuple(table)
        self._rows = {p.name: p for p in table}
        self._typed = typed
        field_names(self._table)  # every row has a field of its own
        self._on_change = on_change
        self._combined = combined
        self._values = declare(node, table)
        self.current: Typed = typed_values(typed, self._table, self._values)
        if combined is not None:
            reason = combined(self.current)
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

    def _combined_reason(self, proposed: dict[str, Value]) -> str | None:
        if self._combined is None:
            return None
        return self._combined(typed_values(self._typed, self._table, proposed))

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
        result = validate(self._table, parameters, self._combined_reason, self._values)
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
            if self._values.get(row.name) != value:
                self._node.get_logger().info(
                    f'{row.name}: {_shown(self._values.get(row.name))} -> {_shown(value)}')
                self._values[row.name] = value
                changed.add(row.name)
        if changed:
            self.current = typed_values(self._typed, self._table, self._values)
        if changed and self._on_change is not None:
            self._on_change(changed)


SHOWN = 120
"""Characters of a value a parameter change's log line shows (a trial's JSON has ~600)."""


def _shown(value: object) -> str:
    text = repr(value)
    return text if len(text) <= SHOWN else f'{text[:SHOWN]}... ({len(text)} characters)'
