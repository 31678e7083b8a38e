# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the pure bag layer, without a ROS graph.

Write, flush, read closed and unfinished bags, recover; the loss check; what-if comparisons. No ROS
graph: messages are serialised with the rosbags typestore.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil

from exosuit_control.data import bags
from exosuit_control.data.bags import (
    BagWriter,
    decode,
    message_stamp,
    qos_profile,
    read_bag,
    read_metadata,
    recover,
    STORAGES,
    Topic,
    TYPESTORE,
)
from exosuit_control.data.delivery import DeliveryCheck, reported_counts
from exosuit_control.ros.nodes import agc_controller, cable_transmission
from exosuit_control.ros.recording import ESTIMATE_NAMES
from exosuit_control.ros.wire import cdr_stamp
from exosuit_control.trials.whatif import compare_outputs, format_report, parse_override
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader, Writer

WRENCH = 'geometry_msgs/msg/WrenchStamped'
JOINTS = 'sensor_msgs/msg/JointState'
T = TYPESTORE.types


def _header(stamp_ns: int) -> object:
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000), frame_id='')


def wrench(stamp_ns: int, torque: float) -> bytes:
    v = T['geometry_msgs/msg/Vector3']
    msg = T[WRENCH](header=_header(stamp_ns), wrench=T['geometry_msgs/msg/Wrench'](
        force=v(x=0.0, y=0.0, z=0.0), torque=v(x=0.0, y=0.0, z=torque)))
    return bytes(TYPESTORE.serialize_cdr(msg, WRENCH))


def estimate(stamp_ns: int, sigma: float) -> bytes:
    import numpy as np
    msg = T[JOINTS](header=_header(stamp_ns), name=list(ESTIMATE_NAMES),
                    position=np.array([0.02, 0.0, sigma, 0.0]), velocity=np.array([]),
                    effort=np.array([]))
    return bytes(TYPESTORE.serialize_cdr(msg, JOINTS))


TOPIC = Topic('/assist_torque_cmd', WRENCH, (qos_profile(True, False),))
MS_NS = 1_000_000


def write_sample_bag(path: Path, storage: str, count: int, flush_at: int | None = None,
                     close: bool = True, torque: float = 0.5) -> BagWriter:
    writer = BagWriter(path, storage, {'exosuit.note': 'test'})
    writer.add_topic(TOPIC)
    for k in range(count):
        writer.write(TOPIC.name, k * MS_NS, wrench(k * MS_NS, torque * k))
        if flush_at is not None and k + 1 == flush_at:
            writer.flush()
    if close:
        writer.close({'exosuit.closing': 'yes'})
    return writer


@pytest.mark.parametrize('storage', STORAGES)
def test_closed_bag_round_trips_bytes_qos_and_custom_data(tmp_path, storage):
    write_sample_bag(tmp_path / 'bag', storage, 50)
    bag = read_bag(tmp_path / 'bag')
    assert bag.complete and bag.storage == storage
    assert [m.data for m in bag.messages] == [wrench(k * MS_NS, 0.5 * k) for k in range(50)]
    assert [m.timestamp for m in bag.messages] == [k * MS_NS for k in range(50)]
    qos = bag.topics[TOPIC.name].qos[0]
    assert (qos.reliability, qos.durability) == (QosReliability.RELIABLE, QosDurability.VOLATILE)
    assert bag.custom_data == {'exosuit.note': 'test', 'exosuit.closing': 'yes'}
    meta = read_metadata(tmp_path / 'bag')
    assert meta['version'] == 9 and meta['counts'] == {TOPIC.name: 50}
    with Reader(tmp_path / 'bag') as reader:  # rosbags itself, and its CDR deserialiser
        values = [decode(c.msgtype, d).wrench.torque.z for c, _, d in reader.messages()]
    assert values == [0.5 * k for k in range(50)]


def test_a_bag_is_never_overwritten(tmp_path):
    write_sample_bag(tmp_path / 'bag', 'mcap', 1)
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / 'bag')


def test_mcap_library_reads_a_closed_bag(tmp_path):
    write_sample_bag(tmp_path / 'bag', 'mcap', 30)
    (mcap_file,) = (tmp_path / 'bag').glob('*.mcap')
    with mcap_file.open('rb') as f:
        decoded = [(channel.topic, message.log_time, msg.wrench.torque.z) for _, channel,
                   message, msg in make_reader(f, decoder_factories=[DecoderFactory()])
                   .iter_decoded_messages()]
    assert decoded == [(TOPIC.name, k * MS_NS, 0.5 * k) for k in range(30)]
    with mcap_file.open('rb') as f:
        assert make_reader(f).get_header().profile == 'ros2'  # what rosbag2 and rosbags require


