# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
exosuit_console: watch and steer a running graph from a browser (docs/console.md).

``ros2 run exosuit_control exosuit_console [--ros-args -r __ns:=/left_arm -p port:=8080]``
joins the graph on its ROS domain (any namespace, any deployment, lockstep or real time) and
serves a page on 127.0.0.1 (``host``, ``port``; ``port:=0`` picks a free one). The page plots
the graph's signals live and shows every node's safety state; anyone who can reach it may
watch. Steering it needs the secret printed on the terminal at start (``?token=...`` in the
URL, like Jupyter's), a request from the console's own origin, and goes through the nodes'
own parameter and lifecycle services, whose answers (and refusal reasons) the page shows.
With ``foxglove:=true`` it also serves the trial on a read-only Foxglove WebSocket endpoint
(``console.foxglove_endpoint``; ``host``, ``foxglove_port``).

The web side is aiohttp on an asyncio loop in the main thread; the ROS side
(``console.bridge``) spins in a thread of its own. Neither ever waits for the other inside a
callback.
"""

from __future__ import annotations

import argparse
import asyncio
from collections import OrderedDict
from collections.abc import Awaitable, Callable, Sequence
import contextlib
import functools
import hmac
import importlib.resources
import json
import math
import os
from pathlib import Path
import secrets
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any

from aiohttp import web, WSMsgType
from exosuit_control.console.bridge import (
    Bridge,
    ConsoleError,
    ConsoleNode,
    GRAPH_NODES,
    MANAGED_NODES,
)
from exosuit_control.console.stop import STOP_PATHS, StopPath, StopPaths
from exosuit_control.params.console import PARAMETERS
from exosuit_control.params.typed import ConsoleParameters
from exosuit_control.ros.params import ParameterSet

TOKEN_ENV = 'EXOSUIT_CONSOLE_TOKEN'
"""A token to use instead of a fresh random one (at least 16 characters)."""
LOOPBACK = ('127.0.0.1', 'localhost', '[::1]')
STATIC = importlib.resources.files('exosuit_control.console') / 'static'
SLOW_PARTS = ('nodes', 'parameters')
"""Parts of a snapshot that change about once a second: a page is sent them when they do."""


def plotly_js() -> Path:
    """plotly.min.js as the installed ``plotly`` wheel ships it (never copied in here)."""
    import plotly  # type: ignore[import-untyped]

    path = Path(plotly.__file__).resolve().parent / 'package_data' / 'plotly.min.js'
    if not path.is_file():
        raise FileNotFoundError(f'{path}: the plotly wheel ships no plotly.min.js here')
    return path


def _json_error(status: int, reason: str) -> web.Response:
    return web.json_response({'ok': False, 'reason': reason}, status=status)


class Recorder:
    """A ``trial_recorder`` process started from the page, stopped from it (or with us)."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen[bytes] | None = None
        self.path: Path | None = None
        self._workdir = tempfile.TemporaryDirectory(prefix='exosuit-console-')

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def start(self, path: Path, namespace: str, lockstep: bool) -> None:
        from exosuit_control.ros.recording import DEFAULT_TOPICS, recorded_topic
        from exosuit_control.trials.graph import (
            dying_with_this_process,
            executable,
            parameter_args,
        )

        topics = ' '.join(recorded_topic(namespace, t) for t in DEFAULT_TOPICS)
        params = {'path': str(path), 'topics': topics, 'use_sim_time': lockstep}
        cmd = [*executable('trial_recorder'), '--ros-args',
               *(['-r', f'/clock:={namespace}/clock'] if namespace and lockstep else []),
               *parameter_args('trial_recorder', params, Path(self._workdir.name))]
        log = open(Path(self._workdir.name) / 'recorder.log', 'ab')
        self.proc = subprocess.Popen(dying_with_this_process(cmd), stdin=subprocess.DEVNULL,
                                     stdout=log, stderr=subprocess.STDOUT, process_group=0)
        log.close()
        self.path = path

    def stop(self, timeout: float = 10.0) -> int | None:
        proc, self.proc = self.proc, None
        if proc is None:
            return None
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)  # the recorder closes its bag
        try:
            return proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            return proc.wait()

    def close(self) -> None:
        self.stop()
        self._workdir.cleanup()


