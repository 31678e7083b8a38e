# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The four nodes as separate processes, in lockstep at 1 kHz for 4 s, the way the trial runs them.

Each trial holds its own ROS domain; lockstep makes every figure deterministic, so these are
exact checks, not timing-dependent ones.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
from dataclasses import replace
import json
import os
from pathlib import Path
import select
import signal
import subprocess
import sys
import time

from ament_index_python.packages import get_package_prefix
from conftest import ament_prefix_path
from exosuit_control.control.estimators import EstimatorParams, MEASURED_RESET_TIME
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.trials import graph as trials_graph
from exosuit_control.trials import orphan_guard
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.graph import (
    dying_with_this_process,
    isolated_domain,
    NodeGraph,
    package_prefix,
)
from exosuit_control.trials.live import record_trial, run_trial
from exosuit_control.trials.metrics import rms
from exosuit_control.trials.summary import TrialSummary
from exosuit_sim.arm import ArmParams
from exosuit_sim.human import HumanParams
from exosuit_sim.sensors import SENSOR_PRESETS
import pytest
import table2

PAYLOADS = (0.0, 3.0, 5.0, 10.0)
_trials: dict[tuple[str, float, str, str], TrialSummary] = {}


def trial(controller: str, payload: float, estimator: str = 'least_squares',
          deployment: str = 'separate') -> TrialSummary:
    """
    Run (once per session) and return the summary of one 4 s trial at 1 kHz.

    ``separate``: every node its own process, as the tests of processes and of graph = offline
    loop need; ``in-process``: the same nodes and topics in the test's process, for what the
    estimators learn across payloads (the graph's bits are the offline loop's either way:
    test_nodes, and the separate trial below).
    """
    key = (controller, payload, estimator, deployment)
    if key not in _trials:
        _trials[key] = run_trial(TrialConfig(controller=controller, payload_kg=payload,
                                             estimator=estimator, deployment=deployment))
    return _trials[key]


def _gone(pid: int) -> bool:
    return not Path(f'/proc/{pid}').exists()


@pytest.mark.parametrize('controller', ['none', 'gc', 'agc'])
def test_trial_runs_every_step_and_stops_every_process(controller):
    s = trial(controller, 3.0)
    assert s.steps == 4000 and s.samples_observed == 4001
    assert s.missed_commands == 0
    assert s.run is not None
    assert set(s.run.exit_codes.values()) == {0}, (s.run.exit_codes, s.run.failure_logs)
    assert all(_gone(pid) for pid in s.run.pids.values())


def test_gc_cuts_rms_human_torque_by_more_than_90_percent():
    none, gc = trial('none', 3.0), trial('gc', 3.0)
    assert gc.rms_human_torque_nm < 0.1 * none.rms_human_torque_nm


@pytest.mark.parametrize('payload', PAYLOADS)
def test_default_estimator_learns_sigma(payload):
    s = trial('agc', payload, deployment='in-process')
    assert s.estimator == 'least_squares'
    assert s.sigma_error_at_1s < 0.05
    assert s.sigma_error_final < 0.02
    assert s.missed_commands == 0


@pytest.mark.parametrize('payload', PAYLOADS)
def test_gradient_estimator_stays_bounded_at_1khz(payload):
    s = trial('agc', payload, 'gradient', deployment='in-process')
    sigma = table2.sigma(payload)
    assert all(abs(v) < 10.0 for v in s.theta_hat_final)
    assert abs(s.sigma_hat_final - sigma) < sigma  # bounded and on the right side of 0
    assert s.max_tracking_error_rad < 0.5
    assert s.missed_commands == 0


def test_graph_trial_equals_the_offline_loop_exactly():
    """Same model, same order of operations: the processes must not change a single bit."""
    s = trial('agc', 3.0)
    expected = run_loop(LoopConfig(controller='agc', arm=ArmParams(payload_mass=3.0),
                                   human=HumanParams()))
    assert s.sigma_hat_final == expected.estimates[-1][2]
    human = [x.human_torque for x in expected.samples[1:]]
    assert s.rms_human_torque_nm == rms(human)


