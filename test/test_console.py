# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The operator console in a real browser: headless Chromium on a running lockstep trial.

Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs them) through selenium. The
page must show the trial's values live (checked against what the trial's observer recorded),
steer the nodes through their own parameter services (the nodes' parameters change; a refusal's
reason is shown), record a bag, stop the trial, and its STOP must hold ``/motor_torque_cmd`` at
zero until released. Without the token, from another origin, or from a stale page, nothing may
be changed: each such attack is counted in the fault catalogue (``faultkit.tried``).

``EXOSUIT_WRITE_FIGURES=1`` writes the screenshots into docs/figures/ (the README shows them).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterator
import concurrent.futures
import contextlib
import json
import os
from pathlib import Path
import queue
import shutil
import signal
import tempfile
import threading
import time
from typing import Any
import urllib.error
import urllib.request

from exosuit_control.control.supervision import WatchdogSettings
from exosuit_control.data.bags import decode, read_bag
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import stamp_to_ns
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.live import LiveTrial
from exosuit_sim.energy import ENERGY_NAMES
from faultkit import tried
from geometry_msgs.msg import WrenchStamped
import pytest
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path('/usr/bin/chromium')
CHROMEDRIVER = Path('/usr/bin/chromedriver')
CHROMIUM_FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
                  '--no-first-run', '--disable-background-networking',
                  '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage',
                  '--window-size=1500,1250')
"""Without the background-networking flags Chromium stalls on the closed network."""
STOP_PATHS_SHOWN = (('cable_transmission', 'the cable transmission'),
                    ('arm_plant', 'the motor stage'))
"""STOP's paths as the page names them (``console.stop.STOP_PATHS``)."""
DURATION = 30.0
"""Sim seconds of the trial: long enough that it still runs after every control was tried."""


def chromium_or_fail() -> None:
    """
    Skip the test, or fail it in CI, without Debian's chromium and chromium-driver.

    The browser test needs Debian's chromium and chromium-driver; in CI their absence fails.
    """
    if CHROMIUM.exists() and CHROMEDRIVER.exists():
        return
    reason = (f'{CHROMIUM} and {CHROMEDRIVER} are needed (apt-get install chromium '
              'chromium-driver; .ci/run installs them)')
    if os.environ.get('CI') == 'true':
        pytest.fail(reason, pytrace=False)
    pytest.skip(reason)


@contextlib.contextmanager
def chromium() -> Iterator[Any]:
    """Yield a headless Chromium under chromedriver, with a fresh profile; quit afterwards."""
    chromium_or_fail()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix='exosuit-chromium-')
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in (*CHROMIUM_FLAGS, f'--user-data-dir={profile}'):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(executable_path=str(CHROMEDRIVER)),
                              options=options)
    driver.set_script_timeout(60)
    driver.set_page_load_timeout(120)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


class Probe(Node):
    """
    What the test itself sees of the graph, not through the console.

    Every motor command, and the nodes' parameters through their own services.
    """

    def __init__(self, context: Any, namespace: str = '') -> None:
        super().__init__('console_test_probe', context=context, namespace=namespace or None)
        self.commands: list[tuple[int, float]] = []
        self.create_subscription(WrenchStamped, 'motor_torque_cmd', self._on_command,
                                 qos.COMMAND)
        self.clients_ = {n: AsyncParameterClient(self, n)
                         for n in ('arm_plant', 'agc_controller', 'cable_transmission')}

    def _on_command(self, msg: WrenchStamped) -> None:
        self.commands.append((stamp_to_ns(msg.header.stamp), msg.wrench.torque.z))


class Spinner:
    """
    The trial's executor, spun in a thread while the browser is driven from the test's.

    Jobs (service calls) run in that thread.
    """

    def __init__(self, trial: LiveTrial) -> None:
        self.trial = trial
        self.jobs: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self.done = threading.Event()
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _condition(self) -> bool:
        while not self.jobs.empty():
            self.jobs.get()()
        return self.done.is_set()

    def _run(self) -> None:
        try:
            self.trial.spin_until(self._condition, 'the browser test', timeout=900)
        except BaseException as exc:  # reported by the test thread
            self.error = exc

    def __enter__(self) -> Spinner:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.done.set()
        self.thread.join(timeout=30)

    def call(self, job: Callable[[], Any], timeout: float = 10.0) -> Any:
        """``job()`` in the spinning thread; an rclpy future it returns is waited for."""
        result: concurrent.futures.Future[Any] = concurrent.futures.Future()
        self.jobs.put(lambda: result.set_result(job()))
        value = result.result(timeout=timeout)
        if hasattr(value, 'done') and hasattr(value, 'result'):  # an rclpy future
            deadline = time.monotonic() + timeout
            while not value.done():
                assert self.error is None, self.error
                assert time.monotonic() < deadline, 'no answer from a parameter service'
                time.sleep(0.01)
            value = value.result()
        return value


