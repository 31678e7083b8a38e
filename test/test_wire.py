# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The wire codec against rclpy's own serialiser, both ways.

And the wire parsers against the message parsers: same values, same refusals (no ROS graph needed).
"""

from __future__ import annotations

import math
import random
import re
import struct

from exosuit_control.ros import conversions, wire
from exosuit_control.ros.conversions import (
    acceleration_from_msg,
    acceleration_out,
    clock_out,
    fill_joint_state,
    joint_state_out,
    JointSample,
    MalformedMessage,
    named_values_out,
    named_values_parser,
    stamped_joint_sample,
    torque_from_data,
    torque_from_msg,
    torque_out,
    wire_parser,
)
from geometry_msgs.msg import AccelStamped, WrenchStamped
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

NAMES = [(), ('elbow',), ('elbow', 'motor'), ('inertia', 'damping', 'sigma', 'prediction_error'),
         ('a', 'bb', 'ccc', 'dddd', 'eeeee', 'ffffff', 'ggggggg'), ('ü', 'Δθ')]
FRAMES = ['', 'a', 'ab', 'abc', 'abcd', 'abcdefg', 'base_link']
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 4_000_000_000, 1_797_275_377_354_629_177]


def joint_states(seed: int = 1, count: int = 60) -> list[JointState]:
    rng = random.Random(seed)
    msgs = []
    for i in range(count):
        names = NAMES[i % len(NAMES)]
        n = len(names)
        msg = JointState(name=list(names),
                         position=[rng.uniform(-9, 9) for _ in range(rng.choice((0, n, n + 1)))],
                         velocity=[rng.uniform(-9, 9) for _ in range(rng.choice((0, n)))],
                         effort=[rng.uniform(-9, 9) for _ in range(rng.choice((0, 1, n)))])
        msg.header.frame_id = FRAMES[i % len(FRAMES)]
        conversions.set_stamp(msg.header.stamp, STAMPS[i % len(STAMPS)])
        msgs.append(msg)
    return msgs


def as_tuple(msg: JointState):
    return (conversions.stamp_to_ns(msg.header.stamp), tuple(msg.name), tuple(msg.position),
            tuple(msg.velocity), tuple(msg.effort))


# -- the codec against rclpy ------------------------------------------------------------------
@pytest.mark.parametrize('msg', joint_states(), ids=lambda m: f'{len(m.name)}names')
def test_reads_what_rclpy_writes_joint_state(msg):
    assert wire.read_joint_state(serialize_message(msg)) == as_tuple(msg)


def test_equal_sized_joint_states_with_other_array_lengths_are_read_right():
    """The cached layout of the arrays (by size) is checked against each message's counts."""
    layouts = [(2, 0, 2), (2, 2, 0), (0, 2, 2), (4, 0, 0), (0, 0, 4), (1, 1, 2)]
    msgs = []
    for k, counts in enumerate(layouts * 2):
        msg = JointState(name=['elbow', 'motor'])
        msg.position, msg.velocity, msg.effort = (
            [float(k * 10 + i + j) for j in range(c)] for i, c in enumerate(counts))
        msgs.append(msg)
    data = [serialize_message(m) for m in msgs]
    assert len({len(d) for d in data}) == 1  # the same size: one cache entry for them all
    for msg, raw in zip(msgs, data):
        assert wire.read_joint_state(raw) == as_tuple(msg)


@pytest.mark.parametrize('msg', joint_states(seed=2), ids=lambda m: f'{len(m.name)}names')
def test_rclpy_reads_what_we_write_joint_state(msg):
    stamp, names, position, velocity, effort = as_tuple(msg)
    data = wire.joint_state(stamp, names, position, velocity, effort)
    back = deserialize_message(data, JointState)
    assert as_tuple(back) == (stamp, names, position, velocity, effort)
    assert back.header.frame_id == ''
    assert wire.read_joint_state(data) == (stamp, names, position, velocity, effort)