class ConsoleServer:
    """
    The page, its live data over a WebSocket, and the control endpoints (docs/console.md).

    Control requests (``POST /api/...``) need ``Authorization: Bearer <token>`` (or
    ``X-Console-Token``), a ``Host`` this console serves and, from a browser, its own
    ``Origin``; a page adds the session the console issued it at load (``X-Console-Session``)
    and a sequence number that must grow (``X-Console-Seq``), so a page left open from before
    (or from an earlier console, whose id differs) sends nothing old. Every request is logged.
    """

    def __init__(self, bridge: Bridge, token: str, host: str, port: int,
                 update_rate: float = 25.0, bag_dir: Path = Path('.'),
                 log: Callable[[str], None] = print, warn: Callable[[str], None] = print,
                 stop_deadline: float = 3.0) -> None:
        self.bridge, self.token, self.host, self.port = bridge, token, host, port
        self.period = 1.0 / update_rate
        self.bag_dir = bag_dir
        self.log, self.warn = log, warn
        self.console_id = secrets.token_hex(8)
        self.sessions: OrderedDict[str, int] = OrderedDict()
        self.sockets: set[web.WebSocketResponse] = set()
        self._primed: set[web.WebSocketResponse] = set()
        """Sockets that had a whole snapshot: they are sent what changed since."""
        self.recorder = Recorder()
        self.stops = StopPaths(self._set_latch, stop_deadline, log, warn)
        """STOP's two paths, their retries and what the console knows of them."""
        self.frames = 0
        self.foxglove_url: str | None = None
        """The Foxglove endpoint's URL when it serves (``foxglove``), shown in snapshots."""
        self.app = web.Application(client_max_size=64 * 1024,
                                   middlewares=[self._host_check])
        r = self.app.router
        r.add_get('/', self._index)
        r.add_get('/static/plotly.min.js', self._plotly)
        r.add_get('/static/{name}', self._static)
        r.add_get('/ws', self._websocket)
        r.add_get('/api/state', self._state)
        r.add_get('/api/tables', self._tables)
        r.add_post('/api/session', self._guarded(self._session, 'open a session', False))
        r.add_post('/api/param', self._guarded(self._param, 'set a parameter'))
        r.add_post('/api/lifecycle', self._guarded(self._lifecycle, 'lifecycle transition'))
        r.add_post('/api/stop', self._guarded(self._stop, 'STOP'))
        r.add_post('/api/stop/cancel', self._guarded(self._stop_cancel, 'cancel STOP retries'))
        r.add_post('/api/release', self._guarded(self._release, 'release STOP'))
        r.add_post('/api/trial/start', self._guarded(self._trial_start, 'start the trial'))
        r.add_post('/api/trial/stop', self._guarded(self._trial_stop, 'stop the trial'))
        r.add_post('/api/record/start', self._guarded(self._record_start, 'start recording'))
        r.add_post('/api/record/stop', self._guarded(self._record_stop, 'stop recording'))
        self.app.on_shutdown.append(self._close_sockets)
        self._runner: web.AppRunner | None = None
        self._broadcast: asyncio.Task[None] | None = None

    # -- serving --------------------------------------------------------------------------------
    async def start(self) -> str:
        """Listen; the page's URL (without the token)."""
        self._runner = web.AppRunner(self.app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        server = site._server
        assert server is not None
        self.port = server.sockets[0].getsockname()[1]  # type: ignore[attr-defined]
        self._broadcast = asyncio.create_task(self._broadcast_loop())
        return self.url

    @property
    def url(self) -> str:
        host = f'[{self.host}]' if ':' in self.host else self.host
        if self.host in ('0.0.0.0', '::'):
            host = '127.0.0.1'
        return f'http://{host}:{self.port}/'

    async def stop(self) -> None:
        if self._broadcast is not None:
            self._broadcast.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._broadcast
        if self._runner is not None:
            await self._runner.cleanup()
        await self.stops.close()
        if self.recorder.running:
            await asyncio.get_running_loop().run_in_executor(None, self.recorder.stop)
        self.recorder.close()

    async def _close_sockets(self, app: web.Application) -> None:
        for ws in list(self.sockets):
            await ws.close(code=1001, message=b'console stopping')

    # -- who may ask ----------------------------------------------------------------------------
    def allowed_hosts(self) -> set[str]:
        names = set(LOOPBACK)
        if self.host not in ('0.0.0.0', '::', *LOOPBACK):
            names.add(f'[{self.host}]' if ':' in self.host else self.host)
        return {f'{name}:{self.port}' for name in names}

    def allowed_origins(self) -> set[str]:
        return {f'http://{host}' for host in self.allowed_hosts()}

    @web.middleware
    async def _host_check(self, request: web.Request,
                          handler: Callable[[web.Request], Awaitable[web.StreamResponse]]
                          ) -> web.StreamResponse:
        """
        Refuse a ``Host`` this console does not serve (a DNS-rebinding page names another host).

        Bound to every interface, any Host may read; only the loopback names may steer.
        """
        wide = self.host in ('0.0.0.0', '::')
        if not wide and request.host not in self.allowed_hosts():
            return _json_error(403, f'host {request.host!r} is not served here')
        return await handler(request)

    def _origin_refusal(self, request: web.Request) -> str | None:
        origin = request.headers.get('Origin')
        if origin is not None and origin not in self.allowed_origins():
            return f'origin {origin!r} may not use this console'
        if request.headers.get('Sec-Fetch-Site', 'same-origin') not in ('same-origin', 'none'):
            return 'a request from another site may not use this console'
        if request.host not in self.allowed_hosts():
            return f'host {request.host!r} may not steer this console'
        return None

    def _token_ok(self, request: web.Request) -> bool:
        given = request.headers.get('X-Console-Token', '')
        auth = request.headers.get('Authorization', '')
        if auth.startswith('Bearer '):
            given = auth[len('Bearer '):]
        return bool(given) and hmac.compare_digest(given.encode(), self.token.encode())

    def _guarded(self, action: Callable[[dict[str, object]], Awaitable[dict[str, Any]]],
                 what: str, sequenced: bool = True
                 ) -> Callable[[web.Request], Awaitable[web.Response]]:
        """Return a control endpoint: origin, token, session and sequence checked; logged."""
        async def handle(request: web.Request) -> web.Response:
            peer = request.remote or '?'
            refusal = self._origin_refusal(request)
            if refusal is None and not self._token_ok(request):
                refusal = 'the console token is missing or wrong (it is printed where the ' \
                          'console was started)'
            if refusal is not None:
                self.warn(f'control refused ({what}, from {peer}): {refusal}')
                return _json_error(403, refusal)
            stale = self._stale(request) if sequenced else None
            if stale is not None:
                self.warn(f'control refused ({what}, from {peer}): {stale}')
                return _json_error(409, stale)
            try:
                body = await request.json() if request.can_read_body else {}
            except (json.JSONDecodeError, UnicodeDecodeError):
                return _json_error(400, 'the body must be JSON')
            if not isinstance(body, dict):
                return _json_error(400, 'the body must be a JSON object')
            session = request.headers.get('X-Console-Session', 'direct')[:16]
            try:
                result = await action(body)
            except ConsoleError as exc:
                result = {'ok': False, 'reason': str(exc)}
            except (KeyError, TypeError, ValueError) as exc:
                result = {'ok': False, 'reason': f'bad request: {exc}'}
            text = (f'control {what} {_brief(body)} (session {session}, from {peer}): '
                    f'{"done" if result.get("ok") else "refused"}'
                    f'{": " + result["reason"] if result.get("reason") else ""}')
            status = int(result.pop('status', 200))
            if status != 200:
                text += f' (HTTP {status})'
            if result.get('ok'):  # one severity per call site: rclpy's logger insists
                self.log(text)
            else:
                self.warn(text)
            return web.json_response(_finite(result), status=status)
        return handle

    def _stale(self, request: web.Request) -> str | None:
        """
        Return why a page's request must be refused, or None (its sequence number then kept).

        A page's request must name this console and its session, with a new sequence
        number; a request without a session (curl, a script) is taken as it comes.
        """
        console = request.headers.get('X-Console-Id')
        if console is not None and console != self.console_id:
            return 'this page belongs to an earlier console: reload it with the new token'
        session = request.headers.get('X-Console-Session')
        if session is None:
            return None
        if session not in self.sessions:
            return 'unknown session (the console restarted?): reload the page'
        try:
            seq = int(request.headers.get('X-Console-Seq', ''))
        except ValueError:
            return 'X-Console-Seq must be an integer'
        if seq <= self.sessions[session]:
            return f'stale request: sequence {seq} after {self.sessions[session]}'
        self.sessions[session] = seq
        return None

    # -- pages and data -------------------------------------------------------------------------
    async def _index(self, request: web.Request) -> web.Response:
        text = (STATIC / 'index.html').read_text()
        return web.Response(text=text, content_type='text/html', headers={
            'Cache-Control': 'no-store', 'Referrer-Policy': 'no-referrer',
            'X-Frame-Options': 'DENY',
            'Content-Security-Policy': "default-src 'self'; style-src 'self' 'unsafe-inline'; "
                                       "img-src 'self' data:; frame-ancestors 'none'"})

    async def _plotly(self, request: web.Request) -> web.FileResponse:
        return web.FileResponse(plotly_js(), headers={'Cache-Control': 'max-age=3600'})

    async def _static(self, request: web.Request) -> web.Response:
        name = request.match_info['name']
        types = {'.js': 'application/javascript', '.css': 'text/css'}
        kind = types.get(Path(name).suffix)
        resource = STATIC / name
        if kind is None or '/' in name or not resource.is_file():
            raise web.HTTPNotFound()
        return web.Response(text=resource.read_text(), content_type=kind,
                            headers={'Cache-Control': 'no-store'})

    async def snapshot(self) -> dict[str, object]:
        """
        Return the ROS thread's newest snapshot, or a fresh one when there is none that recent.

        The newest is made after its every wake-up while watched; the fresh one is made on
        request.
        """
        recent = self.bridge.watched_snapshot(max_age=0.5)
        state: dict[str, Any] = (recent if recent is not None else
                                 await asyncio.wrap_future(self.bridge.submit(
                                     self.bridge.snapshot)))
        state['console'] = self.console_id
        state['foxglove'] = self.foxglove_url
        state['stop_paths'] = stop_paths(self.stops, state.get('stop_nodes', {}))
        state['recording'] = {'running': self.recorder.running,
                              'path': None if self.recorder.path is None
                              else str(self.recorder.path)}
        return state

    async def _state(self, request: web.Request) -> web.Response:
        return web.json_response(_finite(await self.snapshot()))

    async def _tables(self, request: web.Request) -> web.Response:
        """Serve the graph's nodes' parameter tables (name, unit, range, live, description)."""
        from exosuit_control.params.registry import TABLES

        return web.json_response({node: [
            {'name': p.name, 'unit': p.unit, 'live': p.live, 'low': p.low, 'high': p.high,
             'choices': list(p.choices), 'description': p.description,
             'default': p.default} for p in TABLES[node]] for node in GRAPH_NODES})

    async def _websocket(self, request: web.Request) -> web.StreamResponse:
        refusal = self._origin_refusal(request)
        if refusal is not None:
            self.warn(f'WebSocket refused (from {request.remote}): {refusal}')
            return _json_error(403, refusal)
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=4096)
        await ws.prepare(request)
        self.sockets.add(ws)
        try:
            async for msg in ws:
                if msg.type in (WSMsgType.TEXT, WSMsgType.BINARY):
                    # Read-only: controls are POSTs with the token, never socket messages.
                    await ws.close(code=4403, message=b'read-only socket')
                    break
        finally:
            self.sockets.discard(ws)
            self._primed.discard(ws)
        return ws

    async def _broadcast_loop(self) -> None:
        """
        Send every socket the newest snapshot, ``update_rate`` times a second.

        A socket's first message is the whole snapshot; after it, a message leaves out the
        parts in ``SLOW_PARTS`` that are as the previous message had them (the page keeps
        them), so that the nodes' reports and parameters go out when they change only.
        """
        sent: dict[str, str] = {}
        while True:
            began = time.monotonic()
            if self.sockets:
                try:
                    parts = {key: json.dumps(value, separators=(',', ':'))
                             for key, value in _finite(await self.snapshot()).items()}
                except Exception as exc:  # keep serving whatever one snapshot did
                    self.warn(f'snapshot failed: {exc!r}')
                    parts = {}
                if parts:
                    self.frames += 1
                    full = _join(parts)
                    delta = _join({key: text for key, text in parts.items()
                                   if key not in SLOW_PARTS or sent.get(key) != text})
                    sent = parts
                    for ws in list(self.sockets):
                        if ws.closed:
                            self.sockets.discard(ws)
                            continue
                        try:
                            await asyncio.wait_for(
                                ws.send_str(delta if ws in self._primed else full), timeout=1.0)
                            self._primed.add(ws)
                        except (TimeoutError, ConnectionError, RuntimeError):
                            self.sockets.discard(ws)
                            await ws.close()
            await asyncio.sleep(max(0.0, self.period - (time.monotonic() - began)))

    # -- controls -------------------------------------------------------------------------------
    async def _session(self, body: dict[str, object]) -> dict[str, object]:
        session = secrets.token_hex(8)
        self.sessions[session] = 0
        while len(self.sessions) > 64:
            self.sessions.popitem(last=False)
        return {'ok': True, 'session': session, 'console': self.console_id}

    async def _set(self, node: str, name: str, value: object) -> dict[str, object]:
        future = self.bridge.set_parameter(node, name, value)
        try:
            response = await asyncio.wrap_future(future)
        except ConsoleError:
            raise
        except Exception as exc:
            raise ConsoleError(f'{node}: {exc}') from None
        result = response.results[0]
        return {'ok': bool(result.successful), 'reason': result.reason,
                'node': node, 'name': name, 'value': value}

    async def _param(self, body: dict[str, object]) -> dict[str, object]:
        node, name = str(body['node']), str(body['name'])
        if 'value' not in body:
            raise ConsoleError('a parameter change names its value ("value"): never a toggle')
        if any(node == path.node and name == path.parameter for path in STOP_PATHS):
            raise ConsoleError('STOP has its own endpoints: POST /api/stop and /api/release '
                               '(both paths together, confirmed)')
        return await self._set(node, name, body['value'])

    async def _lifecycle(self, body: dict[str, object]) -> dict[str, object]:
        node, transition = str(body['node']), str(body['transition'])
        if transition not in ('configure', 'activate', 'deactivate', 'cleanup'):
            raise ConsoleError(f'transition must be configure, activate, deactivate or '
                               f'cleanup, got {transition!r}')
        if node not in MANAGED_NODES:
            raise ConsoleError(f'{node!r} has no lifecycle: only {", ".join(MANAGED_NODES)}')
        response = await asyncio.wrap_future(self.bridge.change_state(node, transition))
        return {'ok': bool(response.success), 'node': node, 'transition': transition,
                'reason': '' if response.success else
                f'{node} refused {transition} in its current state (see its log)'}

    async def _set_latch(self, path: StopPath, value: bool, timeout: float) -> tuple[bool, str]:
        """Set one STOP path's parameter within ``timeout``: (confirmed, why not)."""
        try:
            response = await asyncio.wrap_future(
                self.bridge.set_parameter(path.node, path.parameter, value, timeout))
        except ConsoleError as exc:
            return False, str(exc)
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # whatever the call did, the path is not confirmed
            return False, f'{path.node}: {exc!r}'
        result = response.results[0]
        return bool(result.successful), '' if result.successful else \
            f'{path.node} refused: {result.reason}'

    async def _stop(self, body: dict[str, object]) -> dict[str, object]:
        status, result = await self.stops.stop()
        return {**result, 'status': status}

    async def _release(self, body: dict[str, object]) -> dict[str, object]:
        status, result = await self.stops.release()
        return {**result, 'status': status}

    async def _stop_cancel(self, body: dict[str, object]) -> dict[str, object]:
        return self.stops.cancel()

    async def _trial_start(self, body: dict[str, object]) -> dict[str, object]:
        return await self._set('arm_plant', 'autostart', True)

    async def _trial_stop(self, body: dict[str, object]) -> dict[str, object]:
        result = await self._set('arm_plant', 'finish', True)
        if result['ok']:
            result['reason'] = 'the trial ends at the current step (arm_plant finish true)'
        return result

    async def _record_start(self, body: dict[str, object]) -> dict[str, object]:
        if self.recorder.running:
            raise ConsoleError(f'already recording into {self.recorder.path}')
        name = str(body.get('path') or time.strftime('console-%Y%m%d-%H%M%S'))
        if name.startswith('/') or '..' in Path(name).parts:
            raise ConsoleError(f'a bag is named relative to bag_dir {self.bag_dir}, got {name!r}')
        path = (self.bag_dir / name).resolve()
        if path.exists():
            raise ConsoleError(f'{path} exists; a bag is never overwritten')
        lockstep = self.bridge.node.parameters['arm_plant'].get('timing', 'lockstep') \
            == 'lockstep'
        self.recorder.start(path, self.bridge.node.graph_namespace, lockstep)
        return {'ok': True, 'path': str(path), 'reason': f'recording into {path}'}

    async def _record_stop(self, body: dict[str, object]) -> dict[str, object]:
        if not self.recorder.running:
            raise ConsoleError('not recording')
        path = self.recorder.path
        code = await asyncio.get_running_loop().run_in_executor(None, self.recorder.stop)
        return {'ok': code == 0, 'path': str(path),
                'reason': f'bag {path} closed' if code == 0
                else f'the recorder ended with status {code}'}


