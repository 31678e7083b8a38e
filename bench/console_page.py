# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What the console's page costs the browser, alone: its CPU per plot update, without a graph.

The real page and the real ``ConsoleServer``, fed by a stand-in for the ROS side that makes
snapshots of a lockstep trial (sines, sim time advancing ``--sim-rate`` times wall time, the
nodes' reports changing once a sim second), open in headless Chromium as ``bench/console.py``
opens it. Nothing else runs, so the page gets the CPU it wants:

    .venv/bin/python bench/console_page.py [--seconds 15] [--plot-rate 20]

Prints the WebSocket frames and plot updates per second the page counted
(``window.consoleStats``), the CPU of Chromium's processes (% of one core, from /proc) and so
Chromium's CPU per plot update, and the server process's own CPU.
"""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any

from exosuit_control.trials.procstat import cpu_seconds

SAMPLES = ('theta', 'theta_ref', 'tau_h', 'tau_a', 'tau_m', 'sigma_hat', 'inertia_hat',
           'damping_hat', 'prediction_error', 'excitation', 'energy', 'power', 'sigma')
REPORT = ('samples', 'malformed', 'stale', 'implausible', 'watchdog_trips', 'internal_errors',
          'restarts', 'published /diagnostics', 'published /parameter_events')


class StandIn:
    """The part of ``console.bridge.Bridge`` the web side uses, making synthetic snapshots."""

    def __init__(self, sim_rate: float) -> None:
        from exosuit_control.console.bridge import GRAPH_NODES
        from exosuit_control.params.registry import TABLES

        self.sim_rate, self.began = sim_rate, time.monotonic()
        self.node = type('Node', (), {})()
        self.node.graph_namespace = ''
        self.node.parameters = {n: {p.name: p.default for p in TABLES[n]} for n in GRAPH_NODES}
        self._nodes_at = -1
        self._nodes: dict[str, Any] = {}

    def snapshot(self) -> dict[str, Any]:
        t = (time.monotonic() - self.began) * self.sim_rate
        samples = {key: [t, (i + 1) * math.sin((i + 1) * t) + 0.1 * math.sin(37.0 * t)]
                   for i, key in enumerate(SAMPLES)}
        if int(t) != self._nodes_at:  # the nodes report once a (sim) second
            self._nodes_at = int(t)
            self._nodes = {name: {
                'level': 0, 'message': 'ok', 'alive': True, 'discovered': True, 'age': 0,
                'values': {key: str(int(t * 1000)) for key in REPORT}}
                for name in self.node.parameters}
        return {'namespace': '/', 'samples': samples, 'nodes': self._nodes,
                'loop': {'step': str(int(t * 1000)), 'steps': '0', 'finished': 'false',
                         'timing': 'lockstep'},
                'stop': False, 'stop_reported': 'false',
                'parameters': self.node.parameters}

    def watched_snapshot(self, max_age: float) -> dict[str, Any]:
        return self.snapshot()

    def submit(self, job: Any) -> concurrent.futures.Future[Any]:
        done: concurrent.futures.Future[Any] = concurrent.futures.Future()
        done.set_result(job())
        return done


async def serve(url_file: Path, sim_rate: float) -> None:
    from exosuit_control.console.server import ConsoleServer

    token = 'bench-' + os.urandom(12).hex()
    server = ConsoleServer(StandIn(sim_rate), token, '127.0.0.1', 0, log=lambda _: None,
                           warn=lambda _: None)
    url = await server.start()
    url_file.write_text(f'{url}?token={token}')
    while True:
        await asyncio.sleep(3600)


def kind(pid: int) -> str:
    """Chromium's process kind, from its command line (it rewrites argv: look for traces)."""
    try:
        text = Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode(
            errors='replace')
    except OSError:
        return 'gone'
    if 'renderer-client-id' in text or '--type=renderer' in text:
        return 'renderer'
    if 'gpu-preferences' in text or '--type=gpu' in text:
        return 'gpu'
    return 'other'  # the browser, chromedriver, utility processes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=15.0)
    parser.add_argument('--plot-rate', type=int, default=0,
                        help="?plot_rate=N (default: the page's own, 20)")
    parser.add_argument('--sim-rate', type=float, default=0.6,
                        help='sim seconds per wall second (0.6: lockstep at 600 steps/s)')
    parser.add_argument('--serve', type=Path, help=argparse.SUPPRESS)  # the server process
    args = parser.parse_args(argv)
    if args.serve is not None:
        asyncio.run(serve(args.serve, args.sim_rate))
        return 0
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from console import page, process_tree

    with tempfile.TemporaryDirectory(prefix='exosuit-page-bench-') as tmp:
        url_file = Path(tmp) / 'url'
        server = subprocess.Popen([sys.executable, __file__, '--serve', str(url_file),
                                   '--sim-rate', str(args.sim_rate)])
        try:
            deadline = time.monotonic() + 60
            while not (url_file.is_file() and url_file.read_text()):
                if server.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError('the page server did not start')
                time.sleep(0.1)
            url = url_file.read_text() + (f'&plot_rate={args.plot_rate}' if args.plot_rate
                                          else '')
            with page(url) as driver:
                time.sleep(3.0)  # past the first frames and the first axis ranges
                pids = process_tree(driver.service.process.pid)
                kinds_of = {pid: kind(pid) for pid in pids}
                stats = driver.execute_script('return window.consoleStats')
                cpu = {pid: cpu_seconds(pid) for pid in (*pids, server.pid)}
                load, began = os.getloadavg()[0], time.monotonic()
                time.sleep(args.seconds)
                wall = time.monotonic() - began
                used = {pid: 100.0 * (cpu_seconds(pid) - c) / wall for pid, c in cpu.items()}
                after = driver.execute_script('return window.consoleStats')
        finally:
            server.terminate()
            server.wait()
    frames = (after['frames'] - stats['frames']) / wall
    plots = (after['plots'] - stats['plots']) / wall
    kinds: dict[str, float] = {}
    for pid in pids:
        kinds[kinds_of[pid]] = kinds.get(kinds_of[pid], 0.0) + used[pid]
    chromium = sum(used[pid] for pid in pids)
    print(f'{time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, {os.cpu_count()} cores, '
          f'load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end; '
          f'{args.seconds:g} s')
    print(f'page: {frames:.1f} frames/s, {plots:.1f} plot updates/s')
    print(f'Chromium: {chromium:.1f} % of a core ('
          + ', '.join(f'{k} {v:.1f} %' for k, v in sorted(kinds.items())) + ')'
          + (f'; {10.0 * chromium / plots:.1f} ms of CPU per plot update, all included'
             if plots > 0 else ''))
    print(f'page server (the console without ROS): {used[server.pid]:.1f} % of a core')
    return 0


if __name__ == '__main__':
    sys.exit(main())