@pytest.mark.parametrize('frame', FRAMES)
@pytest.mark.parametrize('msg_type', [WrenchStamped, AccelStamped])
def test_stamped_vectors_both_ways(msg_type, frame):
    msg = msg_type()
    msg.header.frame_id = frame
    conversions.set_stamp(msg.header.stamp, 1_234_567_890_123)
    pair = msg.wrench if msg_type is WrenchStamped else msg.accel
    if msg_type is WrenchStamped:
        first, second = pair.force, pair.torque
    else:
        first, second = pair.linear, pair.angular
    first.x, first.y, first.z, second.x, second.y, second.z = 1.5, -2.0, 3.25, 4.0, -5.5, 6.75
    data = serialize_message(msg)
    assert wire.read_stamped_6d(data) == (1_234_567_890_123, (1.5, -2.0, 3.25, 4.0, -5.5, 6.75))
    assert wire.read_stamped_last(data) == (1_234_567_890_123, 6.75)
    mine = wire.stamped_6d(1_234_567_890_123, (1.5, -2.0, 3.25, 4.0, -5.5, 6.75))
    back = deserialize_message(mine, msg_type)
    msg.header.frame_id = ''
    assert back == msg


@pytest.mark.parametrize('stamp', STAMPS)
def test_clock_and_single_values(stamp):
    assert conversions.stamp_to_ns(deserialize_message(wire.clock(stamp), Clock).clock) == stamp
    back = deserialize_message(wire.stamped_z(stamp, -0.125), WrenchStamped)
    assert conversions.stamp_to_ns(back.header.stamp) == stamp
    assert back.wrench.torque.z == -0.125 and back.wrench.force.x == 0.0


def _big_endian_joint_state(stamp, frame, names, arrays):
    """Write an independent, plain CDR_BE message (explicit offsets) for the byte-order path."""
    out = bytearray(b'\x00\x00\x00\x00')

    def align(n):
        out.extend(b'\x00' * (-(len(out) - 4) % n))

    def string(text):
        data = text.encode() + b'\x00'
        align(4)
        out.extend(struct.pack('>I', len(data)) + data)

    sec, nanosec = divmod(stamp, 1_000_000_000)
    out.extend(struct.pack('>iI', sec, nanosec))
    string(frame)
    align(4)
    out.extend(struct.pack('>I', len(names)))
    for name in names:
        string(name)
    for values in arrays:
        align(4)
        out.extend(struct.pack('>I', len(values)))
        if values:
            align(8)
            out.extend(struct.pack(f'>{len(values)}d', *values))
    return bytes(out)


def test_big_endian_cdr_is_read_too():
    data = _big_endian_joint_state(5_000_000_001, 'xyz', ('elbow', 'motor'),
                                   ((1.0, 2.0), (), (3.0,)))
    assert wire.read_joint_state(data) == (5_000_000_001, ('elbow', 'motor'), (1.0, 2.0), (),
                                           (3.0,))


@pytest.mark.parametrize('cut', [0, 3, 8, 15, 30, 60, 100])
def test_truncated_bytes_are_refused_not_misread(cut):
    data = serialize_message(JointState(name=['elbow', 'motor'], position=[1.0, 2.0],
                                        velocity=[3.0, 4.0], effort=[5.0, 6.0]))
    with pytest.raises(wire.WireFormatError):
        wire.read_joint_state(data[:cut])
    with pytest.raises(MalformedMessage):
        wire_parser(stamped_joint_sample)(data[:cut])
    wrench = serialize_message(WrenchStamped())
    if cut < len(wrench):
        with pytest.raises(MalformedMessage):
            wire_parser(torque_from_msg)(wrench[:cut])


def test_a_name_without_its_nul_is_refused_not_misread():
    data = bytearray(wire.joint_state(5, ('elbow', 'motor'), (1.0, 2.0)))
    wire.read_joint_state(bytes(data))  # its name section known: the change is seen anyway
    data[data.index(b'elbow\x00') + 5] = ord('x')
    with pytest.raises(wire.WireFormatError, match='does not end in NUL'):
        wire.read_joint_state(bytes(data))


def test_another_encoding_falls_back_to_rclpy():
    msg = WrenchStamped()
    conversions.fill_torque(msg, 42, 0.75)
    other = b'\x00\x07\x00\x00' + serialize_message(msg)[4:]  # not an id this module reads
    with pytest.raises(wire.UnsupportedEncoding):
        wire.read_stamped_last(other)
    assert wire_parser(torque_from_msg)(other) == torque_from_msg(
        deserialize_message(other, WrenchStamped))
    # Bytes rclpy cannot read either: refused as malformed, never a crash.
    with pytest.raises(MalformedMessage):
        wire_parser(torque_from_msg)(b'\x00\x07\x00\x00\x01')