def parameter(spinner: Spinner, probe: Probe, node: str, name: str) -> Any:
    response = spinner.call(lambda: probe.clients_[node].get_parameters([name]))
    from rclpy.parameter import parameter_value_to_python
    return parameter_value_to_python(response.values[0])


def wait_for(condition: Callable[[], Any], what: str, timeout: float = 30.0) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout} s waiting for {what}')
        time.sleep(0.05)


def request(url: str, body: dict[str, Any] | None = None,
            headers: dict[str, str] | None = None) -> tuple[int, dict[str, Any]]:
    """POST ``body`` (JSON) to ``url``; (status, JSON answer)."""
    req = urllib.request.Request(url, data=json.dumps(body or {}).encode(), method='POST',
                                 headers={'Content-Type': 'application/json', **(headers or {})})
    try:
        with urllib.request.urlopen(req, timeout=30) as answer:
            return answer.status, json.loads(answer.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read() or b'{}')


def websocket_status(url: str, origin: str) -> int:
    """Return the HTTP status a WebSocket handshake from ``origin`` gets (101: accepted)."""
    import aiohttp

    async def connect() -> int:
        async with aiohttp.ClientSession() as session:
            try:
                async with session.ws_connect(url, origin=origin) as ws:
                    await ws.close()
                    return 101
            except aiohttp.WSServerHandshakeError as error:
                return error.status
    return asyncio.run(connect())


def text(driver: Any, element_id: str) -> str:
    return str(driver.find_element('id', element_id).text)


def value_of(driver: Any, key: str) -> tuple[float, float] | None:
    """(stamp s, value) the page shows for ``key`` (its full-precision data attributes)."""
    got = driver.execute_script(
        'const c = document.getElementById(arguments[0]);'
        'return c && c.dataset.value ? [c.dataset.stamp, c.dataset.value] : null;', f'v-{key}')
    return None if got is None else (float(got[0]), float(got[1]))


def click_and_wait(driver: Any, button: str, expect: str, timeout: float = 30.0) -> str:
    """Click ``button``; the control result the page shows once it starts with ``expect``."""
    before = text(driver, 'result')
    driver.find_element('id', button).click()
    return wait_for(lambda: (t := text(driver, 'result')) != before and t.startswith(expect)
                    and t, f'the page to show {expect!r} (shows {text(driver, "result")!r})',
                    timeout)


def type_into(driver: Any, element_id: str, value: str) -> None:
    field = driver.find_element('id', element_id)
    field.clear()
    field.send_keys(value)


def screenshot(driver: Any, name: str, tmp_path: Path) -> None:
    path = tmp_path / name
    driver.save_screenshot(str(path))
    assert path.stat().st_size > 10_000
    if os.environ.get('EXOSUIT_WRITE_FIGURES') == '1':
        shutil.copy(path, ROOT / 'docs' / 'figures' / name)


