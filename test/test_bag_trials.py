# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Trials recorded through trial_recorder (separate processes, lockstep).

Round trips through rosbags and the mcap library, sqlite3, SIGINT and SIGKILL of the recorder,
determinism, what-if replay, and the sweep regenerated from its bags by exosuit-report.

Trials are 1 s at 1 kHz to keep the suite short; each holds its own ROS domain.
"""

from __future__ import annotations

from dataclasses import replace
import json
import math
import os
from pathlib import Path
import signal
import sqlite3
import subprocess

from exosuit_control.data.bags import decode, read_bag, recover
from exosuit_control.data.delivery import reported_counts
from exosuit_control.ros.recording import (
    RECORDER_METADATA_KEY,
    recording_from_bag,
    trial_metadata,
    TRIAL_TOPICS,
)
from exosuit_control.ros.wire import cdr_stamp
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.graph import isolated_domain
from exosuit_control.trials.live import LiveTrial, record_trial, ros_context
from exosuit_control.trials.replay import replay_parameters, run_replay
from exosuit_control.trials.summary import summarise, TrialSummary
from exosuit_control.trials.whatif import compare_outputs, first_by_stamp, OUTPUT_TOPICS
from installed import tool, tool_env
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rosbags.rosbag2 import Reader

CONFIG = TrialConfig(controller='agc', payload_kg=3.0, duration_s=1.0)
FINAL = CONFIG.steps * CONFIG.dt_ns
STREAMS = ('joints', 'human_torque', 'reference', 'estimates', 'energy')
WALL_CLOCK_TOPICS = ('/diagnostics', '/parameter_events')
"""Topics whose content depends on wall time (see docs/bags.md, Determinism)."""


_env, _exe = tool_env, tool


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Record the trial; the recorder is stopped with SIGINT before anything else."""
    path = tmp_path_factory.mktemp('recorded') / 'agc_3kg'
    environment = dict(os.environ)
    with LiveTrial(CONFIG, path) as trial:
        trial.start()
        trial.wait_finished()
        assert trial.wait_recorded(), trial.status('trial_recorder')
        (recorder,) = [p for p in trial.graph.processes if p.name == 'trial_recorder']
        trial.may_exit.add('trial_recorder')
        os.kill(recorder.pid, signal.SIGINT)
        assert recorder.popen.wait(timeout=30) == 0, recorder.log_tail()
        trial.stop()
    assert dict(os.environ) == environment  # the next test's nodes use the session's domain
    return trial.recording, path


def test_a_trial_context_leaves_the_environment_as_it_was(monkeypatch):
    """
    Check that a trial context leaves the environment as it was.

    rcl reads the discovery range from the environment in rcl_init only: it is set for that call
    and put back, whatever the caller had (here a domain and the deprecated variable that conflicts
    with the range).
    """
    monkeypatch.setenv('ROS_DOMAIN_ID', '0')
    monkeypatch.setenv('ROS_LOCALHOST_ONLY', '1')
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    before = dict(os.environ)
    with isolated_domain() as domain, ros_context(domain) as context:
        assert context.get_domain_id() == domain and context.ok()
        assert dict(os.environ) == before
    assert not context.ok() and dict(os.environ) == before


def test_sigint_leaves_a_complete_bag_with_every_sample_exactly(recorded):
    live, path = recorded
    bag = read_bag(path)
    assert bag.complete and (path / 'metadata.yaml').is_file()
    from_bag = recording_from_bag(bag)
    for stream in STREAMS:
        assert getattr(from_bag, stream) == getattr(live, stream), stream
    assert sorted(live.joints) == list(range(0, FINAL + 1, CONFIG.dt_ns))
    recorded_config = TrialConfig.from_json(trial_metadata(bag))
    assert summarise(recorded_config, from_bag) == summarise(CONFIG, live)
    for topic in (*TRIAL_TOPICS, '/clock'):
        stamps = sorted({cdr_stamp(m.data) for m in bag.on(topic)})
        assert stamps == list(range(0, FINAL + 1, CONFIG.dt_ns)), topic