# -- wire parsers and *_out against the message path -------------------------------------------
def _outcome(parse, arg):
    try:
        return parse(arg)
    except MalformedMessage as exc:
        return 'malformed', str(exc), exc.stamp_ns


def joint_state_cases():
    good = JointState(name=['motor', 'elbow'], position=[0.1, 0.2], velocity=[0.3, 0.4],
                      effort=[0.5, 0.6])
    cases = [good, *joint_states(seed=3, count=30)]
    for field, value in (('position', [0.1, math.nan]), ('velocity', [math.inf, 0.0]),
                         ('effort', [0.5])):
        bad = JointState(name=['elbow', 'motor'], position=[0.1, 0.2], velocity=[0.3, 0.4],
                         effort=[0.5, 0.6])
        setattr(bad, field, value)
        cases.append(bad)
    cases.append(JointState(name=['elbow'], position=[1.0], velocity=[1.0], effort=[1.0]))
    return cases


@pytest.mark.parametrize('msg', joint_state_cases())
def test_joint_sample_from_wire_equals_from_message(msg):
    assert _outcome(wire_parser(stamped_joint_sample), serialize_message(msg)) == _outcome(
        stamped_joint_sample, msg)


@pytest.mark.parametrize('value', [0.0, -3.5, 1e300, math.nan, math.inf])
def test_torque_and_acceleration_from_wire_equal_from_message(value):
    w, a = WrenchStamped(), AccelStamped()
    conversions.fill_torque(w, 7, value)
    conversions.fill_acceleration(a, 7, value)
    assert _outcome(wire_parser(torque_from_msg), serialize_message(w)) == _outcome(
        torque_from_msg, w)
    assert _outcome(wire_parser(acceleration_from_msg), serialize_message(a)) == _outcome(
        acceleration_from_msg, a)
    assert _outcome(torque_from_data, serialize_message(w)) == _outcome(torque_from_data, w)


@pytest.mark.parametrize('msg', joint_states(seed=4, count=20) + [
    JointState(name=['sigma', 'inertia'], position=[1.0, math.nan])])
def test_named_values_from_wire_equal_from_message(msg):
    parse = named_values_parser(('inertia', 'sigma'))
    assert _outcome(wire_parser(parse), serialize_message(msg)) == _outcome(parse, msg)


def test_what_the_nodes_publish_is_the_message_they_used_to_fill():
    sample = JointSample(3_000_000, 0.5, -0.25, 1.0, 12.0, -6.0, 0.05)
    assert deserialize_message(joint_state_out(JointState(), sample),
                               JointState) == fill_joint_state(JointState(), sample)
    assert deserialize_message(torque_out(WrenchStamped(), 9, 1.25),
                               WrenchStamped) == conversions.fill_torque(WrenchStamped(), 9, 1.25)
    assert deserialize_message(acceleration_out(AccelStamped(), 9, -2.0), AccelStamped) == (
        conversions.fill_acceleration(AccelStamped(), 9, -2.0))
    names, position, velocity = ('basal', 'total'), [1.0, 2.0], [3.0, 4.0]
    assert deserialize_message(named_values_out(JointState(), 11, names, position, velocity),
                               JointState) == conversions.fill_named_values(
        JointState(), 11, names, position, velocity)
    assert deserialize_message(clock_out(Clock(), 13), Clock).clock.nanosec == 13


def test_the_switch_turns_the_wire_path_off(monkeypatch):
    monkeypatch.setattr(conversions, 'USE_WIRE', False)
    assert wire_parser(stamped_joint_sample) is None
    msg = WrenchStamped()
    assert torque_out(msg, 5, 2.0) is msg and msg.wrench.torque.z == 2.0


# -- stamps the graph cannot use: refused on both paths ----------------------------------------
BAD_STAMPS = [(0, 1_000_000_000), (7, 0xFFFFFFFF), (-1, 0), (-1, 999_999_999),
              (-2**31, 0xFFFFFFFF)]
EDGE_STAMPS = [(0, 0), (0, 999_999_999), (2**31 - 1, 999_999_999)]
PLANT_NAMES = ('elbow', 'motor')
ELBOW_VALUE = named_values_parser(('elbow',))


def _stamped_messages(sec, nanosec, frame):
    """Return a JointState (the plant's names), WrenchStamped and AccelStamped of this stamp."""
    msgs = (JointState(name=list(PLANT_NAMES), position=[0.1, 0.2], velocity=[0.3, 0.4],
                       effort=[0.5, 0.6]), WrenchStamped(), AccelStamped())
    for msg in msgs:
        msg.header.frame_id = frame
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msgs