def test_the_console_watches_and_steers_a_lockstep_trial_in_a_browser(tmp_path):
    config = TrialConfig(controller='agc', payload_kg=3.0, duration_s=DURATION)
    with chromium() as driver, LiveTrial(config, console={'port': 0,
                                                          'bag_dir': str(tmp_path)}) as trial:
        url = trial.console_url
        assert url is not None and url.startswith('http://127.0.0.1:') and '?token=' in url
        base = url.split('?')[0]
        token = url.split('?token=')[1]
        probe = Probe(trial.context)
        trial.executor.add_node(probe)
        trial.spin_until(trial.observer.connected, 'the graph to connect')

        # The page with the token: live, in control; the token leaves the address bar.
        driver.get(url)
        wait_for(lambda: text(driver, 'access') == 'control', 'the page to take control')
        assert 'token' not in driver.current_url
        with Spinner(trial) as spinner:
            # Started from the page (the plant waits with autostart false until then).
            assert click_and_wait(driver, 'trial-start', 'start trial').startswith(
                'start trial: done')
            wait_for(lambda: (v := value_of(driver, 'theta')) and v[0] > 0.5,
                     'the page to plot the running trial')
            # Recorded from the page: a trial_recorder into bag_dir/<name>, until stopped.
            bag = (tmp_path / 'from-the-page').resolve()
            type_into(driver, 'bag', bag.name)
            shown = click_and_wait(driver, 'record-start', 'start recording')
            assert shown == f'start recording: done — recording into {bag}', shown
            wait_for(lambda: text(driver, 'recording') == f'recording into {bag}',
                     'the page to show the recording')
            recording_from = value_of(driver, 'theta')[0]
            # Live: new frames keep coming, the page draws the plots again and their newest
            # θ moves on (the rates are the bench's to measure: bench/console.py,
            # docs/performance.md).
            stats = lambda: driver.execute_script('return window.consoleStats')  # noqa: E731
            newest = lambda: driver.execute_script(  # noqa: E731
                "const x = document.getElementById('plots').data[0].x;"
                'return x.length ? x[x.length - 1] : null;')
            before, plotted = stats(), newest()
            wait_for(lambda: (now := stats())['frames'] > before['frames'] + 50
                     and now['plots'] > before['plots'] + 20
                     and (newest() or 0) > (plotted or 0) + 0.5, 'the page to go on updating')
            for key in ('theta', 'theta_ref', 'tau_h', 'tau_a', 'tau_m', 'sigma_hat', 'sigma',
                        'power', 'energy'):
                assert value_of(driver, key) is not None, key
            for node in ('arm_plant', 'agc_controller', 'cable_transmission',
                         'metabolic_monitor'):
                row = driver.find_element('id', f'node-{node}')
                assert 'yes' in row.text, row.text
            # The motor stage's envelope, as the plant reports it: never tripped here.
            wait_for(lambda: text(driver, 'envelope-state') == 'envelope clear',
                     'the page to show the envelope clear')

            # The payload and a gain, through the page: the nodes' own parameters change.
            type_into(driver, 'payload', '5')
            assert click_and_wait(driver, 'set-payload', 'set arm_plant payload_mass').endswith(
                'done')
            assert parameter(spinner, probe, 'arm_plant', 'payload_mass') == 5.0
            from selenium.webdriver.support.ui import Select
            Select(driver.find_element('id', 'any-node')).select_by_value('agc_controller')
            Select(driver.find_element('id', 'any-name')).select_by_value(
                'estimator.gain_weight')
            type_into(driver, 'any-value', '0.1')
            assert click_and_wait(driver, 'set-any', 'set agc_controller').endswith('done')
            assert parameter(spinner, probe, 'agc_controller', 'estimator.gain_weight') == 0.1
            # An invalid value: the node's reason on the page, nothing changed.
            type_into(driver, 'payload', '30')
            shown = click_and_wait(driver, 'set-payload', 'set arm_plant payload_mass')
            assert 'refused' in shown and 'payload_mass must be within [0, 25] kg, got 30.0' \
                in shown, shown
            assert parameter(spinner, probe, 'arm_plant', 'payload_mass') == 5.0
            assert 'refused' in driver.find_element('id', 'log').text
            screenshot(driver, 'console.png', tmp_path)

            # STOP: zero from the sample after the newest the cable had when it latched, and
            # held past the watchdog's recovery time (a fault's zero would have ended there).
            assert probe.commands and any(t > 0.0 for _, t in probe.commands[-50:])
            assert click_and_wait(driver, 'stop', 'STOP').startswith('STOP: done')
            report = wait_for(lambda: (s := trial.status('cable_transmission')).get('estop')
                              == 'true' and 'estop_after_stamp' in s and s,
                              'the cable to report STOP')
            after = int(report['estop_after_stamp'])
            hold = after + (WatchdogSettings.recovery_steps + 200) * config.dt_ns
            wait_for(lambda: probe.commands[-1][0] >= hold,
                     'the loop to run on, stopped, past the recovery time', timeout=120)
            held = [t for stamp, t in probe.commands if stamp > after]
            assert held and all(t == 0.0 for t in held), [t for t in held if t != 0.0][:10]
            wait_for(lambda: text(driver, 'stop-state') == 'STOP LATCHED',
                     'the page to show STOP')
            # Each of STOP's two paths, as latched (the cable's estop, the motor stage's).
            for path, what in STOP_PATHS_SHOWN:
                wait_for(lambda path=path, what=what: text(driver, f'stop-path-{path}')
                         == f'{what}: latched', f'the page to show {what} latched')
            assert parameter(spinner, probe, 'arm_plant', 'motor.stop') is True
            assert parameter(spinner, probe, 'cable_transmission', 'estop') is True
            wait_for(lambda: 'STOP latched' in driver.find_element(
                'id', 'node-cable_transmission').text, 'the page to show the cable stopped')
            screenshot(driver, 'console-stop.png', tmp_path)

            # Without the token, with a wrong one, from another origin or host, from a stale
            # page: refused, and nothing changes (each an attack of the fault catalogue).
            def unchanged() -> None:
                assert parameter(spinner, probe, 'arm_plant', 'payload_mass') == 5.0
                assert parameter(spinner, probe, 'cable_transmission', 'estop') is True
                assert all(t == 0.0 for stamp, t in probe.commands if stamp > after)

            auth = {'Authorization': f'Bearer {token}'}
            for name, headers, words in (
                    ('without the token', {}, 'token'),
                    ('with a wrong token', {'Authorization': 'Bearer ' + 'x' * len(token)},
                     'token'),
                    ('with the token in X-Console-Token, wrong', {'X-Console-Token': 'x' * 24},
                     'token'),
                    ('from another origin', {**auth, 'Origin': 'http://evil.example'},
                     'origin'),
                    ('from another site (Sec-Fetch-Site)', {**auth,
                                                            'Sec-Fetch-Site': 'cross-site'},
                     'another site'),
                    ('naming another host (DNS rebinding)', {**auth, 'Host': 'evil.example:80'},
                     'host')):
                with tried(f'console: release STOP {name}: refused, nothing changed'):
                    status, answer = request(f'{base}api/release', headers=headers)
                    assert status == 403 and words in answer['reason'], (status, answer)
                    unchanged()
            _, session = request(f'{base}api/session', headers=auth)
            page = {**auth, 'X-Console-Session': session['session']}
            assert request(f'{base}api/param', {'node': 'arm_plant', 'name': 'payload_mass',
                                                'value': 5.0},
                           headers={**page, 'X-Console-Seq': '7'})[0] == 200
            for name, headers, words in (
                    ('a page of an earlier console',
                     {**auth, 'X-Console-Id': 'an-earlier-console'}, 'earlier console'),
                    ('an unknown session', {**auth, 'X-Console-Session': 'not-a-session',
                                            'X-Console-Seq': '1'}, 'unknown session'),
                    ('a stale request (its sequence number not new)',
                     {**page, 'X-Console-Seq': '7'}, 'stale')):
                with tried(f'console: {name} sets a parameter: refused, nothing changed'):
                    status, answer = request(f'{base}api/param', {
                        'node': 'arm_plant', 'name': 'payload_mass', 'value': 1.0},
                        headers=headers)
                    assert status == 409 and words in answer['reason'], (status, answer)
                    unchanged()
            with tried('console: STOP set through the parameter endpoint (a toggle): refused, '
                       'nothing changed'):
                status, answer = request(f'{base}api/param', {
                    'node': 'cable_transmission', 'name': 'estop', 'value': False}, headers=auth)
                assert status == 200 and not answer['ok'] and 'own endpoints' in answer['reason']
                unchanged()
            with tried('console: a WebSocket from another origin: refused'):
                assert websocket_status(f'{base}ws', 'http://evil.example') == 403
                unchanged()
            assert websocket_status(f'{base}ws', base.rstrip('/')) == 101

            # Released on purpose (the page asks first): torque comes back.
            released_at = len(probe.commands)
            before = text(driver, 'result')
            driver.find_element('id', 'release').click()
            driver.switch_to.alert.accept()
            wait_for(lambda: text(driver, 'result') != before, 'the release to be answered')
            assert text(driver, 'result').startswith('release STOP: done')
            for path, what in STOP_PATHS_SHOWN:
                wait_for(lambda path=path, what=what: text(driver, f'stop-path-{path}')
                         == f'{what}: released', f'the page to show {what} released')
            wait_for(lambda: any(t > 0.0 for _, t in probe.commands[released_at:]),
                     'torque to resume after the release (if the trial ended first, make '
                     'DURATION longer)', timeout=120)
            shown = click_and_wait(driver, 'record-stop', 'stop recording')
            assert shown == f'stop recording: done — bag {bag} closed', shown

            # Stopped from the page: refused without the token (the trial runs on), then the
            # plant's finish ends it at the current step, as its duration would have.
            with tried('console: stop the trial without the token: refused, nothing changed'):
                status, answer = request(f'{base}api/trial/stop')
                assert status == 403 and 'token' in answer['reason']
                assert parameter(spinner, probe, 'arm_plant', 'finish') is False
                running = int(trial.status('arm_plant')['step'])
                wait_for(lambda: int(trial.status('arm_plant')['step']) > running,
                         'the trial to go on')
            before = text(driver, 'result')
            driver.find_element('id', 'trial-stop').click()
            driver.switch_to.alert.accept()
            wait_for(lambda: text(driver, 'result') != before, 'the stop to be answered')
            assert text(driver, 'result').startswith('stop trial: done'), text(driver, 'result')
            report = wait_for(lambda: (s := trial.status('arm_plant')).get('finished') == 'true'
                              and s, 'the plant to report the trial finished')
            last = int(report['step'])
            assert 0 < last < config.steps, ('the trial ended before it was stopped: make '
                                             'DURATION longer', last)
            assert parameter(spinner, probe, 'arm_plant', 'finish') is True
            assert spinner.error is None, spinner.error
        # The page's last values are the trial's last: those the observer recorded at the step
        # it was stopped at, after which the plant sent nothing.
        rec, final = trial.recording, last * config.dt_ns
        trial.spin_until(lambda: final in rec.energy and final in rec.estimates,
                         'the observer to have the last samples')
        wait_for(lambda: (v := value_of(driver, 'energy')) and v[0] == pytest.approx(final * 1e-9),
                 'the page to show the last sample')
        wait_for(lambda: (v := value_of(driver, 'sigma_hat'))
                 and v[0] == pytest.approx(final * 1e-9), 'the page to show the last estimate')
        assert value_of(driver, 'energy')[1] == pytest.approx(
            dict(zip(ENERGY_NAMES, rec.energy[final]))['total'], rel=1e-12)
        assert value_of(driver, 'sigma_hat')[1] == pytest.approx(rec.estimates[final][2],
                                                                 rel=1e-12)
        assert max(rec.joints) == final and max(rec.energy) == final

        # The bag recorded from the page: closed, readable, the trial's samples of the time
        # it recorded (sim time: its stamps are the samples').
        assert (bag / 'metadata.yaml').is_file()
        recorded = read_bag(bag)
        assert recorded.complete
        counts = recorded.counts()
        for topic in ('/joint_states', '/ground_truth/joint_states', '/human/reference',
                      '/assist_torque_cmd', '/motor_torque_cmd', '/agc/estimate',
                      '/metabolic/energy', '/diagnostics'):
            assert counts.get(topic, 0) > 0, (topic, counts)
        stamps = [stamp_to_ns(decode(recorded.topics[m.topic].msgtype, m.data).header.stamp)
                  for m in recorded.on('/ground_truth/joint_states')]
        assert stamps == sorted(stamps) and stamps[-1] >= recording_from * 1e9
        assert all(stamp in rec.joints for stamp in stamps)  # this trial's
        # Without the token (a tab of its own: the token stays in the tab it was given to):
        # live, read-only, its controls disabled.
        driver.switch_to.new_window('tab')
        driver.get(base)
        wait_for(lambda: driver.execute_script('return (window.consoleStats || {}).frames || 0')
                 > 10, 'the read-only page to update')
        assert text(driver, 'access') == 'read-only'
        assert not driver.find_element('id', 'stop').is_enabled()
        assert not driver.find_element('id', 'set-payload').is_enabled()
        logs = driver.get_log('browser') if hasattr(driver, 'get_log') else []
        assert not [entry for entry in logs if entry.get('level') == 'SEVERE'
                    and 'favicon' not in entry.get('message', '')], logs
        trial.stop()