@pytest.mark.parametrize('controller, duration', [('agc', 2.0), ('gc', 2.0)])
def test_graph_trial_with_realistic_sensors_equals_the_offline_loop_exactly(controller, duration):
    """
    Check that a graph trial with realistic sensors equals the offline loop exactly.

    The sensor layer too: the same seed gives the same noise, filters and delays in the plant
    node as in the offline loop, so every estimate and every true sample is the same bits.
    """
    config = TrialConfig(controller=controller, payload_kg=3.0, duration_s=duration,
                         sensors='realistic', seed=11)
    result = record_trial(config)
    expected = run_loop(LoopConfig(controller=controller, arm=ArmParams(payload_mass=3.0),
                                   human=HumanParams(gravity_feedforward=False),
                                   duration=duration, sensors=SENSOR_PRESETS['realistic'],
                                   seed=11,
                                   # what the trial tells the controller of its sensors
                                   estimator_delay=SENSOR_PRESETS['realistic'].human_torque_delay,
                                   estimator_params=EstimatorParams(
                                       reset_time=MEASURED_RESET_TIME)))
    rec, dt_ns = result.recording, config.dt_ns
    assert result.summary.missed_commands == 0
    assert (result.summary.sensors, result.summary.sensor_seed) == ('realistic', 11)
    assert len(rec.joints) == len(expected.samples)
    for k, sample in enumerate(expected.samples):
        joint = rec.joints[k * dt_ns]  # the truth
        assert (joint.angle, joint.velocity, joint.assist_torque, joint.motor_torque) == (
            sample.angle, sample.velocity, sample.assist_torque, sample.motor_torque), k
        assert rec.human_torque[k * dt_ns] == sample.human_torque, k
        assert tuple(rec.estimates[k * dt_ns][:3]) == expected.estimates[k], k
    # The controller did see measurements, not the truth.
    assert sum(m.velocity != s.velocity for m, s in zip(expected.measurements,
                                                        expected.samples)) > len(rec.joints) // 2
    human = [x.human_torque for x in expected.samples[1:]]
    assert result.summary.rms_human_torque_nm == rms(human)


def _figures(summary: TrialSummary) -> TrialSummary:
    """
    Return ``summary`` without what depends on wall time or start-up.

    That is how it ran, the loop's speed, resent and stale commands (discovery races cost
    resends).
    """
    return replace(summary, run=None, lockstep_steps_per_s=0.0, resends=0, stale_commands=0)


def test_in_process_trial_equals_the_separate_process_trial_exactly():
    separate = trial('agc', 3.0)
    in_process = run_trial(TrialConfig(controller='agc', payload_kg=3.0,
                                       deployment='in-process'))
    assert in_process.run is not None
    assert in_process.missed_commands == 0 and in_process.run.exit_codes == {}
    assert _figures(in_process) == _figures(separate)
    assert set(in_process.run.processes) == {'in-process'}


def test_single_threaded_executor_and_a_shared_board_process_give_the_same_trial():
    """The other executor, and controller + transmission in one ``exosuit_suit`` process."""
    board = run_trial(TrialConfig(controller='agc', payload_kg=3.0, executor='single',
                                  deployment='board'))
    assert board.run is not None
    assert set(board.run.exit_codes) == {'arm_plant', 'agc_controller+cable_transmission',
                                         'metabolic_monitor'}
    assert set(board.run.exit_codes.values()) == {0}
    assert all(_gone(pid) for pid in board.run.pids.values())
    assert _figures(board) == _figures(trial('agc', 3.0))


def test_nice_lowers_the_priority_of_a_node_process():
    want = os.getpriority(os.PRIO_PROCESS, 0) + 3
    with isolated_domain() as domain, NodeGraph(domain) as graph:
        proc = graph.start('cable_transmission', node_args=['--nice', '3'])
        wait_while_running(proc.popen, lambda: os.getpriority(os.PRIO_PROCESS, proc.pid) == want,
                           30.0, 'the priority to be lowered', proc.log_tail)
        assert graph.stop() == {'cable_transmission': 0}