@pytest.mark.parametrize('storage', STORAGES)
def test_a_topic_without_messages_is_kept(tmp_path, storage):
    writer = BagWriter(tmp_path / 'bag', storage)
    quiet = Topic('/quiet', JOINTS, (qos_profile(False, False, depth=5),))
    for topic in (TOPIC, quiet):
        writer.add_topic(topic)
    writer.write(TOPIC.name, 0, wrench(0, 1.0))
    writer.close()
    bag = read_bag(tmp_path / 'bag')
    assert bag.topics == {TOPIC.name: TOPIC, quiet.name: quiet}
    assert bag.counts() == {TOPIC.name: 1, quiet.name: 0}


def test_the_writer_refuses_a_storage_it_cannot_flush(tmp_path, monkeypatch):
    """
    Check that the writer refuses a storage it cannot flush.

    Should rosbags' Writer stop taking its storages from STORAGE_PLUGINS, it would open its own,
    which cannot be flushed: the bag writer says so instead of losing what it promised.
    """
    monkeypatch.setattr(bags._Writer, 'STORAGE_PLUGINS', Writer.STORAGE_PLUGINS)
    for storage in STORAGES:
        with pytest.raises(TypeError, match='flushing storage'):
            BagWriter(tmp_path / storage, storage)


@pytest.mark.parametrize('storage', STORAGES)
def test_a_killed_writer_leaves_what_it_flushed(tmp_path, storage):
    """Copy the bag's files while the writer is still open: what a SIGKILL leaves on disk."""
    writer = write_sample_bag(tmp_path / 'live', storage, 40, flush_at=25, close=False)
    shutil.copytree(tmp_path / 'live', tmp_path / 'killed')
    writer.close()
    killed = read_bag(tmp_path / 'killed')
    assert not killed.complete and not (tmp_path / 'killed' / 'metadata.yaml').exists()
    assert [m.data for m in killed.messages] == [wrench(k * MS_NS, 0.5 * k) for k in range(25)]
    recovered = recover(tmp_path / 'killed', tmp_path / 'recovered')
    assert recovered.complete
    assert [m.data for m in recovered.messages] == [m.data for m in killed.messages]
    with Reader(tmp_path / 'recovered') as reader:
        assert reader.message_count == 25


def test_a_killed_sqlite3_writer_leaves_its_commits_readable_after_a_long_transaction(tmp_path):
    """
    Check that a killed sqlite3 writer's commits stay readable after a long transaction.

    More than sqlite's page cache (2 MB) written since the last flush must not reach the .db3 file:
    a reader of the killed bag would first have to roll it back, read-only it cannot.
    """
    writer = write_sample_bag(tmp_path / 'live', 'sqlite3', 25, flush_at=25, close=False)
    for k in range(25, 25 + 30_000):
        writer.write(TOPIC.name, k * MS_NS, wrench(k * MS_NS, 0.5 * k))
    shutil.copytree(tmp_path / 'live', tmp_path / 'killed')
    writer.close()
    (db3,) = (tmp_path / 'killed').glob('*.db3')
    assert db3.stat().st_size < 1_000_000  # the uncommitted 3 MB never got there
    killed = read_bag(tmp_path / 'killed')
    assert [m.data for m in killed.messages] == [wrench(k * MS_NS, 0.5 * k) for k in range(25)]


def test_mcap_scan_stops_at_a_record_cut_in_half(tmp_path):
    writer = write_sample_bag(tmp_path / 'live', 'mcap', 60, flush_at=10, close=False)
    writer.flush()  # a second chunk of 50 messages (about 5 kB), then its message index
    shutil.copytree(tmp_path / 'live', tmp_path / 'cut')
    writer.close()
    (mcap_file,) = (tmp_path / 'cut').glob('*.mcap')
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[:-2000])  # the kill hit while the second chunk was written
    assert len(read_bag(tmp_path / 'cut').messages) == 10
    # The mcap library's stream reader, an independent reader, agrees up to the cut.
    with mcap_file.open('rb') as f:
        messages = []
        with pytest.raises(Exception):  # noqa: B017 - it must stop at the truncated record
            for record in StreamReader(f, emit_chunks=False).records:
                if type(record).__name__ == 'Message':
                    messages.append(record)
    assert len(messages) == 10


