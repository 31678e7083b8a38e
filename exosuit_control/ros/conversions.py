# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Messages ↔ plain values. The only module besides the nodes that knows message layouts.

Every ``*_from_msg`` raises ``MalformedMessage`` (a ``ValueError``) for a message the graph
cannot use: a stamp with a negative sec (sim time starts at 0) or a nanosec ≥ 10⁹, missing
joint names, arrays shorter than the names, non-finite numbers. Nodes count and drop those;
nothing downstream ever sees a NaN or a stamp that is not one.

Wire fast path (``exosuit_control.ros.wire``): ``wire_parser(parse)`` gives, for the parsers below,
the same parser working on the message's serialised bytes (a raw subscription), and the
``*_out`` functions give what to publish — the message's bytes. Both skip rclpy's conversion
to and from Python message objects, the largest per-message cost of a Python node, and give
exactly the values, stamps and refusals of the message path (``test_wire.py``).
``EXOSUIT_WIRE=0`` in the environment switches every node back to message objects.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import math
import os
from typing import Any, Protocol, TypeVar

from exosuit_control.ros import wire
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

ELBOW = 'elbow'
MOTOR = 'motor'
_ELBOW_MOTOR = (ELBOW, MOTOR)
NS_PER_S = 1_000_000_000


class MalformedMessage(ValueError):
    """
    A message that cannot be used; the text says why.

    ``stamp_ns`` is the message's stamp when it could be read, so that a node can still answer
    that sample (with zero torque).
    """

    def __init__(self, reason: str, stamp_ns: int | None = None) -> None:
        super().__init__(reason)
        self.stamp_ns = stamp_ns


class Stamp(Protocol):
    """A header's stamp as the parsers read it (``builtin_interfaces/Time`` has no stubs)."""

    sec: int
    nanosec: int


