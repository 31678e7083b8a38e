# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The graph's message types in their wire format, read and written without message objects.

ROS 2's DDS middlewares (rmw_fastrtps here) send a message as its CDR serialisation (OMG XCDR
version 1, plain, host byte order) behind a 4-byte encapsulation header. rclpy hands a raw
subscription those bytes and publishes bytes as they are; what it costs otherwise is turning
them into Python message objects and back (a new ``JointState``, ``Header`` and ``Time`` per
message taken, attribute by attribute), which is most of the per-message time of a Python
node. This module reads and writes the few layouts the graph uses straight from and into bytes
with ``struct``; ``test_wire.py`` checks it both ways against rclpy's own serialiser.

CDR rules used here: primitives are aligned to their size relative to the start of the payload
(after the encapsulation header); a string is a uint32 length counting its terminating NUL,
then the bytes and the NUL; a sequence is a uint32 count, then its elements (aligned to their
size only if there is at least one). Fixed-size structs are flat runs of their fields.

Layouts: ``std_msgs/Header`` = int32 sec, uint32 nanosec, string frame_id;
``WrenchStamped``/``AccelStamped`` = Header, 6 doubles (force/linear x y z, torque/angular
x y z); ``JointState`` = Header, string[] name, double[] position, velocity, effort;
``rosgraph_msgs/Clock`` = int32 sec, uint32 nanosec.

Only the encapsulations ``CDR_LE`` and ``CDR_BE`` are read; anything else (e.g. XCDR2 from
another middleware) raises ``UnsupportedEncoding``, and the caller falls back to rclpy's
deserialiser. Written messages are ``CDR_LE`` with an empty ``frame_id``.

Every reader raises ``WireFormatError`` (and nothing else) for bytes it cannot use, also for a
stamp the graph cannot use: a negative ``sec`` (sim time starts at 0, so no stamp of the graph
is negative) or a ``nanosec`` of 10⁹ or more (the wire holds any uint32: 0xFFFFFFFF would shift
the stamp by ~4 s). ``stamp_problem`` says why, in the words the message path uses too.