def test_a_domain_whose_holder_was_killed_cools_down_like_a_released_one(tmp_path, monkeypatch):
    """
    Check that a domain whose holder was killed cools down like a released one.

    Its processes' participants may still be in discovery data: not handed out while another id
    is free, and not lost either.
    """
    monkeypatch.setattr(trials_graph, '_LOCK_DIR', tmp_path)
    monkeypatch.setattr(trials_graph, '_MAX_DOMAIN', 2)
    (tmp_path / '1.lock').write_text('held by 12345\n')  # its holder died holding it
    with isolated_domain() as domain:
        assert domain == 2
        assert (tmp_path / '2.lock').read_text().startswith('held')
        with isolated_domain() as last:  # the only one left
            assert last == 1
    for lock in ('1.lock', '2.lock'):
        assert time.time() - float((tmp_path / lock).read_text()) < trials_graph._COOLDOWN


def _children(pid: int) -> list[int]:
    found = []
    for task in Path(f'/proc/{pid}/task').glob('*'):
        try:
            found += [int(c) for c in (task / 'children').read_text().split()]
        except OSError:
            pass
    return found


def wait_while_running(proc: subprocess.Popen, condition: Callable[[], bool], timeout: float,
                       what: str, details: Callable[[], object] = lambda: '') -> None:
    """
    Wait until ``condition()`` holds; fail if ``proc`` exits first, or after ``timeout`` s.

    Between two checks it waits on the process (which ends the wait as soon as it exits).
    """
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout} s waiting for {what}: {details()}')
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=0.05)
            pytest.fail(f'exited with status {proc.returncode} before {what}: {details()}')


def wait_gone(pidfds: dict[int, int], timeout: float) -> set[int]:
    """
    Wait up to ``timeout`` s for the processes behind ``pidfds`` to end; return those still alive.

    ``pidfds`` maps pid -> pidfd; the pids still running after ``timeout`` s are returned. A pidfd
    turns readable when its process ends, reaped or not.
    """
    poller = select.poll()
    running = {fd: pid for pid, fd in pidfds.items()}
    for fd in running:
        poller.register(fd, select.POLLIN)
    deadline = time.monotonic() + timeout
    while running:
        ready = poller.poll(max(0.0, deadline - time.monotonic()) * 1000)
        if not ready:
            break
        for fd, _ in ready:
            poller.unregister(fd)
            del running[fd]
    return set(running.values())


def _log(pid: int, node: str) -> bytes:
    """
    Return what process ``pid`` wrote so far if it is ``node``, else nothing.

    ``NodeGraph`` names each process's log after it.
    """
    with contextlib.suppress(OSError):
        log = Path(os.readlink(f'/proc/{pid}/fd/1'))
        if log.name == f'{node}.log':
            return log.read_bytes()
    return b''


def _output(proc: subprocess.Popen) -> tuple[bytes, bytes]:
    """Return what ``proc`` wrote, once stopped (killed if it still runs)."""
    if proc.poll() is None:
        proc.kill()
    return proc.communicate(timeout=30)


@contextlib.contextmanager
def trial_under_way() -> Iterator[tuple[subprocess.Popen, dict[int, int]]]:
    """
    Start an ``exosuit-trial`` of 600 s; yield it and its nodes once its plant is stepping.

    Yields the trial process and a pidfd of each of its four node processes (pid -> pidfd),
    opened while they are its unreaped children, so that they stay the same processes whatever
    happens to it.
    """
    prefix = package_prefix()
    assert prefix is not None, 'package not installed in the ROS layout (run scripts/bootstrap)'
    exe = prefix / 'lib' / 'exosuit_control' / 'exosuit-trial'
    env = os.environ.copy()
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)  # see graph.ros_environment
    env.pop('ROS_DOMAIN_ID', None)  # a free domain of its own, not this session's
    proc = subprocess.Popen([str(exe), '--controller', 'agc', '--payload', '3',
                             '--duration', '600'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    pidfds: dict[int, int] = {}
    try:
        wait_while_running(proc, lambda: len(_children(proc.pid)) >= 4, 60.0,
                           'the nodes to start', lambda: _output(proc))
        for pid in _children(proc.pid):
            pidfds[pid] = os.pidfd_open(pid)
        wait_while_running(proc, lambda: any(b'started:' in _log(pid, 'arm_plant')
                                             for pid in pidfds), 60.0,
                           'the plant to start stepping', lambda: _output(proc))
        yield proc, pidfds
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid, fd in pidfds.items():  # anything left behind by a failed test
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
            os.close(fd)


def echo_profile(node, topic: str):
    """
    Return the QoS `ros2 topic echo <topic>` subscribes with by default.

    That is ros2cli's ``choose_qos`` (jazzy, ``ros2topic/verb/echo.py``): the sensor-data
    preset (KEEP_LAST 5), reliable and transient-local only where every publisher offers it.
    """
    from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy

    infos = node.get_publishers_info_by_topic(topic)
    profile = QoSProfile(**{k: getattr(qos_profile_sensor_data, k)
                            for k in ('history', 'depth', 'reliability', 'durability')})
    if infos and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos):
        profile.reliability = ReliabilityPolicy.RELIABLE
    if infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                     for i in infos):
        profile.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return profile


