# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
STOP on a live lockstep graph through the console's HTTP API, as a script with ``curl`` does it.

STOP has two paths, the cable transmission's ``estop`` and the motor stage's ``motor.stop``
(``console.stop``): ``POST /api/stop`` answers 200 only when both confirmed, 503 naming the one
that did not (the other latched all the same); the console retries that one until it confirms;
a release is 200 only when both confirmed, else STOP is set again everywhere. Each test
attacks one path (SIGSTOP, SIGKILL, a parameter flood) and checks the status code and the motor
torque the plant applied (``/ground_truth/joint_states`` τ_m) on every sample from the latch to
the release; each is an entry of the fault catalogue. One graph serves the module: every test
leaves it released and assisting.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
import json
import signal
import threading
from typing import Any
import urllib.request

from exosuit_control.trials.config import node_parameters, TrialConfig, TrialError
from exosuit_control.trials.live import LiveTrial
from faultkit import tried
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from test_console import request

STOP_DEADLINE = 5.0
"""s the console waits for each path (its ``stop_deadline``): long enough that both answer on a
loaded machine (at a load of 16 on two cores 2 s was not), as a 503 must mean a path failed."""
CONFIG = TrialConfig(controller='agc', payload_kg=3.0, duration_s=900.0,
                     plant={'command_timeout': 0.1})
"""A trial longer than the module; the plant steps with zero 0.1 s after a missing command
(its own timeout), so a stopped transmission leaves the loop stepping."""