def _patch_stamp(data, sec, nanosec):
    out = bytearray(data)
    struct.pack_into('<iI', out, 4, sec, nanosec)
    return bytes(out)


@pytest.mark.parametrize('frame', ['', 'base_link'])  # '': the wire's fast paths
@pytest.mark.parametrize(('sec', 'nanosec'), BAD_STAMPS)
def test_a_stamp_out_of_range_is_refused_alike_on_both_paths(sec, nanosec, frame):
    reason = wire.stamp_problem(sec, nanosec)
    field, value = ('sec', sec) if sec < 0 else ('nanosec', nanosec)
    assert f'stamp {field} {value} ' in reason
    joint, wrench, accel = _stamped_messages(sec, nanosec, frame)
    for parse, msg in ((stamped_joint_sample, joint), (ELBOW_VALUE, joint),
                       (torque_from_msg, wrench), (acceleration_from_msg, accel)):
        data = serialize_message(msg)
        # No stamp to answer with: the sample is dropped, not answered at a made-up time.
        assert _outcome(parse, msg) == ('malformed', reason, None)
        assert _outcome(wire_parser(parse), data) == ('malformed', reason, None)
        assert wire.cdr_stamp(data) is None
    for read, msg in ((wire.read_joint_state, joint), (wire.read_stamped_6d, wrench),
                      (wire.read_stamped_last, wrench), (wire.read_stamped_last, accel)):
        with pytest.raises(wire.WireFormatError) as refused:
            read(serialize_message(msg))
        assert str(refused.value) == reason


@pytest.mark.parametrize(('sec', 'nanosec'), BAD_STAMPS)
def test_the_fast_paths_check_the_stamp_too(sec, nanosec):
    """A message in exactly the bytes the graph writes, its name section already known."""
    good = wire.joint_state(5, PLANT_NAMES, (0.1, 0.2), (0.3, 0.4), (0.5, 0.6))
    assert wire.read_joint_state(good)[0] == 5
    assert any(good.startswith(known[0], 12) for known in wire._KNOWN_SECTIONS)
    bad = _patch_stamp(good, sec, nanosec)
    reason = wire.stamp_problem(sec, nanosec)
    with pytest.raises(wire.WireFormatError, match=re.escape(reason)):
        wire.read_joint_state(bad)
    assert _outcome(wire_parser(stamped_joint_sample), bad) == ('malformed', reason, None)
    bad = _patch_stamp(wire.stamped_z(5, 1.0), sec, nanosec)
    with pytest.raises(wire.WireFormatError):
        wire.read_stamped_last(bad)
    assert _outcome(wire_parser(torque_from_msg), bad) == ('malformed', reason, None)
    assert wire.cdr_stamp(bad) is None


@pytest.mark.parametrize('frame', ['', 'base_link'])
@pytest.mark.parametrize(('sec', 'nanosec'), EDGE_STAMPS)
def test_stamps_at_the_edges_of_the_range_are_read_alike(sec, nanosec, frame):
    stamp = sec * 1_000_000_000 + nanosec
    joint, wrench, accel = _stamped_messages(sec, nanosec, frame)
    assert wire.stamp_problem(sec, nanosec) is None
    for parse, msg in ((stamped_joint_sample, joint), (ELBOW_VALUE, joint),
                       (torque_from_msg, wrench), (acceleration_from_msg, accel)):
        data = serialize_message(msg)
        assert _outcome(wire_parser(parse), data) == _outcome(parse, msg)
        assert _outcome(parse, msg)[0] == stamp
        assert wire.cdr_stamp(data) == stamp
    written = wire.joint_state(stamp, PLANT_NAMES, (0.1, 0.2))
    assert wire.read_joint_state(written)[0] == wire.read_joint_state(written)[0] == stamp


