# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
rosbag2 bags (Jazzy, metadata version 9) written with ``rosbags``' Writer; no ROS needed.

* ``BagWriter`` writes wire bytes as they came (nothing is re-serialised) to ``mcap`` (default)
  or ``sqlite3`` storage, and ``flush()`` makes everything written so far durable: an MCAP chunk
  is closed and handed to the OS, an sqlite3 transaction committed. rosbags keeps the bag and
  writes ``metadata.yaml``; the storage files are written through its storage plugin table by
  the ``mcap`` library's ``Writer`` and by ``sqlite3``, whose flush and commit are public. A
  writer that is killed hard therefore leaves its messages up to the last flush on disk,
  without ``metadata.yaml`` or, for MCAP, without the file's summary and footer.
* ``read_bag`` reads a closed bag with ``rosbags`` and an unfinished one (no ``metadata.yaml``)
  from its complete MCAP records (the ``mcap`` library's stream reader, up to the cut) or its
  committed sqlite3 rows; ``Bag.complete`` tells which. ``recover`` writes an unfinished bag's
  messages into a new, closed bag.
* ``decode`` deserialises with the ``rosbags`` Jazzy typestore, ``message_stamp`` reads the
  header stamp (or ``rosgraph_msgs/Clock``'s time).

rclpy's own serializer can append padding that rosbags' CDR reader rejects; wire bytes (raw
subscriptions) are what rmw sent and read back fine, which is why the recorder stores those.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
import os
from pathlib import Path
import re
import sqlite3
import struct
from typing import Any, BinaryIO, cast, Final, Literal, TYPE_CHECKING

from exosuit_control.data.storages import STORAGES
from mcap.exceptions import EndOfFile
from mcap.records import Channel, McapRecord, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinitionFormat,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionMode, Reader, StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import get_typestore, Stores
import yaml

if TYPE_CHECKING:
    from rosbags.rosbag2.writer import StorageWriter

BAG_VERSION: Final[Literal[9]] = 9
"""rosbag2 metadata version that Jazzy writes."""
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
INFINITE = QosTime(9223372036, 854775807)
"""RMW_DURATION_INFINITE as rosbag2 writes it."""
_MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclass(frozen=True)
class Topic:
    name: str
    msgtype: str
    """``package/msg/Type``."""
    qos: tuple[Qos, ...] = ()
    """QoS offered by the publishers the recorder saw (what a player should offer again)."""


@dataclass(frozen=True)
class BagMessage:
    topic: str
    timestamp: int
    """Receive time in the recording graph's time (sim time in lockstep), ns."""
    data: bytes
    """The message's CDR wire bytes."""


@dataclass
class Bag:
    path: Path
    storage: str
    topics: dict[str, Topic]
    messages: list[BagMessage]
    """In the order they were written (= received)."""
    custom_data: dict[str, str] = field(default_factory=dict)
    complete: bool = True
    """False: the writer never closed the bag; these are the messages up to its last flush."""

    def on(self, topic: str) -> list[BagMessage]:
        return [m for m in self.messages if m.topic == topic]

    def counts(self) -> dict[str, int]:
        counts = dict.fromkeys(self.topics, 0)
        for m in self.messages:
            counts[m.topic] += 1
        return counts


def qos_profile(reliable: bool, transient_local: bool, depth: int = 0,
                keep_all: bool = False) -> Qos:
    """Make a rosbags ``Qos`` of the policies that matter here; the rest as rosbag2 writes it."""
    return Qos(
        history=QosHistory.KEEP_ALL if keep_all else (
            QosHistory.KEEP_LAST if depth else QosHistory.UNKNOWN),
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=(QosDurability.TRANSIENT_LOCAL if transient_local
                    else QosDurability.VOLATILE),
        deadline=INFINITE, lifespan=INFINITE, liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=INFINITE, avoid_ros_namespace_conventions=False)


# -- writing ------------------------------------------------------------------------------------
# rosbags' Writer keeps the bag (connections, counts, custom data, metadata.yaml) and hands the
# storage file to the class its public ``STORAGE_PLUGINS`` names for the plugin, through the
# ``StorageWriter`` protocol its writer module declares. Its own storages cannot be flushed
# without their private state, so these two are ours: the mcap library's public ``Writer``
# (whose ``flush`` closes the chunk and hands it to the OS) and sqlite3 itself (a commit).
class _Storage(ABC):
    """A rosbags storage writer that can also make what it was given durable."""

    path: Path

    @abstractmethod
    def flush(self) -> None:
        """Everything written so far survives a hard kill of this process from here on."""


class _McapStorage(_Storage):
    """rosbag2's MCAP storage (profile ``ros2``), uncompressed 1 MiB chunks, with ``mcap``."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        if compression != CompressionMode.NONE:
            raise ValueError(f'BagWriter writes uncompressed MCAP, got {compression.name}')
        self.path = path / f'{path.name}.mcap'
        self._file = self.path.open('xb')
        self._mcap = McapWriter(self._file, chunk_size=2**20, compression=CompressionType.NONE)
        self._mcap.start(profile='ros2')
        self._schemas: dict[str, int] = {}
        self._channels: dict[int, int] = {}

    def add_msgtype(self, connection: Connection) -> None:
        encoding = ('ros2msg' if connection.msgdef.format == MessageDefinitionFormat.MSG
                    else 'ros2idl')
        self._schemas[connection.msgtype] = self._mcap.register_schema(
            connection.msgtype, encoding, connection.msgdef.data.encode())

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        ext = cast(ConnectionExtRosbag2, connection.ext)
        self._channels[connection.id] = self._mcap.register_channel(
            connection.topic, ext.serialization_format, self._schemas[connection.msgtype],
            {'offered_qos_profiles': offered_qos_profiles})

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        self._mcap.add_message(self._channels[connection.id], timestamp, bytes(data), timestamp)

    def flush(self) -> None:
        # A chunk with messages goes to the file whole (with its schemas and channels the first
        # time); a reader of a killed file finds complete chunks only, up to here.
        self._mcap.flush()  # type: ignore[no-untyped-call]  # mcap 1.6 leaves it unannotated

    def close(self, version: int, metadata: str) -> None:
        _ = version  # in ``metadata`` already
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': metadata})
        self._mcap.finish()  # type: ignore[no-untyped-call]  # unannotated, as flush
        self._file.close()

    def abort(self) -> None:
        self._file.close()


class _Sqlite3Storage(_Storage):
    """rosbag2's sqlite3 storage, schema version 4 (Jazzy's ``rosbag2_storage_sqlite3``)."""

    SCHEMA = """
        CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
        CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,
                              metadata TEXT NOT NULL);
        CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                            serialization_format TEXT NOT NULL,
                            offered_qos_profiles TEXT NOT NULL,
                            type_description_hash TEXT NOT NULL);
        CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                                         encoding TEXT NOT NULL,
                                         encoded_message_definition TEXT NOT NULL,
                                         type_description_hash TEXT NOT NULL);
        CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                              timestamp INTEGER NOT NULL, data BLOB NOT NULL);
        CREATE INDEX timestamp_idx ON messages (timestamp ASC);
        INSERT INTO schema(schema_version, ros_distro) VALUES (4, 'rosbags');
    """
    """Jazzy's tables; ``ros_distro`` as ``metadata.yaml`` has it (rosbags writes that)."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        if compression != CompressionMode.NONE:
            raise ValueError(f'BagWriter writes uncompressed sqlite3, got {compression.name}')
        self.path = path / f'{path.name}.db3'
        # Python 3.11's implicit transactions: the first INSERT begins one, flush() commits it.
        # The rollback journal (sqlite's default), so what is committed is in the .db3 file.
        self._conn = sqlite3.connect(f'file:{self.path}?mode=rwc', uri=True)
        self._conn.executescript(self.SCHEMA)
        # Uncommitted pages stay in memory until the commit instead of spilling into the .db3
        # once the page cache (2 MB) is full: a spill leaves a hot journal that a reader must
        # roll back, which a read-only reader of a killed bag cannot do. The memory this takes
        # is what was written since the last flush.
        self._conn.execute('PRAGMA cache_spill = OFF')

    def add_msgtype(self, connection: Connection) -> None:
        encoding = ('ros2msg' if connection.msgdef.format == MessageDefinitionFormat.MSG
                    else 'ros2idl')
        self._conn.execute(
            'INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition,'
            ' type_description_hash) VALUES (?, ?, ?, ?)',
            (connection.msgtype, encoding, connection.msgdef.data, connection.digest))

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        ext = cast(ConnectionExtRosbag2, connection.ext)
        self._conn.execute('INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)', (
            connection.id, connection.topic, connection.msgtype, ext.serialization_format,
            offered_qos_profiles, connection.digest))

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        self._conn.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                           (connection.id, timestamp, data))

    def flush(self) -> None:
        self._conn.commit()

    def close(self, version: int, metadata: str) -> None:
        self._conn.execute('INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)',
                           (version, metadata))
        self._conn.commit()
        self._conn.execute('PRAGMA optimize')
        self._conn.close()

    def abort(self) -> None:
        try:
            self._conn.rollback()
        finally:
            self._conn.close()