ECHOED = {'/joint_states': 'sensor_msgs/msg/JointState',
          '/human_torque': 'geometry_msgs/msg/WrenchStamped',
          '/ground_truth/joint_states': 'sensor_msgs/msg/JointState',
          '/agc/estimate': 'sensor_msgs/msg/JointState',
          '/metabolic/energy': 'sensor_msgs/msg/JointState',
          '/metabolic/reserve_torque': 'geometry_msgs/msg/WrenchStamped'}
"""The loop's state topics a user echoes: the plant's samples and the derived streams."""


def test_trial_runs_on_ros_domain_id_when_it_is_set(context, executor, ros_domain):
    """
    Check that a trial runs on ROS_DOMAIN_ID when it is set.

    What a user watching with `ros2 topic echo` on ROS_DOMAIN_ID sees, on the plant's samples
    and on the derived streams (estimate, energy), when the trial has run for longer than a
    writer's history: current samples, none of the history, and no "message was lost" (issues 12
    and 21; transient-local derived streams gave a late echo their first sample 1.6 s old and
    2 to 7 lost).
    """
    from exosuit_control.ros import qos
    from exosuit_control.ros.conversions import stamp_to_ns
    from exosuit_control.ros.nodes.common import message_class
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.node import Node

    watcher = Node('watcher', context=context)
    executor.add_node(watcher)
    seen: dict[str, list[int]] = {t: [] for t in ECHOED}
    for topic, msgtype in ECHOED.items():
        watcher.create_subscription(
            message_class(msgtype), topic,
            lambda m, got=seen[topic]: got.append(stamp_to_ns(m.header.stamp)), qos.OBSERVE)
    exe = package_prefix() / 'lib' / 'exosuit_control' / 'exosuit-trial'
    env = {**os.environ, 'ROS_DOMAIN_ID': str(ros_domain)}
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    proc = subprocess.Popen([str(exe), '--duration', '600'], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, process_group=0)

    def spin_while(condition, what: str) -> None:
        deadline = time.monotonic() + 60
        while condition():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, what
            executor.spin_once(timeout_sec=0.05)

    try:
        spin_while(lambda: not all(seen.values()), 'no sample of the trial on ROS_DOMAIN_ID')
        # More samples gone by than a writer's history holds: a writer keeping history would
        # now hand a new reader old samples, and report the first ones, gone, as lost.
        spin_while(lambda: min(got[-1] for got in seen.values()) < 3 * qos.OBSERVER_DEPTH
                   * 10**6 // 2, 'the trial')
        newest_then = {topic: got[-1] for topic, got in seen.items()}
        echoed: dict[str, list[int]] = {t: [] for t in ECHOED}
        lost: dict[str, int] = dict.fromkeys(ECHOED, 0)
        for topic, msgtype in ECHOED.items():
            def lost_some(info, topic=topic) -> None:
                lost[topic] += info.total_count_change
            watcher.create_subscription(
                message_class(msgtype), topic,
                lambda m, got=echoed[topic]: got.append(stamp_to_ns(m.header.stamp)),
                echo_profile(watcher, topic),
                event_callbacks=SubscriptionEventCallbacks(message_lost=lost_some))
        spin_while(lambda: min(len(got) for got in echoed.values()) < 50,
                   'ros2 topic echo to print 50 samples of each topic')
        print('first echoed, ms after the newest sample seen when it subscribed:',
              {t: (got[0] - newest_then[t]) / 1e6 for t, got in echoed.items()})
        assert not any(lost.values()), f'messages reported lost to a new echo: {lost}'
        # Current, not history: what the writer sends after matching the echo, newer than
        # anything it had sent before the echo subscribed (an `--once` prints the first).
        assert all(echoed[t][0] > newest_then[t] for t in ECHOED), (echoed, newest_then)
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
        assert proc.returncode == 130
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    bad = subprocess.run([str(exe)], env={**env, 'ROS_DOMAIN_ID': '300'}, capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2
    assert 'ROS_DOMAIN_ID must be an integer within [0, 232], got' in bad.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_interrupted_trial_leaves_no_process_behind(sig):
    with trial_under_way() as (proc, nodes):
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert b'all nodes stopped' in err
        assert all(_gone(pid) for pid in nodes)


def test_killed_trial_leaves_no_process_behind():
    """SIGKILL: the trial stops nothing; each node gets SIGTERM from the kernel and stops."""
    with trial_under_way() as (proc, nodes):
        proc.kill()
        proc.communicate(timeout=60)
        assert proc.returncode == -signal.SIGKILL
        assert wait_gone(nodes, 30.0) == set()


_GET_PDEATHSIG = ('import ctypes, sys; n = ctypes.c_int(); '
                  'ctypes.CDLL(None).prctl(2, ctypes.byref(n)); print(n.value)')  # PR_GET_...


def test_a_guarded_command_runs_with_the_death_signal_asked_for():
    """The request survives the exec into the command."""
    cmd = dying_with_this_process([sys.executable, '-S', '-c', _GET_PDEATHSIG])
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) == signal.SIGTERM


def test_a_guarded_command_does_not_start_once_its_parent_is_gone(tmp_path):
    """
    Check that a guarded command does not start once its parent is gone.

    The race with a parent that died before the request: the guard's parent is no longer the one
    it was given (here it never was), so it exits without running the command.
    """
    marker = tmp_path / 'ran'
    cmd = [sys.executable, '-S', orphan_guard.__file__, str(os.getppid()), '--',
           'touch', str(marker)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    assert done.returncode == orphan_guard.EXIT_ORPHANED, done.stderr
    assert 'is gone' in done.stderr
    assert not marker.exists()


def test_nodes_are_installed_where_ros2_run_looks():
    prefix = package_prefix()
    assert prefix is not None
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'exosuit_control').is_file()
    assert (prefix / 'share' / 'exosuit_control' / 'package.xml').is_file()
    for exe in ('arm_plant', 'agc_controller', 'cable_transmission', 'metabolic_monitor',
                'exosuit_suit', 'exosuit-trial'):
        assert os.access(prefix / 'lib' / 'exosuit_control' / exe, os.X_OK), exe
    for node in ('arm_plant', 'agc_controller', 'cable_transmission', 'metabolic_monitor'):
        assert (prefix / 'share' / 'exosuit_control' / 'config' / f'{node}.yaml').is_file()
    # ros2 run asks the ament index for the prefix: it must find this one.
    assert Path(get_package_prefix('exosuit_control')) == prefix


def test_every_node_process_gets_the_suits_dds_profile_unless_the_user_names_one(tmp_path):
    """
    Check that every node process gets the suit's DDS profile unless the user names one.

    The packaged Fast DDS profile (a 5 s participant lease: a killed node's endpoints go in
    seconds, not 20 s) reaches every node process; a user's own profile wins.
    """
    import xml.etree.ElementTree as ElementTree

    from exosuit_control.ros import dds
    from exosuit_control.trials.graph import ros_environment

    env = ros_environment(7, base={})
    profile = Path(env['FASTRTPS_DEFAULT_PROFILES_FILE'])
    assert profile == dds.PROFILE and profile.is_file()
    ns = {'f': 'http://www.eprosima.com'}
    lease = ElementTree.parse(profile).find('.//f:leaseDuration/f:sec', ns)
    assert lease is not None and int(lease.text or 0) == 5
    own = str(tmp_path / 'mine.xml')
    for name in dds.PROFILE_VARIABLES:
        env = ros_environment(7, base={name: own})
        assert [v for v in dds.PROFILE_VARIABLES if v in env] == [name] and env[name] == own
    result = subprocess.run(  # an installed node process sets it for itself too
        [sys.executable, '-c', 'import os; from exosuit_control.ros.nodes.runner import init; '
         'init([]); print(os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])'],
        env={k: v for k, v in ros_environment(7).items() if k not in dds.PROFILE_VARIABLES},
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert Path(result.stdout.strip()) == dds.PROFILE


def test_the_suite_puts_a_prefix_holding_the_package_first_and_keeps_the_others(tmp_path):
    venv, other = tmp_path / 'venv', tmp_path / 'other'
    index = venv / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'exosuit_control').touch()
    workspace = os.pathsep.join(['/ws/install/exosuit_control', '/opt/ros/jazzy'])
    assert ament_prefix_path(None, str(venv)) == str(venv)
    assert ament_prefix_path(workspace, str(venv)) == os.pathsep.join([str(venv), workspace])
    assert ament_prefix_path(os.pathsep.join(['/a', str(venv)]), str(venv)) == os.pathsep.join(
        [str(venv), '/a'])
    # A prefix without the package (a colcon workspace's interpreter): left as sourced.
    assert ament_prefix_path(workspace, str(other)) == workspace
    assert ament_prefix_path(None, str(other)) is None


@pytest.mark.parametrize('start,end', [(3.0, 10.0), (10.0, 0.0)])
def test_payload_change_mid_trial(start, end):
    """
    The paper claims adaptation to changing loads; here the load changes at t = 1.5 s.

    In-process and 3 s (the step, and the second after it that the summary judges): the step
    goes through the same nodes and topics; separate processes are the other tests' concern.
    """
    for controller in ('gc', 'agc'):
        s = run_trial(TrialConfig(controller=controller, payload_kg=start, duration_s=3.0,
                                  deployment='in-process', payload_step=(1.5, end)))
        step = s.payload_step
        assert step is not None and s.missed_commands == 0
        assert step.sigma_true_after == pytest.approx(table2.sigma(end), rel=1e-12)
        if controller == 'agc':  # not told: it must learn the new σ
            assert step.sigma_error_1s_after < 0.05
        else:  # told: nothing for the human to absorb
            assert step.peak_human_torque_1s_after_nm < 0.1


def test_two_arms_side_by_side_on_one_domain(ros_domain, tmp_path):
    """
    Check that two arms run side by side on one domain.

    A bilateral suit: two complete graphs under /left_arm and /right_arm on one domain, each with
    its own payload; no crosstalk (each learns its own σ, no rival trips, no step lost).
    """
    exe = package_prefix() / 'lib' / 'exosuit_control' / 'exosuit-trial'
    env = {**os.environ, 'ROS_DOMAIN_ID': str(ros_domain)}
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    arms = {'left_arm': 3.0, 'right_arm': 10.0}
    procs = {arm: subprocess.Popen(
        [str(exe), '--namespace', f'/{arm}', '--payload', str(payload), '--duration', '2',
         '--summary-json', str(tmp_path / f'{arm}.json')],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, process_group=0)
        for arm, payload in arms.items()}
    try:
        for arm, proc in procs.items():
            out, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, (arm, err[-3000:])
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    for arm, payload in arms.items():
        summary = TrialSummary.from_json(json.loads((tmp_path / f'{arm}.json').read_text()))
        assert summary.sigma_true == pytest.approx(table2.sigma(payload), rel=1e-12)
        assert summary.sigma_error_final < 0.02, (arm, summary.sigma_hat_final)
        assert summary.missed_commands == 0 and summary.rms_human_torque_nm < 0.5, arm