def clock(stamp_ns: int) -> bytes:
    msg = T['rosgraph_msgs/msg/Clock'](clock=T['builtin_interfaces/msg/Time'](
        sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000))
    return bytes(TYPESTORE.serialize_cdr(msg, 'rosgraph_msgs/msg/Clock'))


def test_an_mcap_cut_at_any_byte_keeps_every_chunk_before_the_cut(tmp_path):
    """
    Check that an MCAP cut at any byte keeps every chunk before the cut.

    Every length a killed writer can leave, from an empty file to the closed one: our reader keeps
    the messages (and topics) of the chunks that end before the cut, nothing else.
    """
    late = Topic('/clock', 'rosgraph_msgs/msg/Clock', (qos_profile(False, False, depth=1),))
    writer = BagWriter(tmp_path / 'live')
    writer.add_topic(TOPIC)
    for k in range(2):
        writer.write(TOPIC.name, k * MS_NS, wrench(k * MS_NS, k))
    writer.flush()
    writer.add_topic(late)  # a publisher seen later: its channel goes into the second chunk
    writer.write(late.name, 2 * MS_NS, clock(2 * MS_NS))
    writer.write(TOPIC.name, 3 * MS_NS, wrench(3 * MS_NS, 3.0))
    writer.flush()
    writer.flush()  # nothing new: no empty chunk
    writer.write(TOPIC.name, 4 * MS_NS, wrench(4 * MS_NS, 4.0))  # the last chunk, for close()
    writer.close()
    closed = read_bag(tmp_path / 'live')
    (mcap_file,) = (tmp_path / 'live').glob('*.mcap')
    data = mcap_file.read_bytes()
    with mcap_file.open('rb') as f:  # where the chunks end, from the summary
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunk_ends = [c.chunk_start_offset + c.chunk_length for c in summary.chunk_indexes]
    kept_after = [0, 2, 4, 5]  # messages kept once 0, 1, 2, 3 chunks are whole
    assert len(chunk_ends) == 3 and len(closed.messages) == kept_after[-1]
    cut = tmp_path / 'cut'
    cut.mkdir()
    (cut / 'cut.mcap').write_bytes(data)
    for size in reversed(range(len(data) + 1)):
        os.truncate(cut / 'cut.mcap', size)
        if size < 8:  # not even the magic
            with pytest.raises(ValueError, match='not an MCAP file'):
                read_bag(cut)
            continue
        bag = read_bag(cut)
        kept = closed.messages[:kept_after[sum(end <= size for end in chunk_ends)]]
        assert not bag.complete and bag.messages == kept, size
        assert bag.topics == {m.topic: closed.topics[m.topic] for m in kept}, size