class _Writer(Writer):
    STORAGE_PLUGINS: Mapping[StoragePlugin, type[StorageWriter]] = {
        StoragePlugin.MCAP: _McapStorage, StoragePlugin.SQLITE3: _Sqlite3Storage}


class BagWriter:
    """Writes one bag; ``close`` finishes it (index, summary, ``metadata.yaml``)."""

    def __init__(self, path: Path | str, storage: str = 'mcap',
                 custom_data: Mapping[str, str] | None = None) -> None:
        if storage not in STORAGES:
            raise ValueError(f'storage must be one of {", ".join(STORAGES)}, got {storage!r}')
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f'{self.path} exists; a bag is never overwritten')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        self._writer = _Writer(self.path, version=BAG_VERSION, storage_plugin=plugin)
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        self._writer.open()
        opened = self._writer.storage
        if not isinstance(opened, _Storage):
            # rosbags' Writer took its own storage: its plugin table is no longer read from
            # STORAGE_PLUGINS, and flush() could not keep its promise.
            raise TypeError(f'rosbags Writer opened a {type(opened).__name__}, not our '
                            f'flushing storage; see {__name__}._Writer')
        self._storage: _Storage = opened
        self._connections: dict[str, Connection] = {}
        self.counts: dict[str, int] = {}

    def add_topic(self, topic: Topic) -> None:
        self._connections[topic.name] = self._writer.add_connection(
            topic.name, topic.msgtype, typestore=TYPESTORE,
            offered_qos_profiles=list(topic.qos))
        self.counts[topic.name] = 0

    def write(self, topic: str, timestamp: int, data: bytes | memoryview) -> None:
        self._writer.write(self._connections[topic], timestamp, data)
        self.counts[topic] += 1

    def flush(self) -> None:
        """Make everything written so far survive a hard kill of this process."""
        self._storage.flush()

    def close(self, custom_data: Mapping[str, str] | None = None) -> None:
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        self._writer.close()

    @property
    def storage_file(self) -> Path:
        return self._storage.path


