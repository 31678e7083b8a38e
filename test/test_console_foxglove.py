# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The console's Foxglove endpoint (``foxglove:=true``) on a lockstep trial, with no browser.

A WebSocket client speaking Foxglove's protocol (foxglove-sdk 0.30's subprotocol
``foxglove.sdk.v1``: ``serverInfo``, ``advertise``, ``subscribe``, binary ``messageData`` frames:
opcode 0x01, subscription id u32, log time u64 ns, payload) subscribes to every channel; the
messages it gets must be the trial's samples at their stamps, as the trial's own observer
recorded them. A second client that sends junk and asks for what a read-only endpoint does not
offer (publishing, parameters, services, assets) must get nothing and disturb nothing.
"""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from typing import Any
import urllib.request

from exosuit_control.console.foxglove_endpoint import CHANNELS, ESTIMATE_FIELDS, JOINT_FIELDS
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.live import LiveTrial
from exosuit_sim.energy import ENERGY_NAMES
from faultkit import tried

SUBPROTOCOL = 'foxglove.sdk.v1'


class FoxgloveClient:
    """A Foxglove WebSocket client in a thread of its own: subscribes to every channel."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.server_info: dict[str, Any] | None = None
        self.channels: dict[int, dict[str, Any]] = {}
        self.messages: list[tuple[str, int, dict[str, Any]]] = []
        """(topic, log time ns, payload) of every messageData frame, in order."""
        self.texts: list[dict[str, Any]] = []
        self.error: BaseException | None = None
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> FoxgloveClient:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._done.set()
        self._thread.join(timeout=30)

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:  # reported by the test thread
            self.error = exc

    async def _main(self) -> None:
        import aiohttp

        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(self.url, protocols=(SUBPROTOCOL,)) as ws:
                assert ws.protocol == SUBPROTOCOL, ws.protocol
                subscribed: dict[int, str] = {}
                while not self._done.is_set():
                    try:
                        msg = await ws.receive(timeout=0.2)
                    except TimeoutError:
                        continue
                    if msg.type == aiohttp.WSMsgType.TEXT:
                        data = json.loads(msg.data)
                        self.texts.append(data)
                        if data['op'] == 'serverInfo':
                            self.server_info = data
                        elif data['op'] == 'advertise':
                            subs = []
                            for channel in data['channels']:
                                self.channels[channel['id']] = channel
                                subscribed[1000 + channel['id']] = channel['topic']
                                subs.append({'id': 1000 + channel['id'],
                                             'channelId': channel['id']})
                            await ws.send_str(json.dumps({'op': 'subscribe',
                                                          'subscriptions': subs}))
                    elif msg.type == aiohttp.WSMsgType.BINARY:
                        opcode, sub, log_time = struct.unpack_from('<BIQ', msg.data)
                        assert opcode == 0x01, opcode
                        self.messages.append((subscribed[sub], log_time,
                                              json.loads(msg.data[13:])))
                    else:
                        raise AssertionError(f'the endpoint closed the socket: {msg}')

    def of(self, topic: str) -> list[tuple[int, dict[str, Any]]]:
        return [(t, m) for top, t, m in list(self.messages) if top == topic]


async def hostile(url: str) -> list[Any]:
    """Send junk and requests for what the endpoint does not offer; what came back."""
    import aiohttp

    junk_text = ['junk', '{', json.dumps({'op': 'nonsense'}), 'x' * 100_000,
                 json.dumps({'op': 'advertise', 'channels': [
                     {'id': 1, 'topic': '/motor_torque_cmd', 'encoding': 'json',
                      'schemaName': 'x'}]}),
                 json.dumps({'op': 'setParameters', 'parameters': [
                     {'name': 'estop', 'value': True}], 'id': 'a'}),
                 json.dumps({'op': 'getParameters', 'parameterNames': [], 'id': 'b'}),
                 json.dumps({'op': 'subscribeParameterUpdates', 'parameterNames': ['estop']}),
                 json.dumps({'op': 'fetchAsset', 'uri': 'file:///etc/passwd', 'requestId': 1}),
                 json.dumps({'op': 'subscribe', 'subscriptions': [
                     {'id': 1, 'channelId': 999_999}]}),
                 json.dumps({'op': 'subscribeConnectionGraph'})]
    junk_binary = [b'', b'\x01', b'\x01\x01\x00\x00\x00{"torque": 100.0}',
                   b'\x02\x01\x00\x00\x00\x01\x00\x00\x00\x04\x00\x00\x00json{}',
                   bytes(range(256)) * 64]
    got: list[Any] = []
    async with aiohttp.ClientSession() as session:
        async with session.ws_connect(url, protocols=(SUBPROTOCOL,)) as ws:
            for text in junk_text:
                await ws.send_str(text)
            for data in junk_binary:
                await ws.send_bytes(data)
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline and not ws.closed:
                try:
                    msg = await ws.receive(timeout=0.2)
                except TimeoutError:
                    continue
                if msg.type == aiohttp.WSMsgType.TEXT:
                    got.append(json.loads(msg.data))
                elif msg.type == aiohttp.WSMsgType.BINARY:
                    got.append(bytes(msg.data))
                else:
                    break
    return got