def test_every_message_decodes_and_timestamps_are_monotonic_sim_time(recorded):
    _, path = recorded
    bag = read_bag(path)
    for m in bag.messages:  # rosbags' CDR reader accepts every recorded wire message
        decode(bag.topics[m.topic].msgtype, m.data)
    times = [m.timestamp for m in bag.messages]
    assert times == sorted(times) and times[-1] <= FINAL  # sim time, not wall time
    for topic in (*TRIAL_TOPICS, '/clock'):
        stamps = [cdr_stamp(m.data) for m in bag.on(topic)]
        assert stamps == sorted(stamps), topic
    with Reader(path) as reader:  # rosbags' own reader: the bag's counts are its messages
        assert reader.message_count == len(bag.messages)


def test_bag_counts_equal_what_the_nodes_report_publishing(recorded):
    """From the bag alone: each node's last and first diagnostics against the bag's counts."""
    _, path = recorded
    bag = read_bag(path)
    counts = bag.counts()
    reports: dict[str, list[dict[str, int]]] = {}
    for m in bag.on('/diagnostics'):
        for status in decode(bag.topics['/diagnostics'].msgtype, m.data).status:
            reports.setdefault(status.name, []).append(
                reported_counts({kv.key: kv.value for kv in status.values}))
    publisher = {'arm_plant': ('/joint_states', '/elbow/acceleration', '/human_torque',
                               '/ground_truth/joint_states', '/ground_truth/human_torque',
                               '/human/reference', '/clock'),
                 'agc_controller': ('/assist_torque_cmd', '/agc/estimate'),
                 'cable_transmission': ('/motor_torque_cmd',),
                 'metabolic_monitor': ('/metabolic/energy', '/metabolic/activation',
                                       '/metabolic/reserve_torque')}
    for node, topics in publisher.items():
        first, last = reports[node][0], reports[node][-1]
        for topic in topics:
            assert first[topic] == 0, (node, topic)  # nothing went out before the recorder
            assert counts[topic] == last[topic], (node, topic)
        assert len(reports[node]) == last['/diagnostics'] - first['/diagnostics'] + 1, node
    check = json.loads(bag.custom_data[RECORDER_METADATA_KEY])
    assert check['complete'] and check['lost'] == 0
    checked = {t for t, d in check['topics'].items() if d['checked']}
    assert {*TRIAL_TOPICS, '/clock'} <= checked


def test_mcap_library_reads_the_same_messages(recorded):
    _, path = recorded
    bag = read_bag(path)
    (mcap_file,) = path.glob('*.mcap')
    with mcap_file.open('rb') as f:
        decoded = list(make_reader(f, decoder_factories=[DecoderFactory()])
                       .iter_decoded_messages())
    assert len(decoded) == len(bag.messages)
    by_topic: dict[str, list] = {}
    for _, channel, message, msg in decoded:
        by_topic.setdefault(channel.topic, []).append((message.log_time, msg))
    for topic in ('/joint_states', '/assist_torque_cmd', '/agc/estimate'):
        ours = [(m.timestamp, decode(bag.topics[topic].msgtype, m.data)) for m in bag.on(topic)]
        theirs = by_topic[topic]
        assert [t for t, _ in theirs] == [t for t, _ in ours]
        for (_, a), (_, b) in zip(ours, theirs):
            if topic == '/assist_torque_cmd':
                assert a.wrench.torque.z == b.wrench.torque.z
            else:
                assert list(a.position) == list(b.position) and list(a.name) == list(b.name)


def test_sqlite3_storage_round_trips(tmp_path):
    config = TrialConfig(controller='gc', payload_kg=3.0, duration_s=1.0)
    result = record_trial(config, tmp_path / 'gc_3kg', storage='sqlite3')
    assert result.bag is not None and result.bag.complete and result.bag.lost == 0
    bag = read_bag(tmp_path / 'gc_3kg')
    assert bag.storage == 'sqlite3' and bag.complete
    from_bag = recording_from_bag(bag)
    for stream in STREAMS:
        assert getattr(from_bag, stream) == getattr(result.recording, stream), stream
    (db3,) = (tmp_path / 'gc_3kg').glob('*.db3')
    with sqlite3.connect(db3) as conn:  # the storage itself, without rosbags
        rows = dict(conn.execute('SELECT topics.name, count(*) FROM messages JOIN topics ON '
                                 'messages.topic_id = topics.id GROUP BY topics.name'))
    assert rows == bag.counts()