# -- reading ------------------------------------------------------------------------------------
def read_bag(path: Path | str) -> Bag:
    """Every message of a bag, closed or not (see ``Bag.complete``)."""
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f'{path} is not a bag directory')
    if (path / 'metadata.yaml').is_file():
        return _read_closed(path)
    mcaps, db3s = sorted(path.glob('*.mcap')), sorted(path.glob('*.db3'))
    if len(mcaps) + len(db3s) != 1:
        raise ValueError(f'{path} has no metadata.yaml and not exactly one storage file')
    if mcaps:
        topics, messages = scan_mcap(mcaps[0])
        return Bag(path, 'mcap', topics, messages, complete=False)
    topics, messages = _scan_sqlite3(db3s[0])
    return Bag(path, 'sqlite3', topics, messages, complete=False)


class _MetadataLoader(getattr(yaml, 'CSafeLoader', yaml.SafeLoader)):  # type: ignore[misc]
    """
    libyaml's parser (where PyYAML has it) with YAML 1.2's core schema, as rosbags writes it.

    About 10 times faster than a pure-Python parser on the 20 kB of a trial's metadata (its
    description is in the custom data), read once a trial. YAML 1.1's resolvers (PyYAML's)
    would read an unquoted ``yes`` as true and ``1:20`` as 80: only 1.2's plain scalars are
    typed here, everything else stays a string.
    """


_MetadataLoader.yaml_implicit_resolvers = {}
for _tag, _pattern, _first in (
        ('bool', r'^(?:true|True|TRUE|false|False|FALSE)$', 'tTfF'),
        ('int', r'^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$', '-+0123456789'),
        ('float', r'^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?'
                  r'|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$', '-+0123456789.'),
        ('null', r'^(?:~|null|Null|NULL|)$', ['~', 'n', 'N', ''])):
    _MetadataLoader.add_implicit_resolver(f'tag:yaml.org,2002:{_tag}', re.compile(_pattern),
                                          list(_first))


def _core_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    """YAML 1.2's int: ``010`` is ten (1.1 read it as octal)."""
    text = str(loader.construct_scalar(node))
    return int(text, 0) if text[:2] in ('0o', '0x') else int(text, 10)


_MetadataLoader.add_constructor('tag:yaml.org,2002:int', _core_int)


def read_metadata(path: Path | str) -> dict[str, Any]:
    """Read a closed bag's ``metadata.yaml``: storage, message counts per topic, custom data."""
    text = (Path(path) / 'metadata.yaml').read_text(encoding='utf-8')
    info = yaml.load(text, Loader=_MetadataLoader)['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: int(t['message_count'])
              for t in info['topics_with_message_count']}
    return {'storage': str(info['storage_identifier']), 'messages': int(info['message_count']),
            'counts': counts, 'version': int(info['version']),
            'custom_data': {str(k): str(v) for k, v in (info.get('custom_data') or {}).items()}}