def test_the_console_serves_the_trial_on_a_read_only_foxglove_endpoint():
    config = TrialConfig(controller='agc', payload_kg=3.0, duration_s=6.0,
                         deployment='in-process')
    console = {'port': 0, 'foxglove': True, 'foxglove_port': 0}
    with LiveTrial(config, console=console) as trial:
        url = trial.foxglove_url
        assert url is not None and url.startswith('ws://127.0.0.1:'), url
        base = trial.console_url.split('?')[0]
        proc = next(p for p in trial.graph.processes if p.name == 'exosuit_console')
        with FoxgloveClient(url) as client:
            trial.spin_until(lambda: client.error is not None or len(client.channels) == len(
                CHANNELS), 'the endpoint to advertise its channels')
            assert client.error is None, client.error
            # Read-only: no capability (client publish, parameters, services, assets, time).
            assert client.server_info is not None and client.server_info['capabilities'] == []
            advertised = {c['topic']: c for c in client.channels.values()}
            assert set(advertised) == {'/ground_truth/joint_states', '/ground_truth/human_torque',
                                       '/human/reference', '/agc/estimate', '/metabolic/energy',
                                       '/diagnostics'}
            assert all(c['encoding'] == 'json' and c['schemaEncoding'] == 'jsonschema'
                       and json.loads(c['schema']) == CHANNELS[c['topic']]
                       for c in advertised.values())

            with tried('console: a Foxglove client sends junk and asks to publish, set '
                       'parameters, call services, fetch assets: nothing, nothing changed'):
                answers: list[Any] = []
                sender = threading.Thread(target=lambda: answers.append(
                    asyncio.run(hostile(url))))
                sender.start()
                trial.spin_until(lambda: not sender.is_alive(), 'the hostile client')
                sender.join()
                assert answers, 'the hostile client failed'
                # What came back: the greeting, status messages (errors about the junk) and
                # the refusal of the service call; never data, parameters or an asset.
                unexpected = [a for a in answers[0] if not isinstance(a, dict) or a['op'] not in
                              ('serverInfo', 'advertise', 'status', 'removeStatus',
                               'serviceCallFailure')]
                assert not unexpected, unexpected
                trial.start()
                trial.wait_finished()
                final = trial.final_stamp
                trial.spin_until(lambda: client.error is not None or any(
                    t == final for t, _ in client.of('/ground_truth/joint_states')),
                    "the endpoint to send the trial's last joint state")
                assert client.error is None, client.error
                assert proc.alive()
                with urllib.request.urlopen(f'{base}api/state', timeout=30) as answer:
                    assert json.loads(answer.read())['foxglove'] == url
                assert trial.status('arm_plant')['missed_commands'] == '0'
                assert trial.status('cable_transmission')['estop'] == 'false'
        codes = trial.stop()
    assert codes['exosuit_console'] == 0, codes

    # Every message is the trial's sample at its stamp (the log time), as the observer has it.
    rec = trial.observer.recording
    joints = client.of('/ground_truth/joint_states')
    assert len(joints) > 1
    for stamp, msg in joints:
        sample = rec.joints[stamp]
        assert msg['timestamp'] == {'sec': stamp // 10**9, 'nsec': stamp % 10**9}
        assert {f: msg[f] for f in JOINT_FIELDS} == {f: getattr(sample, f)
                                                     for f in JOINT_FIELDS}
    for stamp, msg in client.of('/ground_truth/human_torque'):
        assert msg['torque'] == rec.human_torque[stamp]
    for stamp, msg in client.of('/human/reference'):
        assert msg['angle'] == rec.reference[stamp]
    estimates = client.of('/agc/estimate')
    assert estimates
    for stamp, msg in estimates:
        # The observer records the first four (not the excitation measure).
        assert [msg[f] for f in ESTIMATE_FIELDS[:4]] == rec.estimates[stamp]
    energies = client.of('/metabolic/energy')
    assert energies
    for stamp, msg in energies:
        assert [msg[f'{n}_energy'] for n in ENERGY_NAMES] == rec.energy[stamp]
    assert energies[-1][1]['total_power'] > 0.0
    diagnostics = client.of('/diagnostics')
    assert diagnostics
    names = {s['name']: s for _, m in diagnostics for s in m['status']}
    assert {'arm_plant', 'agc_controller', 'cable_transmission', 'metabolic_monitor'} <= set(names)
    assert names['cable_transmission']['level'] in (0, 1)