def stamp_to_ns(stamp: Stamp) -> int:
    """Return the stamp in ns as it is, unchecked (the parsers below use ``valid_stamp_ns``)."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def valid_stamp_ns(stamp: Stamp) -> int:
    """
    Return the stamp in ns; raise ``MalformedMessage`` if the graph cannot use it.

    It cannot when sec < 0 (sim time starts at 0) or nanosec is outside [0, 10⁹) — the wire path's
    refusals, in its words (``wire.stamp_problem``). No stamp ns to answer with then (``stamp_ns``
    is None).
    """
    sec, nanosec = stamp.sec, stamp.nanosec
    if sec < 0 or not 0 <= nanosec < NS_PER_S:
        raise MalformedMessage(str(wire.stamp_problem(sec, nanosec)))
    return sec * NS_PER_S + nanosec


def set_stamp(stamp: Stamp, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(ns, NS_PER_S)


def _finite(value: float, what: str, stamp: int | None = None) -> float:
    if not math.isfinite(value):
        raise MalformedMessage(f'{what} is not finite ({value})', stamp)
    return float(value)  # a plain float also from a rosbags message's numpy array


@dataclass(frozen=True)
class JointSample:
    """/joint_states as values: elbow θ, θ̇, τ_a and motor θ_m, θ̇_m, τ_m (SI)."""

    stamp_ns: int
    angle: float
    velocity: float
    assist_torque: float
    motor_angle: float
    motor_velocity: float
    motor_torque: float


def _field(values: Sequence[float], index: int, what: str, stamp: int | None = None) -> float:
    if index >= len(values):
        raise MalformedMessage(f'{what} missing (array has {len(values)} entries)', stamp)
    return _finite(values[index], what, stamp)


def _joint_sample(stamp_ns: int, names: Sequence[str], position: Sequence[float],
                  velocity: Sequence[float], effort: Sequence[float]) -> JointSample:
    if (names == _ELBOW_MOTOR and len(position) >= 2 and len(velocity) >= 2
            and len(effort) >= 2):
        # The layout the plant writes (the wire path's names are a tuple): one finiteness check
        # for all six (a sum that overflows only sends it the long way, which decides).
        a, ma, v, mv, t, mt = (position[0], position[1], velocity[0], velocity[1], effort[0],
                               effort[1])
        if math.isfinite(a + ma + v + mv + t + mt):
            return JointSample(stamp_ns, a, v, t, ma, mv, mt)
    try:
        e, m = names.index(ELBOW), names.index(MOTOR)
    except ValueError:
        raise MalformedMessage(
            f'joint_states must name {ELBOW!r} and {MOTOR!r}, got {list(names)}',
            stamp_ns) from None
    return JointSample(
        stamp_ns=stamp_ns,
        angle=_field(position, e, 'elbow position', stamp_ns),
        velocity=_field(velocity, e, 'elbow velocity', stamp_ns),
        assist_torque=_field(effort, e, 'elbow effort', stamp_ns),
        motor_angle=_field(position, m, 'motor position', stamp_ns),
        motor_velocity=_field(velocity, m, 'motor velocity', stamp_ns),
        motor_torque=_field(effort, m, 'motor effort', stamp_ns),
    )


def joint_sample_from_msg(msg: JointState) -> JointSample:
    return _joint_sample(valid_stamp_ns(msg.header.stamp), list(msg.name), msg.position,
                         msg.velocity, msg.effort)


def stamped_joint_sample(msg: JointState) -> tuple[int, JointSample]:
    """(stamp ns, sample): the same shape as the other ``*_from_msg`` parsers."""
    sample = joint_sample_from_msg(msg)
    return sample.stamp_ns, sample


def fill_joint_state(msg: JointState, s: JointSample) -> JointState:
    set_stamp(msg.header.stamp, s.stamp_ns)
    msg.name = [ELBOW, MOTOR]
    msg.position = [s.angle, s.motor_angle]
    msg.velocity = [s.velocity, s.motor_velocity]
    msg.effort = [s.assist_torque, s.motor_torque]
    return msg


def torque_from_msg(msg: WrenchStamped) -> tuple[int, float]:
    """(stamp ns, torque.z)."""
    stamp = valid_stamp_ns(msg.header.stamp)
    return stamp, _finite(msg.wrench.torque.z, 'torque.z', stamp)


def fill_torque(msg: WrenchStamped, stamp_ns: int, torque: float) -> WrenchStamped:
    set_stamp(msg.header.stamp, stamp_ns)
    msg.wrench.torque.z = torque
    return msg


def acceleration_from_msg(msg: AccelStamped) -> tuple[int, float]:
    """(stamp ns, angular.z = θ̈)."""
    stamp = valid_stamp_ns(msg.header.stamp)
    return stamp, _finite(msg.accel.angular.z, 'angular.z', stamp)


def fill_acceleration(msg: AccelStamped, stamp_ns: int, value: float) -> AccelStamped:
    set_stamp(msg.header.stamp, stamp_ns)
    msg.accel.angular.z = value
    return msg


def _named_values(stamp_ns: int, present: Sequence[str], position: Sequence[float],
                  names: Sequence[str]) -> tuple[int, list[float]]:
    if present == names and len(position) >= len(names):
        # The usual layout, the values in the order wanted (same checks, no lookup table;
        # ``present`` is only ever equal to ``names`` on the wire path, whose names are distinct).
        values = list(position[:len(names)])
        if math.isfinite(sum(values)):  # else the long way says which one
            return stamp_ns, values
    index = {n: i for i, n in enumerate(present)}
    values = []
    for name in names:
        if name not in index:
            raise MalformedMessage(f'{name!r} missing from {list(present)}', stamp_ns)
        values.append(_field(position, index[name], name, stamp_ns))
    return stamp_ns, values


def named_values_from_msg(msg: JointState, names: Sequence[str]) -> tuple[int, list[float]]:
    """Read a named-values JointState (positions by name): /agc/estimate, /metabolic/*."""
    return _named_values(valid_stamp_ns(msg.header.stamp), msg.name, msg.position, names)


def fill_named_values(msg: JointState, stamp_ns: int, names: Sequence[str],
                      position: Sequence[float], velocity: Sequence[float] = ()) -> JointState:
    set_stamp(msg.header.stamp, stamp_ns)
    msg.name = list(names)
    msg.position = list(position)
    msg.velocity = list(velocity)
    return msg


# -- wire fast path ----------------------------------------------------------------------------
USE_WIRE = os.environ.get('EXOSUIT_WIRE', '1') != '0'
"""Raw subscriptions and serialised publishing for the graph's streams (``EXOSUIT_WIRE=0``:
message objects everywhere)."""

Parsed = TypeVar('Parsed')


def _from_wire(msg_type: object, read: Callable[[bytes], object], build: Callable[[Any], Parsed],
               from_msg: Callable[[Any], Parsed]) -> Callable[[bytes], Parsed]:
    def parse(data: bytes) -> Parsed:
        try:
            values = read(data)
        except wire.UnsupportedEncoding:
            # Not plain CDR (another middleware's encoding): let rclpy deserialise it.
            from rclpy.serialization import deserialize_message
            try:
                msg = deserialize_message(data, msg_type)
            except Exception as exc:  # whatever rclpy raises for bytes it cannot read
                raise MalformedMessage(f'cannot deserialise: {exc}') from None
            return from_msg(msg)
        except wire.WireFormatError as exc:
            # The stamp, if the bytes hold one, so that the sample can still be answered.
            raise MalformedMessage(str(exc), wire.cdr_stamp(data)) from None
        return build(values)
    return parse


def _joint_from_values(values: wire.JointStateFields) -> tuple[int, JointSample]:
    sample = _joint_sample(*values)
    return sample.stamp_ns, sample


def _z_from_values(what: str) -> Callable[[tuple[int, float]], tuple[int, float]]:
    return lambda values: (values[0], _finite(values[1], what, values[0]))


_WIRE_PARSERS: dict[Callable[[Any], object], Callable[[bytes], Any]] = {
    stamped_joint_sample: _from_wire(JointState, wire.read_joint_state, _joint_from_values,
                                     stamped_joint_sample),
    torque_from_msg: _from_wire(WrenchStamped, wire.read_stamped_last,
                                _z_from_values('torque.z'), torque_from_msg),
    acceleration_from_msg: _from_wire(AccelStamped, wire.read_stamped_last,
                                      _z_from_values('angular.z'), acceleration_from_msg),
}


def named_values_parser(names: Sequence[str]) -> Callable[[JointState], tuple[int, list[float]]]:
    """``named_values_from_msg`` for these (distinct) names, with a wire counterpart."""
    names = tuple(names)
    if len(set(names)) != len(names):
        raise ValueError(f'names must be distinct, got {names}')

    def parse(msg: JointState) -> tuple[int, list[float]]:
        return named_values_from_msg(msg, names)

    _WIRE_PARSERS[parse] = _from_wire(
        JointState, wire.read_joint_state,
        lambda v: _named_values(v[0], v[1], v[2], names), parse)
    return parse


def named_value_parser(name: str) -> Callable[[JointState], tuple[int, float]]:
    """Return a parser of the value ``name`` of a named-values JointState, and its wire twin."""
    names = (name,)

    def one(stamp_ns: int, values: list[float]) -> tuple[int, float]:
        return stamp_ns, values[0]

    def parse(msg: JointState) -> tuple[int, float]:
        return one(*named_values_from_msg(msg, names))

    _WIRE_PARSERS[parse] = _from_wire(
        JointState, wire.read_joint_state,
        lambda v: one(*_named_values(v[0], v[1], v[2], names)), parse)
    return parse


def wire_enabled() -> bool:
    """Whether nodes subscribe raw and publish bytes (``EXOSUIT_WIRE``)."""
    return USE_WIRE


def wire_parser(parse: Callable[[Any], Parsed]) -> Callable[[bytes], Parsed] | None:
    """Return the wire twin of this module's message parser, or None (also if switched off)."""
    return _WIRE_PARSERS.get(parse) if USE_WIRE else None


def reader(parse: Callable[[Any], Parsed]) -> tuple[Callable[[Any], Parsed], bool]:
    """
    Return what reads a subscription's messages, and whether the subscription is raw.

    The reader is the wire counterpart of ``parse`` where there is one and the wire path is on,
    else ``parse``.
    """
    from_wire = wire_parser(parse)
    return (parse, False) if from_wire is None else (from_wire, True)


def torque_from_data(data: WrenchStamped | bytes) -> tuple[int, float]:
    """``torque_from_msg`` for a message or its serialised bytes (a raw subscription)."""
    if isinstance(data, bytes):
        from_wire: Callable[[bytes], tuple[int, float]] = _WIRE_PARSERS[torque_from_msg]
        return from_wire(data)
    return torque_from_msg(data)


def torque_out(msg: WrenchStamped, stamp_ns: int, torque: float) -> WrenchStamped | bytes:
    """
    Return what to publish for ``fill_torque(msg, stamp_ns, torque)``.

    That is its bytes (``msg`` is only filled when the wire path is off).
    """
    if USE_WIRE:
        return wire.stamped_z(stamp_ns, torque)
    return fill_torque(msg, stamp_ns, torque)


def acceleration_out(msg: AccelStamped, stamp_ns: int, value: float) -> AccelStamped | bytes:
    """Return what to publish for ``fill_acceleration``."""
    if USE_WIRE:
        return wire.stamped_z(stamp_ns, value)
    return fill_acceleration(msg, stamp_ns, value)


def joint_state_out(msg: JointState, s: JointSample) -> JointState | bytes:
    """Return what to publish for ``fill_joint_state``."""
    if USE_WIRE:
        return wire.joint_state(
            s.stamp_ns, _ELBOW_MOTOR, (s.angle, s.motor_angle), (s.velocity, s.motor_velocity),
            (s.assist_torque, s.motor_torque))
    return fill_joint_state(msg, s)


def named_values_out(msg: JointState, stamp_ns: int, names: Sequence[str],
                     position: Sequence[float],
                     velocity: Sequence[float] = ()) -> JointState | bytes:
    """Return what to publish for ``fill_named_values``."""
    if USE_WIRE:
        return wire.joint_state(stamp_ns, names if type(names) is tuple else tuple(names),
                                position, velocity)
    return fill_named_values(msg, stamp_ns, names, position, velocity)


def clock_out(msg: Clock, stamp_ns: int) -> Clock | bytes:
    """Return what to publish on /clock for sim time ``stamp_ns``."""
    if USE_WIRE:
        return wire.clock(stamp_ns)
    set_stamp(msg.clock, stamp_ns)
    return msg