def stop_paths(stops: StopPaths, reported: dict[str, bool | None]) -> dict[str, dict[str, object]]:
    """
    Return each STOP path as the page shows it: ``state`` latched, not reached or released.

    ``state`` is what the node confirmed to the console's last request of it (not reached
    while unconfirmed); before the console asked anything, what the node reports. ``reported``
    is what the node itself says (its parameter as last heard, else its report; None:
    nothing heard): a ``ros2 param set`` behind the console's back shows there.
    """
    view = stops.view()
    for node, path in view.items():
        known = reported.get(node)
        path['reported'] = None if known is None else ('latched' if known else 'released')
        if path['state'] is None:
            path['state'] = path['reported']
    return view


def _join(parts: dict[str, str]) -> str:
    """Return the JSON object of ``parts`` (each key's value as JSON text)."""
    return '{' + ','.join(f'{json.dumps(key)}:{text}' for key, text in parts.items()) + '}'


def _brief(body: dict[str, object]) -> str:
    text = json.dumps(body, separators=(',', ':'))
    return text if len(text) <= 200 else text[:200] + '...'


def _finite(value: object) -> Any:
    """JSON without NaN/inf (the browser's JSON.parse refuses them): null instead."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def console_token() -> str:
    token = os.environ.get(TOKEN_ENV, '')
    if token:
        if len(token) < 16:
            raise SystemExit(f'error: {TOKEN_ENV} must be at least 16 characters')
        return token
    return secrets.token_urlsafe(24)


async def serve(node: ConsoleNode, bridge: Bridge, params: ConsoleParameters, token: str,
                foxglove_url: str | None = None) -> None:
    logger = node.get_logger()
    server = ConsoleServer(bridge, token, params.host, params.port,
                           params.update_rate, Path(params.bag_dir),
                           log=logger.info, warn=logger.warning,
                           stop_deadline=params.stop_deadline)
    server.foxglove_url = foxglove_url
    url = await server.start()
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    where = node.graph_namespace or '/'
    logger.info(f'watching the graph in {where}; serving on {url}')
    print(f'exosuit_console: watching the graph in {where}\n'
          f'  read-only:  {url}\n'
          f'  to steer:   {url}?token={token}\n'
          f'  (POST /api/stop and /api/release with "Authorization: Bearer {token}")'
          + (f'\n  Foxglove:   {foxglove_url}  (read-only)' if foxglove_url else ''),
          flush=True)
    if params.host not in ('127.0.0.1', 'localhost', '::1'):
        logger.warning(f'serving beyond this machine on {params.host}: anyone who reaches '
                       'it can watch the trial (steering still needs the token)')
    if params.url_file:  # with the token: readable by this user only
        path = Path(params.url_file)
        fd = os.open(path.with_name(path.name + '.part'), os.O_WRONLY | os.O_CREAT | os.O_TRUNC,
                     0o600)
        with os.fdopen(fd, 'w') as f:
            f.write(f'{url}?token={token}\n')
        os.replace(path.with_name(path.name + '.part'), path)
    try:
        await stop.wait()
    finally:
        await server.stop()


def main(argv: Sequence[str] | None = None) -> int:
    from exosuit_control.ros.nodes.runner import apply_process_options
    from exosuit_control.ros.params import ParameterError
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog='exosuit_console', description=__doc__.split('\n\n')[0])
    parser.add_argument('--nice', type=int, default=0, metavar='N',
                        help='lower the CPU priority of this process by N (default: 0)')
    parser.add_argument('--executor', choices=('events', 'single'), default='single',
                        help='accepted like every node executable takes it; the console always '
                        'spins its own single-threaded loop (console.bridge)')
    options = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    apply_process_options(options)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = bridge = endpoint = None
    try:
        node = ConsoleNode()
        params = ParameterSet(node, PARAMETERS, ConsoleParameters).current  # none is live
        token = console_token()
        bridge = Bridge(node.context, node, params.spin_rate)
        if params.foxglove:
            from exosuit_control.console.foxglove_endpoint import FoxgloveEndpoint

            endpoint = FoxgloveEndpoint(params.host, params.foxglove_port)
            bridge.on_spin = functools.partial(endpoint.publish, node.latest)
            node.get_logger().info(f'Foxglove endpoint on {endpoint.url}')
        bridge.start()
        asyncio.run(serve(node, bridge, params, token,
                          None if endpoint is None else endpoint.url))
    except ParameterError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:  # the port is taken, say
        print(f'error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        pass
    finally:
        if bridge is not None:
            bridge.stop()
        if endpoint is not None:
            endpoint.stop()
        if node is not None:
            node.destroy_node()
        rclpy.utilities.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())


__all__ = ['ConsoleServer', 'GRAPH_NODES', 'main']