def test_sigkill_leaves_what_was_flushed_readable(tmp_path):
    path = tmp_path / 'killed'
    config = TrialConfig(controller='agc', payload_kg=0.0, duration_s=2.0)
    with LiveTrial(config, path) as trial:
        trial.start()
        (recorder,) = [p for p in trial.graph.processes if p.name == 'trial_recorder']
        storage = path / 'killed.mcap'
        trial.spin_until(lambda: len(trial.recording.joints) > 500 and storage.exists()
                         and storage.stat().st_size > 100_000, 'the recorder to flush')
        trial.may_exit.add('trial_recorder')
        os.kill(recorder.pid, signal.SIGKILL)
        assert recorder.popen.wait(timeout=30) == -signal.SIGKILL
        trial.wait_finished()  # the trial does not depend on its recorder
        trial.stop()
    live = trial.recording
    bag = read_bag(path)
    assert not bag.complete and not (path / 'metadata.yaml').exists()
    kept = recording_from_bag(bag)
    stamps = sorted(kept.joints)
    assert stamps == list(range(0, stamps[-1] + 1, config.dt_ns))  # a prefix, no hole
    assert 0 < stamps[-1] < config.steps * config.dt_ns  # killed mid-trial
    for stream in STREAMS:
        assert all(getattr(live, stream)[s] == v for s, v in getattr(kept, stream).items())
    # An independent reader: the mcap library's stream reader, up to the truncation.
    schemas, channels, messages = {}, {}, []
    with storage.open('rb') as f:
        try:
            for record in StreamReader(f, emit_chunks=False).records:
                kind = type(record).__name__
                if kind == 'Schema':
                    schemas[record.id] = record
                elif kind == 'Channel':
                    channels[record.id] = record
                elif kind == 'Message':
                    messages.append(record)
        except Exception:  # noqa: BLE001 - the file ends inside a record: that is the point
            pass
    assert len(messages) == len(bag.messages)
    joint = next(c for c in channels.values() if c.topic == '/joint_states')
    decoder = DecoderFactory().decoder_for('cdr', schemas[joint.schema_id])
    last = [m for m in messages if m.channel_id == joint.id][-1]
    msg = decoder(last.data)
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    assert msg.position[0] == live.joints[stamp].angle
    recovered = recover(path, tmp_path / 'recovered')
    assert recovered.complete
    with Reader(tmp_path / 'recovered') as reader:
        assert reader.message_count == len(bag.messages)


def test_in_process_the_recorder_is_a_node_here_and_its_writer_can_die(tmp_path):
    """
    In-process, the recorder is a node of the trial's process; its bag, a child's to write.

    SIGKILL of that child mid-trial: the loop steps on to the end, every command on time, the
    recorder says it could not close the bag, and the trial reports it unfinished, with what
    the child had written up to its death kept (a prefix of the samples).
    """
    path = tmp_path / 'writer_killed'
    config = replace(CONFIG, deployment='in-process', payload_kg=0.0, duration_s=2.0)
    with LiveTrial(config, path) as trial:
        assert trial.recorder is not None and trial.recorder.context is trial.context
        assert all(p.name != 'trial_recorder' for p in trial.graph.processes)
        trial.start()
        storage = path / 'writer_killed.mcap'
        trial.spin_until(lambda: len(trial.recording.joints) > 500 and storage.exists()
                         and storage.stat().st_size > 100_000, 'the writer to flush')
        bags = trial.recorder.bags
        assert bags is not None and bags.pid != os.getpid()
        os.kill(bags.pid, signal.SIGKILL)
        trial.wait_finished()  # the trial does not depend on its recorder
        trial.stop()
    result_bag = read_bag(path)
    assert not result_bag.complete and not (path / 'metadata.yaml').exists()
    stamps = sorted(recording_from_bag(result_bag).joints)
    assert stamps == list(range(0, stamps[-1] + 1, config.dt_ns))
    assert 0 < stamps[-1] < config.steps * config.dt_ns
    status = trial.status('arm_plant')
    assert status.get('finished') == 'true' and status.get('missed_commands') == '0', status


