"""The four nodes as separate processes, in lockstep at 1 kHz for 4 s, the way the trial runs them.

Each trial holds its own ROS domain; lockstep makes every figure deterministic, so these are
exact checks, not timing-dependent ones.
"""

from __future__ import annotations

from dataclasses import replace
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from exosuit_control.control.offline import LoopConfig, run_loop
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.graph import isolated_domain, NodeGraph, package_prefix
from exosuit_control.trials.live import run_trial
from exosuit_control.trials.metrics import rms
from exosuit_control.trials.summary import TrialSummary
from exosuit_sim.arm import ArmParams
from exosuit_sim.human import HumanParams

PAYLOADS = (0.0, 3.0, 5.0, 10.0)
_trials: dict[tuple[str, float, str], TrialSummary] = {}


def trial(controller: str, payload: float, estimator: str = 'least_squares') -> TrialSummary:
    """Run (once per session) and return the summary of one 4 s trial at 1 kHz."""
    key = (controller, payload, estimator)
    if key not in _trials:
        _trials[key] = run_trial(TrialConfig(controller=controller, payload_kg=payload,
                                             estimator=estimator))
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
    s = trial('agc', payload)
    assert s.estimator == 'least_squares'
    assert s.sigma_error_at_1s < 0.05
    assert s.sigma_error_final < 0.02
    assert s.missed_commands == 0


@pytest.mark.parametrize('payload', PAYLOADS)
def test_gradient_estimator_stays_bounded_at_1khz(payload):
    s = trial('agc', payload, 'gradient')
    sigma = ArmParams(payload_mass=payload).sigma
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


def _figures(summary: TrialSummary) -> TrialSummary:
    """Without what depends on wall time or start-up (discovery races cost resends): how it ran,
    the loop's speed, resent and stale commands."""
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
        deadline = time.monotonic() + 30
        while os.getpriority(os.PRIO_PROCESS, proc.pid) != want:  # set after parsing options
            assert proc.alive(), proc.log_tail()
            assert time.monotonic() < deadline, 'priority never lowered'
            time.sleep(0.05)
        assert graph.stop() == {'cable_transmission': 0}


def _children(pid: int) -> list[int]:
    found = []
    for task in Path(f'/proc/{pid}/task').glob('*'):
        try:
            found += [int(c) for c in (task / 'children').read_text().split()]
        except OSError:
            pass
    return found


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_interrupted_trial_leaves_no_process_behind(sig):
    prefix = package_prefix()
    assert prefix is not None, 'package not installed in the ROS layout (run scripts/bootstrap)'
    exe = prefix / 'lib' / 'exosuit_control' / 'exosuit-trial'
    env = os.environ.copy()
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)  # see graph.ros_environment
    proc = subprocess.Popen([str(exe), '--controller', 'agc', '--payload', '3',
                             '--duration', '600'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        deadline = time.monotonic() + 60
        while len(_children(proc.pid)) < 4:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, 'nodes did not start'
            time.sleep(0.05)
        nodes = _children(proc.pid)
        time.sleep(1.0)  # let it get into the trial proper
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert b'all nodes stopped' in err
        assert all(_gone(pid) for pid in nodes)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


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
    assert sys.prefix


@pytest.mark.parametrize('start,end', [(3.0, 10.0), (10.0, 0.0)])
def test_payload_change_mid_trial(start, end):
    """The paper claims adaptation to changing loads; here the load changes at t = 1.5 s."""
    for controller in ('gc', 'agc'):
        s = run_trial(TrialConfig(controller=controller, payload_kg=start,
                                  payload_step=(1.5, end)))
        step = s.payload_step
        assert step is not None and s.missed_commands == 0
        assert step.sigma_true_after == ArmParams(payload_mass=end).sigma
        if controller == 'agc':  # not told: it must learn the new σ
            assert step.sigma_error_1s_after < 0.05
        else:  # told: nothing for the human to absorb
            assert step.peak_human_torque_1s_after_nm < 0.1
