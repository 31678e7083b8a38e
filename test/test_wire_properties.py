# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Properties of the wire codec, with hypothesis.

Whatever bytes arrive, the readers and the conversions wire parsers refuse them with
``WireFormatError``/``MalformedMessage`` or read them, never anything else; what ``wire`` writes it
reads back bit for bit; what rclpy's serialiser writes it reads as rclpy's deserialiser does; a
message and its bytes get the same value or the same refusal; and its caches stay within their
bounds.

Deterministic: every test runs with ``derandomize=True`` (its examples follow from a hash of
the test, the same on every machine and run) and no example database, so CI tries exactly the
examples a local run tried.
"""

from __future__ import annotations

import struct

from exosuit_control.ros import conversions, wire
from exosuit_control.ros.conversions import (
    acceleration_from_msg,
    MalformedMessage,
    named_values_parser,
    stamped_joint_sample,
    torque_from_msg,
    wire_parser,
)
from geometry_msgs.msg import AccelStamped, WrenchStamped
from hypothesis import event, given, HealthCheck, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState


def properties(max_examples: int) -> settings:
    return settings(max_examples=max_examples, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


S_NS = 1_000_000_000
ESTIMATE = named_values_parser(('inertia', 'sigma'))
MESSAGE_PARSERS = (stamped_joint_sample, ESTIMATE, torque_from_msg, acceleration_from_msg)
WIRE_PARSERS = tuple(wire_parser(parse) for parse in MESSAGE_PARSERS)
READERS = (wire.read_joint_state, wire.read_stamped_last, wire.read_stamped_6d)

valid_stamps = st.integers(0, (2**31 - 1) * S_NS + S_NS - 1)
any_sec = st.integers(-2**31, 2**31 - 1)
any_nanosec = st.one_of(st.integers(0, 2**32 - 1), st.sampled_from([S_NS - 1, S_NS]))
doubles = st.floats(width=64)  # NaNs (payloads, signs) and infinities included
arrays = st.lists(doubles, max_size=8)
names = st.lists(st.text(max_size=10), max_size=6).map(tuple)
# rclpy's strings are C strings: no NUL inside.
ros_text = st.text(st.characters(codec='utf-8', exclude_characters='\x00'), max_size=10)
ros_names = st.lists(st.one_of(st.sampled_from(['elbow', 'motor', 'inertia', 'sigma']),
                               ros_text), max_size=5)


def bits(value):
    """Return what to compare, floats as their 64-bit patterns (NaN == NaN, payload and all)."""
    if isinstance(value, float):
        return struct.pack('<d', value)
    if isinstance(value, (tuple, list)):
        return tuple(bits(v) for v in value)
    return value


def as_tuple(msg: JointState):
    return (conversions.stamp_to_ns(msg.header.stamp), tuple(msg.name), tuple(msg.position),
            tuple(msg.velocity), tuple(msg.effort))


def feed_everything(data: bytes) -> None:
    """Every reader and wire parser on ``data``: a value or the refusal, nothing else."""
    for read in READERS:
        try:
            result = read(data)
        except wire.WireFormatError:
            event(f'{read.__name__} refused')
            continue
        event(f'{read.__name__} read')
        assert isinstance(result[0], int) and result[0] >= 0
    stamp = wire.cdr_stamp(data)
    assert stamp is None or stamp >= 0
    for parse in WIRE_PARSERS:
        try:
            parse(data)
        except MalformedMessage as exc:
            assert exc.stamp_ns is None or exc.stamp_ns >= 0


def outcome(parse, arg):
    try:
        return parse(arg)
    except MalformedMessage as exc:
        return 'malformed', str(exc), exc.stamp_ns


# -- any bytes ---------------------------------------------------------------------------------
encapsulations = st.sampled_from([wire.CDR_LE, b'\x00\x00\x00\x00', b'\x00\x01\x00\x03', b''])
words = st.one_of(  # what CDR is made of: small counts and lengths, doubles, text, anything
    st.integers(0, 3).map(lambda n: struct.pack('<I', n)),
    doubles.map(lambda x: struct.pack('<d', x)),
    st.text(max_size=6).map(lambda t: struct.pack('<I', len(t.encode()) + 1) + t.encode()
                            + b'\x00'),
    st.binary(max_size=8))
after_a_header = st.builds(  # an empty frame_id, then words: the names and arrays are anything
    lambda sec, nanosec, parts: (wire.CDR_LE + struct.pack('<iI', sec, nanosec)
                                 + b'\x01\x00\x00\x00\x00\x00\x00\x00' + b''.join(parts)),
    any_sec, any_nanosec, st.lists(words, min_size=1, max_size=24))


@properties(800)
@given(st.one_of(st.binary(max_size=160),
                 st.tuples(encapsulations, st.binary(max_size=160)).map(b''.join),
                 after_a_header))
def test_any_bytes_are_read_or_refused(data):
    feed_everything(data)


# -- what wire writes, and what rclpy writes ---------------------------------------------------
@properties(300)
@given(valid_stamps, names, arrays, arrays, arrays)
def test_a_joint_state_wire_writes_reads_back_exactly(stamp, joint_names, position, velocity,
                                                      effort):
    data = wire.joint_state(stamp, joint_names, position, velocity, effort)
    expected = bits((stamp, joint_names, tuple(position), tuple(velocity), tuple(effort)))
    assert bits(wire.read_joint_state(data)) == expected
    assert bits(wire.read_joint_state(data)) == expected  # now as a known name section
    assert wire.cdr_stamp(data) == stamp


@properties(200)
@given(valid_stamps, ros_text, st.lists(ros_text, max_size=6), arrays, arrays, arrays)
def test_a_joint_state_rclpy_writes_is_read_as_rclpy_reads_it(stamp, frame, joint_names,
                                                              position, velocity, effort):
    msg = JointState(name=joint_names, position=position, velocity=velocity, effort=effort)
    msg.header.frame_id = frame
    conversions.set_stamp(msg.header.stamp, stamp)
    data = serialize_message(msg)
    theirs = as_tuple(deserialize_message(data, JointState))
    assert bits(theirs) == bits((stamp, tuple(joint_names), tuple(position), tuple(velocity),
                                 tuple(effort)))
    assert bits(wire.read_joint_state(data)) == bits(theirs)
    assert bits(wire.read_joint_state(data)) == bits(theirs)


@properties(200)
@given(st.sampled_from([WrenchStamped, AccelStamped]), valid_stamps, ros_text,
       st.lists(doubles, min_size=6, max_size=6))
def test_a_stamped_vector_rclpy_writes_is_read_as_rclpy_reads_it(msg_type, stamp, frame,
                                                                 values):
    msg = msg_type()
    msg.header.frame_id = frame
    conversions.set_stamp(msg.header.stamp, stamp)
    if msg_type is WrenchStamped:
        pair = (msg.wrench.force, msg.wrench.torque)
    else:
        pair = (msg.accel.linear, msg.accel.angular)
    (pair[0].x, pair[0].y, pair[0].z, pair[1].x, pair[1].y, pair[1].z) = values
    data = serialize_message(msg)
    back = deserialize_message(data, msg_type)
    pair = ((back.wrench.force, back.wrench.torque) if msg_type is WrenchStamped
            else (back.accel.linear, back.accel.angular))
    theirs = (conversions.stamp_to_ns(back.header.stamp),
              tuple(getattr(v, axis) for v in pair for axis in 'xyz'))
    assert bits(theirs) == bits((stamp, tuple(values)))
    assert bits(wire.read_stamped_6d(data)) == bits(theirs)
    assert bits(wire.read_stamped_last(data)) == bits((stamp, values[5]))
    if frame == '':
        assert bits(wire.read_stamped_6d(wire.stamped_6d(stamp, values))) == bits(theirs)


# -- the message path and the wire path agree --------------------------------------------------
@properties(300)
@given(any_sec, any_nanosec, ros_text, ros_names, arrays, arrays, arrays)
def test_a_joint_state_and_its_bytes_give_the_same_value_or_refusal(
        sec, nanosec, frame, joint_names, position, velocity, effort):
    msg = JointState(name=joint_names, position=position, velocity=velocity, effort=effort)
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    data = serialize_message(msg)
    for parse in (stamped_joint_sample, ESTIMATE):
        assert outcome(wire_parser(parse), data) == outcome(parse, msg)


@properties(200)
@given(any_sec, any_nanosec, st.sampled_from(['', 'base_link']), doubles)
def test_a_stamped_vector_and_its_bytes_give_the_same_value_or_refusal(
        sec, nanosec, frame, value):
    wrench, accel = WrenchStamped(), AccelStamped()
    for msg in (wrench, accel):
        msg.header.frame_id = frame
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    wrench.wrench.torque.z = accel.accel.angular.z = value
    for parse, msg in ((torque_from_msg, wrench), (acceleration_from_msg, accel)):
        assert bits(outcome(wire_parser(parse), serialize_message(msg))) == bits(
            outcome(parse, msg))


# -- valid messages, damaged -------------------------------------------------------------------
def _rclpy_joint_state(frame, joint_names, position, velocity, effort, stamp):
    msg = JointState(name=joint_names, position=position, velocity=velocity, effort=effort)
    msg.header.frame_id = frame
    conversions.set_stamp(msg.header.stamp, stamp)
    return serialize_message(msg)


def _rclpy_wrench(frame, stamp, value):
    msg = WrenchStamped()
    msg.header.frame_id = frame
    conversions.set_stamp(msg.header.stamp, stamp)
    msg.wrench.torque.z = value
    return serialize_message(msg)


small_arrays = st.lists(doubles, max_size=4)
valid_messages = st.one_of(
    st.builds(wire.joint_state, valid_stamps, st.sampled_from([('elbow', 'motor'),
                                                               ('inertia', 'sigma')]) | names,
              small_arrays, small_arrays, small_arrays),
    st.builds(_rclpy_joint_state, ros_text, ros_names, small_arrays, small_arrays, small_arrays,
              valid_stamps),
    st.builds(wire.stamped_z, valid_stamps, doubles),
    st.builds(_rclpy_wrench, ros_text, valid_stamps, doubles),
)
huge = st.one_of(st.sampled_from([0xFFFFFFFF, 0x80000000, 0x7FFFFFFF, 0x10000]),
                 st.integers(0, 2**32 - 1))


@st.composite
def damaged(draw):
    """Draw a valid message and the same damaged: cut short, bytes flipped, a word made huge."""
    original = draw(valid_messages)
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(['cut', 'flip', 'huge']))
        if kind == 'cut' and data:
            del data[draw(st.integers(0, len(data) - 1)):]
        elif kind == 'flip' and data:
            data[draw(st.integers(0, len(data) - 1))] ^= draw(st.integers(1, 255))
        elif kind == 'huge' and len(data) >= 8:  # a count, a length, a stamp: any aligned word
            word = 4 + 4 * draw(st.integers(0, (len(data) - 8) // 4))
            struct.pack_into('<I', data, word, draw(huge))
    return original, bytes(data)


@properties(600)
@given(damaged())
def test_a_damaged_message_is_read_or_refused(pair):
    original, data = pair
    feed_everything(original)  # its layout in the caches: the damage meets the fast paths
    feed_everything(data)


# -- the caches --------------------------------------------------------------------------------
@properties(25)
@given(st.lists(st.lists(st.text(max_size=6), max_size=3), min_size=70, max_size=120),
       st.integers(0, 2**16))
def test_distinct_name_sets_leave_every_cache_within_its_bound(name_lists, seed):
    """More distinct name sets in each example than any cache bound that names feed (32, 64)."""
    for i, rest in enumerate(name_lists):
        joint_names = (f'set{seed}.{i}', *rest)
        counts = ((seed + i) % 37, (seed * i) % 5, i % 3)
        data = wire.joint_state(i, joint_names, *([0.5] * n for n in counts))
        assert wire.read_joint_state(data)[1] == joint_names
        for parse in WIRE_PARSERS[:2]:
            try:
                parse(data)
            except MalformedMessage:
                pass
    for name, cache in wire.CACHES.items():
        assert len(cache) <= cache.capacity, name
        assert cache.held <= cache.bound, name