def _read_closed(path: Path) -> Bag:
    with Reader(path) as reader:
        topics, by_id = {}, {}
        for conn in reader.connections:
            ext = cast(Any, conn.ext)
            topics[conn.topic] = Topic(conn.topic, conn.msgtype,
                                       tuple(ext.offered_qos_profiles))
            by_id[conn.id] = conn.topic
        # rosbags yields in timestamp order, ties in write order; the recorder's timestamps
        # never decrease, so this is the order the messages were written in.
        messages = [BagMessage(by_id[conn.id], timestamp, bytes(data))
                    for conn, timestamp, data in reader.messages()]
    meta = read_metadata(path)
    return Bag(path, meta['storage'], topics, messages, meta['custom_data'], complete=True)


def scan_mcap(path: Path) -> tuple[dict[str, Topic], list[BagMessage]]:
    """
    Topics and messages of every complete record of an MCAP file, truncated or not.

    A file whose writer was killed has no summary and may end inside a record; what precedes
    the cut is read with the ``mcap`` library's stream reader, chunks checked against their CRC.
    """
    schemas: dict[int, str] = {}
    channels: dict[int, Topic] = {}
    messages: list[BagMessage] = []
    with path.open('rb') as f:
        if f.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
            raise ValueError(f'{path} is not an MCAP file')
        f.seek(0)
        for record in _complete_records(f):
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                qos = record.metadata.get('offered_qos_profiles')
                channels[record.id] = Topic(record.topic, schemas[record.schema_id],
                                            _offered_qos(qos) if qos is not None else ())
            elif isinstance(record, Message):
                messages.append(BagMessage(channels[record.channel_id].name, record.log_time,
                                           record.data))
    return {t.name: t for t in channels.values()}, messages


@lru_cache(maxsize=256)
def _offered_qos(text: str) -> tuple[Qos, ...]:
    """Parse a storage's ``offered_qos_profiles`` (YAML, slow; a bag's topics share few)."""
    return tuple(parse_qos(text))


_CUT = (EndOfFile, struct.error, UnicodeDecodeError)
"""What the stream reader raises on a record cut short: an empty read, a fixed-size field or a
string read short."""


def _complete_records(f: BinaryIO) -> Iterator[McapRecord]:
    """Return the stream reader's records up to the end of the file or the record the end cuts."""
    size = os.fstat(f.fileno()).st_size
    records = StreamReader(f, validate_crcs=True).records
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except _CUT:
            if f.tell() < size:  # it stopped before the end: damage, not a cut
                raise
            return
        yield record


def _scan_sqlite3(path: Path) -> tuple[dict[str, Topic], list[BagMessage]]:
    """Read the committed rows of an sqlite3 bag whose writer never closed it."""
    conn = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
    try:
        topics, by_id = {}, {}
        for topic_id, name, msgtype, qos in conn.execute(
                'SELECT id, name, type, offered_qos_profiles FROM topics ORDER BY id'):
            topics[name] = Topic(name, msgtype, _offered_qos(qos))
            by_id[topic_id] = name
        messages = [BagMessage(by_id[topic_id], timestamp, bytes(data))
                    for topic_id, timestamp, data in conn.execute(
                        'SELECT topic_id, timestamp, data FROM messages ORDER BY id')]
    finally:
        conn.close()
    return topics, messages


def recover(src: Path | str, dst: Path | str, storage: str | None = None,
            custom_data: Mapping[str, str] | None = None) -> Bag:
    """Write the messages an unfinished bag ``src`` kept into a closed bag ``dst``."""
    bag = read_bag(src)
    write_bag(bag, dst, storage or bag.storage, {**bag.custom_data, **(custom_data or {})})
    return read_bag(dst)


def write_bag(bag: Bag, dst: Path | str, storage: str = 'mcap',
              custom_data: Mapping[str, str] | None = None) -> None:
    writer = BagWriter(dst, storage, custom_data)
    for topic in bag.topics.values():
        writer.add_topic(topic)
    for m in bag.messages:
        writer.write(m.topic, m.timestamp, m.data)
    writer.close()


# -- decoding -----------------------------------------------------------------------------------
def decode(msgtype: str, data: bytes) -> Any:
    """Decode a message object (the rosbags typestore's class for ``msgtype``)."""
    return TYPESTORE.deserialize_cdr(data, msgtype)


def message_stamp(msg: object) -> int | None:
    """Header stamp, or a ``rosgraph_msgs/Clock``'s time, in ns; None if it has neither."""
    stamp = getattr(getattr(msg, 'header', None), 'stamp', None) or getattr(msg, 'clock', None)
    if stamp is None:
        return None
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