def start_console(trial: LiveTrial, name: str) -> tuple[Any, str, str]:
    """Another console on the trial's graph: (its process, base URL, token)."""
    url_file = trial.graph.workdir / f'{name}.url'
    # STOP confirmed within 30 s, not the default 3: what is checked here is not how soon a
    # loaded machine answers (a 503 after 3 s is the console's right answer then, seen once).
    proc = trial.graph.start('exosuit_console', {'port': 0, 'url_file': str(url_file),
                                                 'stop_deadline': 30.0})
    trial.spin_until(lambda: url_file.is_file() and bool(url_file.read_text().strip()),
                     f'{name} to serve')
    url = url_file.read_text().strip()
    return proc, url.split('?')[0], url.split('?token=')[1]


def test_a_console_that_dies_leaves_the_suit_as_it_was():
    """
    Check that a console that dies leaves the suit as it was: there is no dead-man.

    A console killed while the suit assists leaves it assisting (no trip, no STOP, no missed
    step); one killed while STOP is latched leaves it latched, and only a deliberate release
    (here ``ros2 param set``'s service) ends it.
    """
    config = TrialConfig(controller='agc', payload_kg=3.0, duration_s=30.0)
    with LiveTrial(config, console={'port': 0}) as trial:
        probe = Probe(trial.context)
        trial.executor.add_node(probe)
        trial.start()
        cable = lambda: trial.status('cable_transmission')  # noqa: E731
        trial.spin_until(lambda: len(probe.commands) > 500 and 'watchdog_trips' in cable(),
                         'the trial to run')
        trips = cable()['watchdog_trips']
        first = next(p for p in trial.graph.processes if p.name == 'exosuit_console')
        trial.may_exit.add(first.name)
        first.signal(signal.SIGKILL)
        trial.spin_until(lambda: not first.alive(), 'the console to die')
        killed_at, killed_ns = probe.commands[-1][0], time.time_ns()
        # Reports made after the loop went on 500 steps past the console's death.
        trial.spin_until(lambda: probe.commands[-1][0] > killed_at + 500 * config.dt_ns
                         and int(cable()['_stamp']) > killed_ns + 1_000_000_000
                         and int(trial.status('arm_plant')['_stamp']) > killed_ns + 1_000_000_000,
                         'the loop to go on and the nodes to report')
        assert cable()['watchdog_trips'] == trips and cable()['estop'] == 'false'
        assert cable()['_message'] == 'ok'
        assert trial.status('arm_plant')['missed_commands'] == '0'

        second, base, token = start_console(trial, 'exosuit_console_2')
        trial.may_exit.add(second.name)
        answer: dict[str, Any] = {}

        def stop() -> None:  # the HTTP request from a thread: this one spins the graph
            answer['stop'] = request(f'{base}api/stop',
                                     headers={'Authorization': f'Bearer {token}'})
        sender = threading.Thread(target=stop)
        sender.start()
        trial.spin_until(lambda: 'stop' in answer, 'the STOP to be answered')
        sender.join()
        assert answer['stop'][0] == 200 and answer['stop'][1]['ok'], answer
        trial.spin_until(lambda: cable().get('estop') == 'true'
                         and 'estop_after_stamp' in cable(), 'the cable to report STOP')
        after = int(cable()['estop_after_stamp'])
        second.signal(signal.SIGKILL)
        trial.spin_until(lambda: not second.alive(), 'the second console to die')
        trial.spin_until(lambda: probe.commands[-1][0]
                         > after + (WatchdogSettings.recovery_steps + 300) * config.dt_ns,
                         'the loop to go on, stopped')
        assert all(t == 0.0 for stamp, t in probe.commands if stamp > after)
        assert cable()['estop'] == 'true'

        from rclpy.parameter import Parameter
        future = probe.clients_['cable_transmission'].set_parameters(
            [Parameter('estop', value=False)])
        trial.spin_until(future.done, 'the release to be answered')
        assert future.result().results[0].successful
        released = len(probe.commands)
        trial.spin_until(lambda: any(t > 0.0 for _, t in probe.commands[released:]),
                         'torque to resume after the release')
        trial.stop()