# -- bounded caches ----------------------------------------------------------------------------
def test_a_bounded_cache_keeps_what_is_used_and_drops_the_rest():
    cache = wire.BoundedCache(4)
    cache.put('used', 0)
    for i in range(1000):
        cache.put(i, i)
        assert cache.held <= cache.bound == 8 and len(cache) <= 4
        # Looked up once per insertion of another: never dropped (at worst recalled).
        assert (cache.get('used') if 'used' in cache else cache.recall('used')) == 0
    assert 990 not in cache and cache.recall(990) is None  # gone after 2 * capacity others
    scan = wire.BoundedScan(4)
    scan.add('used')
    for i in range(1000):
        scan.add(i)
        assert scan.held <= scan.bound == 8 and len(scan) <= 4
        if 'used' not in scan:
            assert 'used' in scan.older()
            scan.add('used')
    assert 990 not in scan and 990 not in scan.older()


def _caches_within_bounds():
    for name, cache in wire.CACHES.items():
        assert len(cache) <= cache.capacity, name
        assert cache.held <= cache.bound, name


def test_20000_distinct_name_sets_leave_every_cache_within_its_bound():
    """
    Check that 20 000 distinct name sets leave every cache within its bound.

    A remote party sending a new name set per message (it used to cost a node ~75 MB, kept for
    ever): every cache stays within its bound, and so does the memory the reads keep.
    """
    import gc
    import tracemalloc
    flood = []
    for i in range(20_000):
        names = (f'flood{i}', 'elbow', 'motor')
        n = i % 40  # array lengths varied too: new structs and tails
        if i % 3:  # in the bytes the wire writes (known sections)...
            flood.append(wire.joint_state(i, names, [0.5] * n, [0.25] * (n % 7), [1.0] * (n % 3)))
        else:  # ...and in a form it does not
            flood.append(_big_endian_joint_state(i, 'f', names, ([0.5] * n, (), ())))
    _caches_within_bounds()  # the writes feed the writer's caches
    parsers = (wire_parser(stamped_joint_sample), wire_parser(ELBOW_VALUE))
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for i, data in enumerate(flood):
            assert wire.read_joint_state(data)[1][0] == f'flood{i}'
            try:
                parsers[i % 2](data)
            except MalformedMessage:  # arrays shorter than the names
                pass
        gc.collect()
        kept = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    _caches_within_bounds()
    assert kept < 500_000, f'reading 20 000 name sets kept {kept} bytes'


def test_the_graphs_own_layouts_stay_cache_hits_through_a_flood(monkeypatch):
    """
    Check that the graph's own layouts stay cache hits through a flood.

    One plant sample per 8 flood messages (the plant at 500 Hz against a 4 kHz flood, all in one
    process that also writes the plant's samples): never decoded or built again.

    (The flood's arrays are never as long in all as the plant's: a tail of the same length but
    other counts shares its cache key and takes it over, costing the plant a rebuild per such
    message; bounded, as any message's cost, but not what this test is about.)
    """
    def plant_sample(k):
        return wire.joint_state(k, PLANT_NAMES, (0.1, k), (0.3, 0.4), (0.5, 0.6))

    plant = plant_sample(0)
    wire.read_joint_state(plant)  # the plant's layouts are in the caches from here on
    section, plant_offset = wire._name_section(PLANT_NAMES)
    plant_tail = ('<', plant_offset % 8, len(plant) - plant_offset)
    misses = []
    decode = wire._names

    def spy_names(buf, order, offset):
        if buf.startswith(section, 12):
            misses.append('names decoded')
        return decode(buf, order, offset)

    def spy_put(what, cache, is_plants):
        put = cache.put

        def spy(key, value):
            if is_plants(key):
                misses.append(what)
            return put(key, value)
        monkeypatch.setattr(cache, 'put', spy)

    monkeypatch.setattr(wire, '_names', spy_names)
    spy_put('tail built', wire._TAILS, lambda key: key == plant_tail)
    spy_put('layout built', wire._LAYOUTS, lambda key: key[0] == PLANT_NAMES)
    spy_put('name section built', wire._NAME_SECTIONS, lambda key: key == PLANT_NAMES)
    floods = 0
    for i in range(4000):
        flood = wire.joint_state(i, (f'flood{i}',), [0.0] * (i % 100))
        offset = wire._name_section((f'flood{i}',))[1]
        if ('<', offset % 8, len(flood) - offset) == plant_tail:
            continue
        wire.read_joint_state(flood)
        floods += 1
        if floods % 8 == 0:
            sample = plant_sample(i)
            assert wire.read_joint_state(sample) == (i, PLANT_NAMES, (0.1, i), (0.3, 0.4),
                                                     (0.5, 0.6))
    assert misses == []
    assert floods > 3900
    _caches_within_bounds()