def test_a_damaged_mcap_chunk_is_an_error_not_a_cut(tmp_path):
    write_sample_bag(tmp_path / 'live', 'mcap', 20, flush_at=10, close=False).flush()
    shutil.copytree(tmp_path / 'live', tmp_path / 'damaged')
    (mcap_file,) = (tmp_path / 'damaged').glob('*.mcap')
    data = bytearray(mcap_file.read_bytes())
    data[len(data) // 4] ^= 0xFF  # inside the first chunk, the second one follows whole
    mcap_file.write_bytes(bytes(data))
    with pytest.raises(ValueError, match='crc'):
        read_bag(tmp_path / 'damaged')


def test_cdr_stamp_reads_the_header_and_clock_without_deserialising():
    for stamp in (0, 7 * MS_NS, 3_000_000_001):
        assert cdr_stamp(wrench(stamp, 1.0)) == stamp
        assert message_stamp(decode(WRENCH, wrench(stamp, 1.0))) == stamp
        clock = bytes(TYPESTORE.serialize_cdr(T['rosgraph_msgs/msg/Clock'](
            clock=T['builtin_interfaces/msg/Time'](sec=stamp // 10**9, nanosec=stamp % 10**9)),
            'rosgraph_msgs/msg/Clock'))
        assert cdr_stamp(clock) == stamp


# -- delivery check -----------------------------------------------------------------------------
def test_delivery_check_counts_within_the_report_window():
    check = DeliveryCheck()
    check.on_publishers('/x', {'talker'})
    check.on_publishers('/parameter_events', {'talker', 'other'})
    for _ in range(3):  # before the publisher's first report: outside the window
        check.on_message('/x')
    check.on_message('/diagnostics')
    check.on_report('talker', {'/x': 3, '/diagnostics': 1})
    assert check.awaiting_reports(['/x']) == []
    for _ in range(5):
        check.on_message('/x')
    check.on_message('/parameter_events')
    check.on_message('/diagnostics')
    check.on_report('talker', {'/x': 8, '/diagnostics': 2, '/parameter_events': 4})
    d = check.deliveries()
    assert d['/x'].checked and d['/x'].expected == 5 and d['/x'].lost == 0
    assert not d['/parameter_events'].checked  # two publishers: only counted
    assert d['/diagnostics from talker'].expected == 1 and d['/diagnostics from talker'].lost == 0
    assert check.complete()
    check.on_message('/x')  # sent after the last report: not yet vouched for
    assert check.deliveries()['/x'].unverified == 1 and not check.complete()


def test_delivery_check_reports_loss():
    check = DeliveryCheck()
    check.on_publishers('/x', {'talker'})
    check.on_message('/diagnostics')
    check.on_report('talker', {'/x': 0, '/diagnostics': 1})
    for _ in range(4):
        check.on_message('/x')
    check.on_message('/diagnostics')
    check.on_report('talker', {'/x': 6, '/diagnostics': 3})  # one report never arrived
    d = check.deliveries()
    assert d['/x'].lost == 2 and d['/diagnostics from talker'].lost == 1
    assert check.lost() == 3 and not check.complete()
    assert check.awaiting_reports(['/y']) == []  # no publisher seen: nothing to wait for


def test_reported_counts_reads_published_entries_only():
    assert reported_counts({'published /a': '3', 'steps': '9', 'published /b': 'x'}) == {'/a': 3}


# -- what-if ------------------------------------------------------------------------------------
def test_overrides_are_typed_checked_and_routed_to_their_node():
    tables = {'agc_controller': agc_controller.PARAMETERS,
              'cable_transmission': cable_transmission.PARAMETERS}
    assert parse_override('estimator.gain_weight=0.01', tables) == (
        'agc_controller', 'estimator.gain_weight', 0.01)
    assert parse_override('max_motor_torque=1', tables) == (
        'cable_transmission', 'max_motor_torque', 1.0)
    for bad, reason in (('mode=fast', 'one of'), ('estimator.gain_weight=-1', 'within'),
                        ('nothing=1', 'no node'), ('gain', 'NAME=VALUE'),
                        ('estimator.gain_weight=big', 'float')):
        with pytest.raises(ValueError, match=reason):
            parse_override(bad, tables)


def _outputs_bag(path: Path, torques: list[float], sigmas: list[float],
                 resend: int | None = None) -> None:
    writer = BagWriter(path)
    est = Topic('/agc/estimate', JOINTS, (qos_profile(True, True),))
    for topic in (TOPIC, est):
        writer.add_topic(topic)
    for k, (torque, sigma) in enumerate(zip(torques, sigmas)):
        for _ in range(2 if k == resend else 1):  # an answer to a resent sample: same again
            writer.write(TOPIC.name, k * MS_NS, wrench(k * MS_NS, torque))
            writer.write(est.name, k * MS_NS, estimate(k * MS_NS, sigma))
    writer.close()


def test_compare_outputs_finds_identical_and_says_which_way_they_moved(tmp_path):
    _outputs_bag(tmp_path / 'old', [0.0, 1.0, 2.0], [0.1, 0.5, 0.9])
    _outputs_bag(tmp_path / 'same', [0.0, 1.0, 2.0], [0.1, 0.5, 0.9], resend=1)
    _outputs_bag(tmp_path / 'more', [0.0, 1.5, 2.5], [0.1, 0.7, 1.0])
    old = read_bag(tmp_path / 'old')
    same = compare_outputs(old, read_bag(tmp_path / 'same'), sigma_true=1.0)
    assert same['identical'] and same['topics']['/assist_torque_cmd']['identical_samples'] == 3
    more = compare_outputs(old, read_bag(tmp_path / 'more'), sigma_true=1.0)
    assert not more['identical']
    torque = more['topics']['/assist_torque_cmd']['fields']['torque']
    assert torque['mean_difference'] == pytest.approx(1.0 / 3.0)
    assert torque['max_abs_difference'] == pytest.approx(0.5)
    assert more['sigma_error']['recorded'] == pytest.approx(0.1)
    assert more['sigma_error']['replayed'] == pytest.approx(0.0)
    window = compare_outputs(old, read_bag(tmp_path / 'more'), window_s=1.5e-3)
    assert window['topics']['/assist_torque_cmd']['recorded_samples'] == 2
    assert json.dumps(more)  # the report is plain data
    assert (same['samples'], same['differing_samples']) == (3, 0)
    assert (more['samples'], more['differing_samples']) == (3, 2)  # stamp 0 is the same


def test_the_replay_report_says_what_differs_and_whether_that_was_expected(tmp_path):
    _outputs_bag(tmp_path / 'old', [0.0, 1.0, 2.0], [0.1, 0.5, 0.9])
    _outputs_bag(tmp_path / 'more', [0.0, 1.5, 2.5], [0.1, 0.7, 1.0])
    old = read_bag(tmp_path / 'old')
    same = format_report(compare_outputs(old, old)).splitlines()
    assert same[-2] == 'IDENTICAL: the commands of all 3 samples reproduce the recording exactly'
    assert same[-1].startswith('open loop:')
    more = compare_outputs(old, read_bag(tmp_path / 'more'))
    changed = format_report(more, ['estimator.gain_weight=0.01']).splitlines()
    assert changed[-2] == ('commands differ from the recording in 2 of 3 samples (expected: the '
                           'replay changed estimator.gain_weight=0.01)')
    unchanged = format_report(more).splitlines()
    assert unchanged[-2] == ('commands differ from the recording in 2 of 3 samples, with the '
                             'recorded parameters: they should have reproduced it exactly')
    assert not any('DIFFERENT' in line for line in changed + unchanged)


def _bag_of(messages: dict[str, list[bytes]]) -> bags.Bag:
    types = {'joint_states': 'sensor_msgs/msg/JointState'}
    topics = {t: bags.Topic(t, types.get(t.rsplit('/', 1)[-1], 'geometry_msgs/msg/WrenchStamped'))
              for t in messages}
    return bags.Bag(Path('mem'), 'mcap', topics,
                    [bags.BagMessage(t, 0, d) for t, ds in messages.items() for d in ds])


def test_a_recording_reads_the_truth_and_an_old_bag_its_measured_topics():
    """
    Check that a recording reads the truth, and an old bag its measured topics.

    Bags recorded before the plant published /ground_truth/* hold the truth on the measured topics;
    newer ones are read from the truth topics, whatever the measured ones say.
    """
    from exosuit_control.ros.conversions import fill_joint_state, fill_torque, JointSample
    from exosuit_control.ros.recording import recording_from_bag
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    def joint(angle: float) -> bytes:
        return serialize_message(fill_joint_state(JointState(), JointSample(
            1000, angle, 0.1, 0.2, 0.3, 0.4, 0.5)))

    def torque(value: float) -> bytes:
        return serialize_message(fill_torque(WrenchStamped(), 1000, value))

    old = recording_from_bag(_bag_of({'/joint_states': [joint(0.5)],
                                      '/human_torque': [torque(2.0)]}))
    assert old.joints[1000].angle == 0.5 and old.human_torque[1000] == 2.0
    new = recording_from_bag(_bag_of({
        '/joint_states': [joint(0.49)], '/human_torque': [torque(2.5)],
        '/ground_truth/joint_states': [joint(0.5)], '/ground_truth/human_torque': [torque(2.0)]}))
    assert new.joints[1000].angle == 0.5 and new.human_torque[1000] == 2.0


def test_metadata_is_read_with_yaml_1_2_plain_scalars_as_rosbags_writes_them():
    """The fast loader types what ruamel.yaml (rosbags' YAML) types, and nothing else."""
    from exosuit_control.data.bags import _MetadataLoader
    import ruamel.yaml
    import yaml

    text = ('a: yes\nb: 1:20\nc: 010\nd: 0x1F\ne: 1e3\nf: .inf\ng: true\nh: null\ni: on\n'
            "j: 12\nk: -3.5\nl: '010'\nm: 0o17\nn: ~\no: No\np: 1.\nq: '1:20'\n")
    assert yaml.load(text, Loader=_MetadataLoader) == dict(
        ruamel.yaml.YAML(typ='safe').load(text))
    # Values a trial's custom data could hold, unquoted: strings under YAML 1.2, as written.
    assert yaml.load('x: yes\ny: 1:20\nz: off\n', Loader=_MetadataLoader) == {
        'x': 'yes', 'y': '1:20', 'z': 'off'}