def test_a_recorder_under_a_namespace_is_seen_to_hold_the_whole_trial(tmp_path):
    """
    Under a namespace the recorder's topics are the namespace's: the trial sees it done.

    The trial reads the newest stamp of each stream from the recorder's status by the name
    the recorder records it by; by the bare names it waited ``wait_recorded``'s 10 s at
    every namespaced trial's end and went on as if something were lost.
    """
    config = replace(CONFIG, deployment='in-process', duration_s=0.5, namespace=SWEEP_NAMESPACE)
    with LiveTrial(config, tmp_path / 'namespaced') as trial:
        trial.start()
        trial.wait_finished()
        assert trial.wait_recorded(), trial.status('trial_recorder')
        trial.stop()
    assert read_bag(tmp_path / 'namespaced').complete


SWEEP_NAMESPACE = '/left_arm'


@pytest.fixture(scope='module')
def sweep(tmp_path_factory):
    """
    Run exosuit-sweep at one payload, then exosuit-report from its bags alone.

    The sweep: 1 s trials, its nodes in its own process.
    """
    root = tmp_path_factory.mktemp('sweep')
    # Under a namespace: the sweep, the report and a replay of its bags follow it.
    run = subprocess.run([_exe('exosuit-sweep'), '--payloads', '3', '--duration', '1',
                          '--in-process', '--namespace', SWEEP_NAMESPACE,
                          '--out', str(root / 'sweep')], env=_env(),
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    report = subprocess.run([_exe('exosuit-report'), str(root / 'sweep'), '--out',
                             str(root / 'report')], env=_env(), capture_output=True, text=True,
                            timeout=600)
    assert report.returncode == 0, report.stdout + report.stderr
    return root, run.stdout


def test_sweep_shows_progress_and_writes_summary_and_figures(sweep):
    root, output = sweep
    for k in (1, 2, 3):
        assert f'[{k}/3]' in output
    out = root / 'sweep'
    assert sorted(p.name for p in (out / 'bags').iterdir()) == [
        'agc_least_squares_3kg', 'gc_3kg', 'none_3kg']
    doc = json.loads((out / 'summary.json').read_text())
    (row,) = doc['table']
    assert row['payload_kg'] == 3.0 and set(row['human_torque_reduction_pct']) == {'gc', 'agc'}
    assert row['paper_table_5_pct'] == {'gc': 65.0, 'agc': 50.0}
    # σ̂ settled within 5 % of σ during the 1 s trial (it starts far from it): a time in (0, 1].
    settled = row['sigma_convergence_time_s']
    assert settled is not None and 0.0 < settled <= 1.0, row
    assert row['missed_commands'] == 0
    header = (out / 'summary.csv').read_text().splitlines()[0].split(',')
    assert 'metabolic_reduction_agc_pct' in header and 'sigma_convergence_time_s' in header
    for name in ('fig6_3kg.png', 'fig7_parameter_error.png', 'fig8_metabolic_reduction.png',
                 'fig9_metabolic_cost.png'):
        assert (out / name).read_bytes().startswith(b'\x89PNG'), name
    for entry in doc['trials']:  # summary.json reads back as the summaries of the bags
        bag = read_bag(out / 'bags' / entry['bag'])
        config = TrialConfig.from_json(entry['config'])
        assert config == TrialConfig.from_json(trial_metadata(bag))
        from_bag = summarise(config, recording_from_bag(bag))
        assert _nan_as_null(from_bag.to_json()) == entry['summary'], entry['name']
        read_back = TrialSummary.from_json(entry['summary'])
        assert _nan_as_null(read_back.to_json()) == entry['summary'], entry['name']


def _nan_as_null(value):
    """As summary.json writes it: JSON has no NaN."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: _nan_as_null(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nan_as_null(v) for v in value]
    return value


def test_report_regenerates_the_sweep_identically_from_its_bags(sweep):
    """
    Every result file of the sweep, made again from its bags alone, is the same bytes.

    The study engine's files (its table of rows, its runs with wall times, its spec) are the
    sweep's record of how it ran, which the report does not make.
    """
    root, _ = sweep
    engine = {'table.csv', 'runs.jsonl', 'sweep.yaml'}
    files = {p.name for p in (root / 'sweep').iterdir() if p.is_file()}
    assert engine <= files
    made = sorted(files - engine)
    assert sorted(p.name for p in (root / 'report').iterdir()) == made
    for name in made:
        assert (root / 'report' / name).read_bytes() == (root / 'sweep' / name).read_bytes(), name


def test_two_lockstep_trials_record_identical_messages(recorded, sweep):
    """
    Check that two lockstep trials of one configuration record identical messages.

    The fixture's trial (four node processes) and the sweep's AGC trial (every node in the
    sweep's process, under /left_arm) have the same configuration but for the deployment and
    the namespace: the same bytes on every topic, the namespace's topics under it.
    """
    _, path = recorded
    root, _ = sweep
    first, second = read_bag(path), read_bag(root / 'sweep' / 'bags' / 'agc_least_squares_3kg')
    assert trial_metadata(first) == CONFIG.to_json()  # a rigid trial's: no plant_model key
    assert trial_metadata(second) == {**CONFIG.to_json(), 'deployment': 'in-process',
                                      'namespace': SWEEP_NAMESPACE}
    compared = set(first.topics) - set(WALL_CLOCK_TOPICS)
    assert {SWEEP_NAMESPACE + t for t in compared} == set(second.topics) - set(WALL_CLOCK_TOPICS)
    assert compared >= {*TRIAL_TOPICS, '/clock'}
    assert_same_messages(first, second, compared, SWEEP_NAMESPACE)


def assert_same_messages(first, second, topics, namespace=''):
    """
    Assert each topic's messages in both bags are the same bytes, stamp for stamp.

    In ``second`` the topics are under ``namespace``.
    """
    for topic in sorted(topics):
        # Resends (wall-clock driven) repeat a sample: compare each stamp's content, and that
        # every repeat is the same bytes.
        for bag, name in ((first, topic), (second, namespace + topic)):
            by_stamp = first_by_stamp(bag, name)
            last = max(by_stamp)
            # One wall-clock exception: once the finished plant has been silent for
            # silence_timeout, cable_transmission takes its last command back (zero torque,
            # same stamp) — safety, so whether the bag holds it depends on when it closed.
            assert all(m.data == by_stamp[cdr_stamp(m.data)] for m in bag.on(name)
                       if not (topic == '/motor_torque_cmd' and cdr_stamp(m.data) == last)), name
        assert first_by_stamp(first, topic) == first_by_stamp(second, namespace + topic), topic


def test_two_lockstep_trials_with_realistic_sensors_and_one_seed_record_identical_messages(
        tmp_path):
    """
    Check that lockstep trials with realistic sensors and one seed record the same messages.

    Noise, filters and delays are the seed's alone: separate processes and in-process give the same
    bytes on every trial topic. GC: AGC does not stay stable with realistic sensors
    (test_graph.py).
    """
    config = TrialConfig(controller='gc', payload_kg=3.0, duration_s=1.0, sensors='realistic',
                         seed=3)
    first = record_trial(config, tmp_path / 'separate')
    second = record_trial(replace(config, deployment='in-process'), tmp_path / 'in_process')
    assert first.summary.missed_commands == second.summary.missed_commands == 0
    bags = read_bag(tmp_path / 'separate'), read_bag(tmp_path / 'in_process')
    assert trial_metadata(bags[0])['sensors'] == 'realistic'
    compared = set(bags[0].topics) - set(WALL_CLOCK_TOPICS)
    assert compared == set(bags[1].topics) - set(WALL_CLOCK_TOPICS) >= {*TRIAL_TOPICS, '/clock'}
    assert_same_messages(*bags, compared)
    # The control topics carry measurements: not the truth.
    measured, truth = (first_by_stamp(bags[0], t) for t in ('/joint_states',
                                                            '/ground_truth/joint_states'))
    assert sum(measured[k] != truth[k] for k in truth) > len(truth) // 2


def test_what_if_replay_with_the_recorded_parameters_reproduces_every_command(
        recorded, tmp_path):
    _, path = recorded
    bag = read_bag(path)
    config, nodes = replay_parameters(bag, None, [])
    player = run_replay(path, tmp_path / 'replay', config, nodes, log=lambda *a, **k: None)
    report = compare_outputs(bag, read_bag(tmp_path / 'replay'))
    assert report['identical'], (player, report)
    for topic in OUTPUT_TOPICS:
        assert report['topics'][topic]['identical_samples'] == CONFIG.steps + 1


def test_a_trial_recorded_under_a_namespace_replays_under_it(sweep, tmp_path):
    """A sweep's AGC bag (recorded under /left_arm): every command reproduced under it."""
    root, _ = sweep
    path = root / 'sweep' / 'bags' / 'agc_least_squares_3kg'
    bag = read_bag(path)
    assert f'{SWEEP_NAMESPACE}/joint_states' in bag.topics and '/joint_states' not in bag.topics
    config, nodes = replay_parameters(bag, None, [])
    assert config.namespace == SWEEP_NAMESPACE
    run_replay(path, tmp_path / 'replay', config, nodes, log=lambda *a, **k: None)
    replayed = read_bag(tmp_path / 'replay')
    report = compare_outputs(bag, replayed, namespace=SWEEP_NAMESPACE)
    assert report['identical'] and set(report['topics']) == set(OUTPUT_TOPICS), report
    assert report['samples'] == config.steps + 1


def test_what_if_replay_with_a_higher_adaptation_gain_learns_faster(recorded, tmp_path):
    """
    Check that a what-if replay with a higher adaptation gain learns faster.

    Λ⁻¹ five times larger (gain_weight 0.05 → 0.01): in the learning phase (first 0.5 s) σ̂ gets
    closer to σ and the controller asks for more of the gravity torque it lacked.
    """
    _, path = recorded
    summary = tmp_path / 'whatif.json'
    run = subprocess.run([_exe('exosuit-replay'), str(path), '--param',
                          'estimator.gain_weight=0.01', '--window', '0.5', '--out',
                          str(tmp_path / 'replay'), '--summary-json', str(summary)],
                         env=_env(), capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert 'open loop' in run.stdout
    assert '(expected: the replay changed estimator.gain_weight=0.01)' in run.stdout
    report = json.loads(summary.read_text())
    assert not report['identical']
    assert report['sigma_error']['replayed'] < report['sigma_error']['recorded']
    assist = report['topics']['/assist_torque_cmd']['fields']['torque']
    assert assist['mean_difference'] > 0.0
    motor = report['topics']['/motor_torque_cmd']['fields']['torque']
    assert motor['mean_difference'] > 0.0
    replay_config = trial_metadata(read_bag(tmp_path / 'replay'))
    assert replay_config['controller_params'] == {'estimator.gain_weight': 0.01}


def test_a_replay_of_an_opensim_arm26_trial_judges_sigma_by_arm26(arm26_model, tmp_path):
    """
    A bag of ``opensim_arm26`` replays as recorded (no --plant: its samples are replayed).

    Its σ̂ error is against arm26's own σ, as the trial's summary has it, not the paper's arm
    (1.2368 against 1.2385 kg·m at 3 kg: the recorded σ̂ error would be 0.14 %, not ~1e-8).
    """
    config = replace(CONFIG, duration_s=0.3, deployment='in-process',
                     plant_model='opensim_arm26')
    trial = record_trial(config, tmp_path / 'arm26')
    summary = tmp_path / 'replay.json'
    run = subprocess.run([_exe('exosuit-replay'), str(tmp_path / 'arm26'), '--summary-json',
                          str(summary)], env=_env(), capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert 'plant: opensim_arm26, as recorded' in run.stdout
    report = json.loads(summary.read_text())
    assert report['identical'] and report['plant_model'] == 'opensim_arm26', report
    assert report['sigma_error']['recorded'] == pytest.approx(
        trial.summary.sigma_error_final, rel=1e-9, abs=1e-12)
    assert report['sigma_error']['replayed'] == report['sigma_error']['recorded']


def test_new_executables_are_installed_where_ros2_run_looks():
    for name in ('trial_recorder', 'trial_player', 'exosuit-replay', 'exosuit-sweep',
                 'exosuit-report'):
        assert os.access(_exe(name), os.X_OK), name
    assert Path(_exe('trial_recorder')).parent.name == 'exosuit_control'