Bounded caches. The codec caches what it built for a layout seen before (structs, name
sections, array layouts), and what arrives on a subscription is chosen by whoever publishes on
the domain, so every cache is a ``BoundedCache`` (``BoundedScan`` for the name sections looked
for by scanning): two generations of at most ``capacity`` entries each (the capacities are
beside each cache, listed in ``CACHES``), and nothing larger than ``MAX_CACHED_SECTION`` bytes
of names is cached at all. So all the caches together hold about 1 MB at most whatever arrives
(measured with the costliest names: 125 one-character CJK names per set), where one cache used
to keep every name set it was sent (20 000 distinct ones cost a node ~75 MB, never freed). An
entry that is looked up at least once every ``capacity`` insertions of others is never dropped,
so the few layouts a process reads and writes all the time (a handful of name sets at hundreds
of Hz) stay cache hits through a flood of others, which costs only its own misses. Nothing
depends on a cache for being right: a dropped entry is built again.
"""

from __future__ import annotations

from collections.abc import Sequence
import struct
from typing import Any, TypeVar

NS_PER_S = 1_000_000_000
CDR_LE = b'\x00\x01\x00\x00'
_BYTE_ORDER = {b'\x00\x01': '<', b'\x00\x00': '>'}  # encapsulation id → struct prefix
_PAYLOAD = 4  # CDR alignment counts from here (after the encapsulation header)


class WireFormatError(ValueError):
    """Bytes that are not a valid message of the expected type."""


class UnsupportedEncoding(WireFormatError):
    """An encapsulation this module does not read (use rclpy's deserialiser)."""


_Key = TypeVar('_Key')
_Value = TypeVar('_Value')


class BoundedCache(dict[_Key, _Value]):
    """
    A cache of at most ``2 * capacity`` entries that keeps the entries in use.

    Two generations: this dict, the recent one (read with the dict's own ``get``), and
    the one before it. When the recent one is full, it becomes the older one and the one before
    it is dropped; ``recall`` moves an entry still in the older one back into the recent one.
    So an entry looked up at least once every ``capacity`` insertions of others survives any
    number of them (a lookup that misses the recent generation costs one ``recall``, not a
    rebuild), and any other entry is gone after at most ``2 * capacity`` insertions.
    """

    def __init__(self, capacity: int) -> None:
        super().__init__()
        self.capacity = capacity
        self._older: dict[_Key, _Value] = {}

    @property
    def held(self) -> int:
        """Entries held in both generations (at most ``bound``)."""
        return len(self) + len(self._older)

    @property
    def bound(self) -> int:
        return 2 * self.capacity

    def recall(self, key: _Key) -> _Value | None:
        """Return the entry for ``key`` if the older generation has it (then recent again)."""
        value = self._older.pop(key, None)
        if value is not None:
            self._store(key, value)
        return value

    def put(self, key: _Key, value: _Value) -> _Value:
        """Cache ``value`` for ``key`` in the recent generation (starting a new one if full)."""
        return self._store(key, value)

    def _store(self, key: _Key, value: _Value) -> _Value:
        if len(self) >= self.capacity and key not in self:
            self._older = dict(self)
            self.clear()
        self[key] = value
        return value


_Item = TypeVar('_Item')


class BoundedScan(list[_Item]):
    """
    ``BoundedCache`` for entries found by scanning rather than by key.

    This list (iterated at a plain list's speed) is the recent generation, ``older`` the one before
    it, with the same bound (``2 * capacity``) and the same promise to the entries in use.
    """

    def __init__(self, capacity: int) -> None:
        super().__init__()
        self.capacity = capacity
        self._older: list[_Item] = []

    @property
    def held(self) -> int:
        """Entries held in both generations (at most ``bound``)."""
        return len(self) + len(self._older)

    @property
    def bound(self) -> int:
        return 2 * self.capacity

    def older(self) -> Sequence[_Item]:
        """Return the older generation (to scan when the recent one has nothing; then ``add``)."""
        return self._older

    def add(self, item: _Item) -> _Item:
        """Put ``item`` in the recent generation (from the older one if it is there)."""
        if item in self:
            return item
        if item in self._older:
            self._older.remove(item)
        if len(self) >= self.capacity:
            self._older = list(self)
            self.clear()
        self.append(item)
        return item


MAX_CACHED_SECTION = 1024
"""Bytes of name section (frame_id tail and names, ``_name_section``) beyond which names are not
cached: the graph's longest is under 100 bytes; this bounds each entry of the caches below."""

_LE_HEADER = struct.Struct('<iII')  # sec, nanosec, len(frame_id) + 1
_LE_STAMPED_6D = struct.Struct('<iII4x6d')  # empty frame_id: NUL + 3 pad, then 6 doubles
_LE_CLOCK = struct.Struct('<iI')
_STRUCTS: BoundedCache[str, struct.Struct] = BoundedCache(64)
"""Structs by format, some made of counts that a message announces; this module's fixed
formats are a dozen."""


def _struct(fmt: str) -> struct.Struct:
    s = _STRUCTS.get(fmt)
    if s is None:
        s = _STRUCTS.recall(fmt)
    if s is None:
        s = _STRUCTS.put(fmt, struct.Struct(fmt))
    return s


def stamp_problem(sec: int, nanosec: int) -> str | None:
    """
    Why ``(sec, nanosec)`` is not a stamp the graph can use, or None if it is one.

    ``sec`` must be ≥ 0 (sim time starts at 0: no stamp of the graph is before it) and
    ``nanosec`` within [0, 10⁹) (the wire holds any uint32, and 0xFFFFFFFF would move the stamp
    ~4 s on). The message path (``conversions``) gives the same reasons.
    """
    if sec < 0:
        return f'stamp sec {sec} is negative (sim time starts at 0)'
    if not 0 <= nanosec < NS_PER_S:
        return f'stamp nanosec {nanosec} is not within [0, {NS_PER_S})'
    return None


def _stamp_ns(sec: int, nanosec: int) -> int:
    """Return the stamp in ns; raise ``WireFormatError`` if ``stamp_problem`` finds one."""
    if sec < 0 or nanosec >= NS_PER_S:
        raise WireFormatError(stamp_problem(sec, nanosec))
    return sec * NS_PER_S + nanosec


def _split_stamp(stamp_ns: int) -> tuple[int, int]:
    sec, nanosec = divmod(stamp_ns, NS_PER_S)
    return sec, nanosec


def cdr_stamp(data: bytes) -> int | None:
    """
    Return the time a CDR message starts with (a ``std_msgs/Header``'s stamp, a ``Clock``'s clock).

    Reads the two words after the 4-byte encapsulation header (``int32 sec``, ``uint32
    nanosec``, in the byte order the header names) without deserialising the rest; None if the
    message is too short or the stamp is not one the graph uses (``stamp_problem``: sec < 0 or
    nanosec ≥ 10⁹). Only meaningful for types that start with such a time.
    """
    if len(data) < 12:
        return None
    sec, nanosec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    if sec < 0 or nanosec >= NS_PER_S:
        return None
    return int(sec) * NS_PER_S + int(nanosec)


# -- reading ------------------------------------------------------------------------------------
def _order(buf: bytes) -> str:
    order = _BYTE_ORDER.get(buf[:2])
    if order is None:
        raise UnsupportedEncoding(f'encapsulation {buf[:4].hex()} is not plain CDR')
    return order


def _header(buf: bytes, order: str) -> tuple[int, int]:
    """(stamp ns, offset after the header); the stamp checked (``stamp_problem``)."""
    try:
        sec, nanosec, length = _struct(order + 'iII').unpack_from(buf, _PAYLOAD)
    except struct.error:
        raise WireFormatError(f'{len(buf)} bytes cannot hold a header') from None
    end = _PAYLOAD + 12 + length
    if length == 0 or end > len(buf):
        raise WireFormatError(f'frame_id of {length} bytes overruns a {len(buf)}-byte message')
    return _stamp_ns(sec, nanosec), end


def _align(offset: int, size: int) -> int:
    return offset + (-(offset - _PAYLOAD) % size)


def read_stamped_6d(buf: bytes) -> tuple[int, tuple[float, ...]]:
    """(stamp ns, the six doubles) of a WrenchStamped or AccelStamped."""
    order = _order(buf)
    stamp, offset = _header(buf, order)
    try:
        values = _struct(order + '6d').unpack_from(buf, _align(offset, 8))
    except struct.error:
        raise WireFormatError(f'{len(buf)} bytes are too short for a stamped 6-vector') from None
    return stamp, values


def read_stamped_last(buf: bytes) -> tuple[int, float]:
    """(stamp ns, torque.z or angular.z): the last double of a WrenchStamped/AccelStamped."""
    if buf[:4] == CDR_LE and len(buf) >= 68 and buf[12:16] == b'\x01\x00\x00\x00':
        # The usual case, empty frame_id: one unpack.
        v = _LE_STAMPED_6D.unpack_from(buf, _PAYLOAD)
        if v[0] < 0 or v[1] >= NS_PER_S:
            raise WireFormatError(stamp_problem(v[0], v[1]))
        return v[0] * NS_PER_S + v[1], v[8]
    stamp, values = read_stamped_6d(buf)
    return stamp, values[5]


_KNOWN_SECTIONS: BoundedScan[tuple[bytes, tuple[str, ...], int]] = BoundedScan(16)
"""Name sections in exactly the bytes ``joint_state`` writes (``_name_section``), seen before,
with their names and the offset after them: a message that starts with one of them has those
names, no decoding needed. Scanned in order (the recent generation, then the older one), so
small: a process reads a handful of name sets (the whole graph in one process, fewer than 8)."""


def _names(buf: bytes, order: str, offset: int) -> tuple[tuple[str, ...], int]:
    """Read the name sequence at ``offset``; return it and the offset after it."""
    size = len(buf)
    uint32 = _struct(order + 'I')
    offset = _align(offset, 4)
    (count,) = uint32.unpack_from(buf, offset)
    offset += 4
    if count > size:
        raise WireFormatError(f'{count} names cannot fit in {size} bytes')
    names = []
    for _ in range(count):
        offset = _align(offset, 4)
        (length,) = uint32.unpack_from(buf, offset)
        start = offset + 4
        offset = start + length
        if length == 0 or offset > size:
            raise WireFormatError('a name overruns the message')
        if buf[offset - 1]:
            # Not CDR; rclpy would keep that byte as part of the name, not drop it.
            raise WireFormatError('a name does not end in NUL')
        names.append(buf[start:offset - 1].decode())
    return tuple(names), offset


JointStateFields = tuple[int, tuple[str, ...], tuple[float, ...], tuple[float, ...],
                         tuple[float, ...]]
"""A sensor_msgs/JointState read from the wire: (stamp ns, name, position, velocity, effort)."""


def read_joint_state(buf: bytes) -> JointStateFields:
    """(stamp ns, name, position, velocity, effort) of a sensor_msgs/JointState."""
    size = len(buf)
    known = None
    for candidate in _KNOWN_SECTIONS:
        if buf.startswith(candidate[0], 12):
            known = candidate
            break
    else:
        # Not a recent one: an older one is brought back rather than decoded again.
        for candidate in _KNOWN_SECTIONS.older():
            if buf.startswith(candidate[0], 12):
                known = _KNOWN_SECTIONS.add(candidate)
                break
    if known is not None and buf[:4] == CDR_LE:
        order = '<'
        _, names, offset = known
        sec, nanosec = _LE_CLOCK.unpack_from(buf, _PAYLOAD)
        if sec < 0 or nanosec >= NS_PER_S:
            raise WireFormatError(stamp_problem(sec, nanosec))
        stamp = sec * NS_PER_S + nanosec
    else:
        order = _order(buf)
        stamp, offset = _header(buf, order)
        try:
            names, offset = _names(buf, order, offset)
        except struct.error:
            raise WireFormatError(f'{size} bytes are too short for the names they '
                                  'announce') from None
        except UnicodeDecodeError:
            raise WireFormatError('a name is not UTF-8') from None
        if order == '<' and offset - 12 <= MAX_CACHED_SECTION:
            canonical, end = _name_section(names)
            if end == offset and buf.startswith(canonical, 12):
                _KNOWN_SECTIONS.add((canonical, names, end))
    position, velocity, effort = _arrays(buf, order, offset)
    return stamp, names, position, velocity, effort


_TAILS: BoundedCache[tuple[str, int, int], tuple[struct.Struct, int, int, int]] = (
    BoundedCache(64))
"""The three double arrays after a JointState's names, by (byte order, offset mod 8, bytes
left): one ``struct`` that reads them all, and the counts it was made for (a few per topic)."""
_tail = _TAILS.get  # bound once: looking a method up on a dict subclass costs ~20 ns a call


def _arrays(buf: bytes, order: str, offset: int) -> tuple[tuple[float, ...], ...]:
    """position, velocity, effort: the three double sequences starting at ``offset``."""
    size = len(buf)
    key = (order, offset % 8, size - offset)
    tail = _tail(key)
    if tail is None:
        tail = _TAILS.recall(key)
    if tail is not None:
        layout, c0, c1, c2 = tail
        v = layout.unpack_from(buf, offset)
        # The layout follows from the counts: if the counts are where it expects them and are
        # the ones it was made for, every value is where it expects it too.
        if v[0] == c0 and v[1 + c0] == c1 and v[2 + c0 + c1] == c2:
            return v[1:1 + c0], v[2 + c0:2 + c0 + c1], v[3 + c0 + c1:]
    uint32 = _struct(order + 'I')
    fmt, counts = [order], []
    try:
        arrays = []
        for _ in range(3):
            aligned = _align(offset, 4)
            fmt.append(f'{aligned - offset}xI')
            offset = aligned
            (count,) = uint32.unpack_from(buf, offset)
            offset += 4
            counts.append(count)
            if count:
                aligned = _align(offset, 8)
                fmt.append(f'{aligned - offset}x{count}d')
                offset = aligned
                if offset + 8 * count > size:
                    raise WireFormatError(f'{count} doubles overrun the message')
                arrays.append(_struct(f'{order}{count}d').unpack_from(buf, offset))
                offset += 8 * count
            else:
                arrays.append(())
    except struct.error:
        raise WireFormatError(f'{size} bytes are too short for the JointState they '
                              'announce') from None
    _TAILS.put(key, (struct.Struct(''.join(fmt)), counts[0], counts[1], counts[2]))
    return arrays[0], arrays[1], arrays[2]


# -- writing ------------------------------------------------------------------------------------
def stamped_6d(stamp_ns: int, values: Sequence[float]) -> bytes:
    """Encode a WrenchStamped/AccelStamped: force/linear x y z, torque/angular x y z."""
    sec, nanosec = _split_stamp(stamp_ns)
    return CDR_LE + _LE_STAMPED_6D.pack(sec, nanosec, 1, *values)


def stamped_z(stamp_ns: int, value: float) -> bytes:
    """Encode a WrenchStamped with only torque.z (an AccelStamped with only angular.z) set."""
    sec, nanosec = _split_stamp(stamp_ns)
    return CDR_LE + _LE_STAMPED_6D.pack(sec, nanosec, 1, 0.0, 0.0, 0.0, 0.0, 0.0, value)


def clock(stamp_ns: int) -> bytes:
    """Encode a rosgraph_msgs/Clock."""
    sec, nanosec = _split_stamp(stamp_ns)
    return CDR_LE + _LE_CLOCK.pack(sec, nanosec)


_NAME_SECTIONS: BoundedCache[tuple[str, ...], tuple[bytes, int]] = BoundedCache(32)
"""Name sections by names: the sets a process writes and the canonical ones it reads."""


def _name_section(names: tuple[str, ...]) -> tuple[bytes, int]:
    """
    Return the empty-frame_id header's tail and the name sequence, and the offset after them.

    The same for every message with these names, so built once (if at most ``MAX_CACHED_SECTION``
    bytes).
    """
    cached = _NAME_SECTIONS.get(names)
    if cached is None:
        cached = _NAME_SECTIONS.recall(names)
    if cached is None:
        parts = [b'\x01\x00\x00\x00\x00\x00\x00\x00']  # frame_id: length 1, NUL, pad
        offset = _PAYLOAD + 16
        parts.append(struct.pack('<I', len(names)))
        offset += 4
        for name in names:
            pad = -(offset - _PAYLOAD) % 4
            data = name.encode() + b'\x00'
            parts.append(b'\x00' * pad + struct.pack('<I', len(data)) + data)
            offset += pad + 4 + len(data)
        cached = (b''.join(parts), offset)
        if len(cached[0]) <= MAX_CACHED_SECTION:
            _NAME_SECTIONS.put(names, cached)
    return cached


_LAYOUTS: BoundedCache[tuple[tuple[str, ...], int, int, int], tuple[struct.Struct, bytes]] = (
    BoundedCache(32))
"""Writers' layouts by names and array lengths (a process writes a handful)."""
_cached_layout = _LAYOUTS.get  # bound once, as ``_tail``


def _layout(names: tuple[str, ...], counts: tuple[int, int, int]) -> tuple[struct.Struct, bytes]:
    """
    Return the struct that packs a JointState with these names and array lengths in one call.

    Its fields: encapsulation, sec, nanosec, the constant name section (as a byte string), the
    arrays.
    """
    key = (names, *counts)
    cached = _cached_layout(key)
    if cached is None:
        cached = _LAYOUTS.recall(key)
    if cached is None:
        section, offset = _name_section(names)
        fmt = [f'<4siI{len(section)}s']
        for count in counts:
            pad = -(offset - _PAYLOAD) % 4
            fmt.append(f'{pad}xI')
            offset += pad + 4
            if count:
                pad = -(offset - _PAYLOAD) % 8
                fmt.append(f'{pad}x{count}d')
                offset += pad + 8 * count
        cached = (struct.Struct(''.join(fmt)), section)
        if len(section) <= MAX_CACHED_SECTION:
            _LAYOUTS.put(key, cached)
    return cached


CACHES: dict[str, BoundedCache[Any, Any] | BoundedScan[Any]] = {
    '_STRUCTS': _STRUCTS, '_KNOWN_SECTIONS': _KNOWN_SECTIONS, '_TAILS': _TAILS,
    '_NAME_SECTIONS': _NAME_SECTIONS, '_LAYOUTS': _LAYOUTS}
"""Every cache of this module, by name: each holds at most its ``bound`` entries."""


def joint_state(stamp_ns: int, names: tuple[str, ...], position: Sequence[float],
                velocity: Sequence[float] = (), effort: Sequence[float] = ()) -> bytes:
    """Encode a sensor_msgs/JointState (empty frame_id)."""
    n_pos, n_vel, n_eff = len(position), len(velocity), len(effort)
    packer, section = _layout(names, (n_pos, n_vel, n_eff))
    sec, nanosec = divmod(stamp_ns, NS_PER_S)
    return packer.pack(CDR_LE, sec, nanosec, section, n_pos, *position, n_vel, *velocity,
                       n_eff, *effort)