class Console:
    """The trial and its console, with the token: what an operator's script has."""

    def __init__(self, trial: LiveTrial) -> None:
        self.trial = trial
        assert trial.console_url is not None
        self.base, self.token = trial.console_url.split('?token=')
        self.process = next(p for p in trial.graph.processes if p.name == 'exosuit_console')

    def post(self, path: str) -> tuple[int, dict[str, Any]]:
        """POST /api/<path> with the bearer token, the graph spun meanwhile: (status, JSON)."""
        return self.post_json(path, {})

    def post_json(self, path: str, body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
        """POST ``body`` to /api/<path> as ``post`` does."""
        answer: list[tuple[int, dict[str, Any]]] = []
        sender = threading.Thread(target=lambda: answer.append(request(
            f'{self.base}api/{path}', body,
            headers={'Authorization': f'Bearer {self.token}'})))
        sender.start()
        self.trial.spin_until(lambda: bool(answer), f'the console to answer {path}',
                              timeout=60.0)
        sender.join()
        return answer[0]

    def paths(self) -> dict[str, str]:
        """Each STOP path's state as the page shows it."""
        with urllib.request.urlopen(f'{self.base}api/state', timeout=30) as answer:
            state = json.loads(answer.read())
        return {node: path['state'] for node, path in state['stop_paths'].items()}

    def wait_paths(self, wanted: dict[str, str], what: str) -> None:
        got: list[dict[str, str]] = []

        def there() -> bool:
            got[:] = [self.paths()]
            return got[0] == wanted
        try:
            deadline_spin(self.trial, there, what, timeout=120.0)
        except TrialError as error:
            raise AssertionError(f'{error}; the page shows {got}; the console logged:\n'
                                 f'{self.log()[-3000:]}') from None

    def log(self) -> str:
        return self.process.log_tail(400)


def deadline_spin(trial: LiveTrial, condition: Callable[[], bool], what: str,
                  timeout: float = 60.0) -> None:
    """Spin the trial until ``condition``, looked at every 0.2 s (it may ask the console)."""
    import time
    next_look = [0.0]

    def look() -> bool:
        if time.monotonic() < next_look[0]:
            return False
        next_look[0] = time.monotonic() + 0.2
        return condition()
    trial.spin_until(look, what, timeout=timeout)


def process(trial: LiveTrial, name: str) -> Any:
    return [p for p in trial.graph.processes if p.name == name][-1]


@pytest.fixture(scope='module')
def console() -> Iterator[Console]:
    with LiveTrial(CONFIG, console={'port': 0, 'stop_deadline': STOP_DEADLINE}) as trial:
        trial.start()
        yield Console(trial)
        trial.stop()


def torques_after(trial: LiveTrial, after: int) -> list[float]:
    """τ_m the plant applied over each sample's step, of every sample stamped after ``after``."""
    joints = trial.recording.joints
    return [joints[stamp].motor_torque for stamp in sorted(joints) if stamp > after]


def newest(trial: LiveTrial) -> int:
    return max(trial.recording.joints, default=-1)


def assisting(trial: LiveTrial, what: str) -> None:
    """Wait until the plant applies motor torque again (a sample after now)."""
    since = newest(trial)
    trial.spin_until(lambda: any(t > 0.0 for t in torques_after(trial, since)), what,
                     timeout=60.0)


def plant_latch(trial: LiveTrial) -> int:
    """Wait for the plant to report its STOP latched; the stamp after which τ_m is zero."""
    trial.spin_until(lambda: trial.status('arm_plant').get('motor stop') == 'true'
                     and 'motor stop after stamp' in trial.status('arm_plant'),
                     'the motor stage to report STOP latched', timeout=30.0)
    return int(trial.status('arm_plant')['motor stop after stamp'])


def steps_past(trial: LiveTrial, after: int, steps: int) -> None:
    trial.spin_until(lambda: newest(trial) > after + steps * CONFIG.dt_ns,
                     f'the loop to run {steps} steps on', timeout=60.0)


def held_at_zero(trial: LiveTrial, after: int, steps: int = 300) -> int:
    """Run ``steps`` more steps; assert τ_m 0 on every sample after ``after``; how many."""
    steps_past(trial, newest(trial), steps)
    held = torques_after(trial, after)
    assert held and all(t == 0.0 for t in held), [t for t in held if t != 0.0][:5]
    return len(held)


def cable_reports_stop(trial: LiveTrial, stamp: bool = False) -> None:
    """
    Wait for the cable to report STOP latched.

    With ``stamp`` also the newest sample it had then (a cable that latched before its first
    sample, restarted, has none to report).
    """
    trial.spin_until(lambda: trial.status('cable_transmission').get('estop') == 'true'
                     and (not stamp or 'estop_after_stamp' in trial.status('cable_transmission')),
                     'the cable to report STOP', timeout=60.0)


@contextlib.contextmanager
def stopped(trial: LiveTrial, name: str) -> Iterator[Any]:
    """``name``'s process SIGSTOPped (not answering anything) until the block ends."""
    proc = process(trial, name)
    proc.signal(signal.SIGSTOP)
    try:
        yield proc
    finally:
        proc.signal(signal.SIGCONT)


def ready(console: Console) -> LiveTrial:
    """Return the trial assisting, released first if an earlier test left STOP latched."""
    if set(console.paths().values()) - {'released', None}:
        console.post('release')
    assisting(console.trial, 'the trial to assist')
    return console.trial


def cable_latch(trial: LiveTrial) -> int:
    """Wait for the cable to report STOP latched; the stamp after which τ_m is zero."""
    cable_reports_stop(trial, stamp=True)
    # The cable answers zero for every sample after this one; the plant applies an answer over
    # the next step, so τ_m is zero from the sample after the next on.
    return int(trial.status('cable_transmission')['estop_after_stamp']) + CONFIG.dt_ns


def released_and_assisting(console: Console) -> None:
    status, answer = console.post('release')
    assert status == 200 and answer['ok'], (status, answer)
    console.wait_paths({'cable_transmission': 'released', 'arm_plant': 'released'},
                       'both paths released')
    assisting(console.trial, 'assistance to resume after the release')


def test_stop_with_both_paths_there_is_200_both_latched_and_release_200_resumes(console):
    trial = ready(console)
    status, answer = console.post('stop')
    assert status == 200 and answer['ok'], (status, answer)
    assert {n: p['state'] for n, p in answer['paths'].items()} == {
        'cable_transmission': 'latched', 'arm_plant': 'latched'}
    after = plant_latch(trial)
    cable_reports_stop(trial)
    held_at_zero(trial, after)
    console.wait_paths({'cable_transmission': 'latched', 'arm_plant': 'latched'},
                       'the page to show both latched')
    released_and_assisting(console)


def test_stop_with_the_transmission_sigstopped_is_503_the_motor_stage_holds_and_retry_latches(
        console):
    """The issue's acceptance: ``curl --fail`` fails, τ_m is 0 on every sample till release."""
    trial = ready(console)
    with tried('STOP with the transmission SIGSTOPped: HTTP 503 naming it, the motor stage '
               'latched (motor torque 0 on every sample until released), the transmission '
               'latched by the retry after SIGCONT'):
        with stopped(trial, 'cable_transmission'):
            status, answer = console.post('stop')
            assert status == 503 and not answer['ok'], (status, answer)  # curl --fail: exit 22
            assert 'cable_transmission estop' in answer['reason'], answer['reason']
            assert 'latched: arm_plant motor.stop' in answer['reason'], answer['reason']
            after = plant_latch(trial)
            assert console.paths() == {'cable_transmission': 'not reached',
                                       'arm_plant': 'latched'}
            steps_past(trial, after, 20)  # the plant steps on its own timeout, with zero
            # Its first attempt given up before SIGCONT (its own deadline ends a moment after
            # the HTTP answer's): the retry is what latches it, not a late answer to the first.
            deadline_spin(trial, lambda: (
                'STOP attempt 1 on cable_transmission estop not confirmed' in console.log()),
                'the first attempt given up')
        # SIGCONT: the transmission serves the STOP it was sent; the retry is confirmed.
        console.wait_paths({'cable_transmission': 'latched', 'arm_plant': 'latched'},
                           'the retry to latch the transmission')
        cable_reports_stop(trial)
        assert 'STOP confirmed by cable_transmission estop (attempt' in console.log()
        held = held_at_zero(trial, after)
        print(f'STOP with the transmission SIGSTOPped: HTTP {status}; {held} samples after '
              'the latch, all with motor torque 0')
        released_and_assisting(console)


def test_stop_with_the_transmission_killed_is_503_and_its_restart_is_latched_by_the_retry(
        console):
    trial = ready(console)
    with tried('STOP with the transmission killed: HTTP 503 naming it, the motor stage '
               'latched (motor torque 0), the restarted transmission latched by the retry'):
        cable = process(trial, 'cable_transmission')
        trial.may_exit.add(cable.name)
        trial.rivals_expected = True  # the killed writer's ghost beside the new one's
        cable.signal(signal.SIGKILL)
        trial.spin_until(lambda: not cable.alive(), 'the transmission to die', timeout=30.0)
        status, answer = console.post('stop')
        assert status == 503 and 'cable_transmission estop' in answer['reason'], answer
        after = plant_latch(trial)
        steps_past(trial, after, 20)
        # A new transmission starts with estop false: the console's retry latches it.
        trial.graph.start('cable_transmission', node_parameters(CONFIG)['cable_transmission'])
        console.wait_paths({'cable_transmission': 'latched', 'arm_plant': 'latched'},
                           'the retry to latch the restarted transmission')
        cable_reports_stop(trial)
        held_at_zero(trial, after, 200)
        released_and_assisting(console)
        trial.rivals_expected = False


class Flood:
    """A client sending ``rate`` parameter sets a second to a node (not STOP: a tuning flood)."""

    def __init__(self, trial: LiveTrial, node: str, name: str, values: tuple[float, float],
                 rate: float = 1000.0) -> None:
        self.node = Node('stop_test_flood', context=trial.context)
        self.client = self.node.create_client(SetParameters, f'{node}/set_parameters')
        self.requests = [SetParameters.Request(parameters=[
            Parameter(name, value=v).to_parameter_msg()]) for v in values]
        self.sent = 0
        self.timer = self.node.create_timer(0.005, self._send)
        self.per_tick = max(1, round(rate * 0.005))
        trial.executor.add_node(self.node)
        self.trial = trial

    def _send(self) -> None:
        for _ in range(self.per_tick):
            future = self.client.call_async(self.requests[self.sent % 2])
            self.client.remove_pending_request(future)  # answers not kept
            self.sent += 1

    def close(self) -> None:
        self.trial.executor.remove_node(self.node)
        self.node.destroy_node()


@pytest.mark.parametrize('node, name, values', [
    ('cable_transmission', 'slack_tolerance', (50.0, 50.5)),
    ('arm_plant', 'resend_period', (0.05, 0.06)),
])
def test_stop_through_a_parameter_flood(console, node, name, values):
    """
    A flood fills the node's door (others are refused); a STOP is let through it.

    The STOP still waits its turn in the node's request queue behind the flood: on a loaded
    machine that can be longer than the deadline, and the answer is then 503 naming the
    flooded node, the other path latched, until the retry is confirmed.
    """
    trial = ready(console)
    holder = 'arm_plant' if node == 'cable_transmission' else 'cable_transmission'
    label = {'cable_transmission': 'the transmission', 'arm_plant': "the plant's services"}
    with tried(f'STOP with {label[node]} flooded with parameter sets (1000/s): HTTP 200, or '
               '503 naming it when the flood holds its answer past the deadline; motor torque '
               '0 until released, both latched'):
        refused = int(trial.status(node).get('parameter_requests_refused', 0))
        flood = Flood(trial, node, name, values)
        try:
            trial.spin_until(lambda: int(trial.status(node).get('parameter_requests_refused', 0))
                             > refused + 100, f'{node} to refuse the flood', timeout=30.0)
            status, answer = console.post('stop')
            assert status in (200, 503), (status, answer)
            if status == 503:  # late behind the flood, never refused by the door
                assert answer['reason'].startswith(f'STOP not confirmed by {node} '), answer
                assert 'no answer within' in answer['reason'].split(';')[0], answer
            assert answer['paths'][holder]['state'] == 'latched', answer
            after = plant_latch(trial) if holder == 'arm_plant' else cable_latch(trial)
            held_at_zero(trial, after, 200)
        finally:
            flood.close()
        console.wait_paths({'cable_transmission': 'latched', 'arm_plant': 'latched'},
                           'both paths latched')
        held_at_zero(trial, after, 50)
        print(f'STOP through a flood of {flood.sent} sets on {node}: HTTP {status}')
        released_and_assisting(console)


def test_stop_with_the_plant_sigstopped_is_503_and_the_transmission_holds(console):
    trial = ready(console)
    with tried("STOP with the plant's services blocked (its process SIGSTOPped): HTTP 503 "
               'naming it, the transmission latched (motor torque 0 on every sample after)'):
        with stopped(trial, 'arm_plant'):
            status, answer = console.post('stop')
            assert status == 503 and 'arm_plant motor.stop' in answer['reason'], answer
            assert 'latched: cable_transmission estop' in answer['reason'], answer['reason']
            assert console.paths()['arm_plant'] == 'not reached'
        after = cable_latch(trial)
        console.wait_paths({'cable_transmission': 'latched', 'arm_plant': 'latched'},
                           'the retry to latch the motor stage')
        held_at_zero(trial, after)
        released_and_assisting(console)


def test_a_release_with_the_transmission_unreachable_is_503_and_leaves_both_latched(console):
    trial = ready(console)
    status, _ = console.post('stop')
    assert status == 200
    after = plant_latch(trial)
    with tried('release with the transmission unreachable (SIGSTOPped): HTTP 503, STOP set '
               'again on the motor stage, motor torque 0, the transmission latched again '
               'after SIGCONT'):
        with stopped(trial, 'cable_transmission'):
            status, answer = console.post('release')
            assert status == 503 and not answer['ok'], (status, answer)
            assert 'release not confirmed by cable_transmission estop' in answer['reason']
            assert 'latched: arm_plant motor.stop' in answer['reason'], answer['reason']
            steps_past(trial, newest(trial), 20)
        console.wait_paths({'cable_transmission': 'latched', 'arm_plant': 'latched'},
                           'the transmission latched again after SIGCONT')
        cable_reports_stop(trial)
        assert trial.status('arm_plant').get('motor stop') == 'true'
        held_at_zero(trial, after)
        released_and_assisting(console)


def test_only_the_token_holder_releases_through_the_console(console):
    """Without the token, or through the parameter endpoint: refused, both paths latched."""
    trial = ready(console)
    status, _ = console.post('stop')
    assert status == 200
    after = plant_latch(trial)
    for name, headers in (('without the token', {}),
                          ('with a wrong token', {'Authorization': 'Bearer ' + 'x' * 32})):
        with tried(f'console: release STOP on both paths {name}: HTTP 403, both latched, '
                   'motor torque 0'):
            status, answer = request(f'{console.base}api/release', headers=headers)
            assert status == 403 and 'token' in answer['reason'], (status, answer)
            held_at_zero(trial, after, 50)
            assert set(console.paths().values()) == {'latched'}
    for node, name in (('arm_plant', 'motor.stop'), ('cable_transmission', 'estop')):
        with tried(f'console: {node} {name} false through the parameter endpoint: refused, '
                   'both latched, motor torque 0'):
            status, answer = console.post_json('param', {'node': node, 'name': name,
                                                         'value': False})
            assert not answer['ok'] and 'own endpoints' in answer['reason'], (status, answer)
            held_at_zero(trial, after, 50)
            assert set(console.paths().values()) == {'latched'}
    released_and_assisting(console)
