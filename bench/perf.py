# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The project's control loop against bare rclpy, measured in the same run: prints the figures.

    .venv/bin/python bench/perf.py [--repeat 3] [--duration 4] [--only lockstep,realtime,...]
        [--json PATH] [--markdown]

Every project figure comes with the bare-rclpy baseline of the same layout (``bench/bare.py``:
the graph's loop topics, message types and QoS, nothing else), measured in the same repeat, and
their ratio; each repeat runs bare and project back to back so that both see the same load.
Figures are medians over the repeats with [min–max].

* ``lockstep``: steps/s of an AGC trial at 3 kg (4000 steps) for the deployments ``separate``
  (four node processes + the trial's observer), ``board``, ``one`` (one ``exosuit_suit``
  process) and ``in-process`` (every node and the observer in the trial's process), against
  the bare loop as three processes, as ``plant | controller+transmission`` and in one process.
  Also CPU % and peak RSS of every node process (from the trial summary).
* ``realtime``: the plant on a wall timer at 500 Hz and 1 kHz: on-time % (command back before
  the next tick), loop latency p50/p99/max, tick jitter, per deployment, against the bare loop
  of the same layout; CPU % and peak RSS of each process.
* ``pure``: µs per call of the pure layer (``bench/pure.py``).
* ``sweep``: wall time of the default sweep (none/GC/AGC × 0/3/5/10 kg × 4 s at 1 kHz) run
  in-process, one trial after another, start-up included.

Nothing here is a test: it prints what it measures.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import contextlib
from dataclasses import asdict
import json
import math
import os
from pathlib import Path
import platform
import re
import statistics
import sys
import tempfile
import threading
import time
from typing import Any

from exosuit_control.trials.config import node_parameters, TrialConfig

# exosuit_control is the installed package (scripts/bootstrap), as in the node processes.
from exosuit_control.trials.deployment import parse_deployment
from exosuit_control.trials.graph import isolated_domain, NodeGraph
from exosuit_control.trials.live import ros_context, run_trial, set_parameters
from exosuit_control.trials.procstat import cpu_seconds, peak_rss_mb
import pure  # bench/pure.py, next to this script

ROOT = Path(__file__).resolve().parent.parent
BARE = str(ROOT / 'bench' / 'bare.py')
BARE_LAYOUTS = {
    '3 processes': ('plant', 'controller', 'transmission'),
    'plant, controller+transmission': ('plant', 'controller,transmission'),
    '1 process': ('plant,controller,transmission',),
}
"""Bare loop layouts: one entry per process."""
PROJECT_FOR_BARE = {'separate': '3 processes', 'board': 'plant, controller+transmission',
                    'loop': '1 process', 'one': '1 process', 'in-process': '1 process'}
MONITOR_NICE = ', monitor nice 10'
"""Real-time deployments with this suffix start the metabolic monitor (alone in its process,
outside the loop) with ``--nice 10``."""
"""The bare layout a project deployment is compared with (same loop processes)."""
SWEEP = [(c, p) for c in ('none', 'gc', 'agc') for p in (0.0, 3.0, 5.0, 10.0)]
VARIANTS = {'wire': ['--wire'], 'ping': ['--ping'], 'ping, wire': ['--ping', '--wire']}
"""Other bare loops, for context (the baseline is the plain one): the graph's topics on the
project's wire fast path, and a one-message-per-hop ping loop without and with it."""


class CpuSampler:
    """
    Sampler of some processes' CPU time, every 10 ms on a thread.

    It samples so that the CPU used in any window of wall time (``time.monotonic``, the same clock
    in every process) can be read afterwards.
    """

    def __init__(self, pids: dict[str, int]) -> None:
        self.pids = pids
        self.samples: list[tuple[float, dict[str, float]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.samples.append((time.monotonic(),
                                 {n: cpu_seconds(p) for n, p in self.pids.items()}))
            self._stop.wait(0.01)

    def __enter__(self) -> CpuSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def cpu_pct(self, start: float, end: float) -> dict[str, float]:
        inside = [s for s in self.samples if start <= s[0] <= end]
        if len(inside) < 2:
            return dict.fromkeys(self.pids, math.nan)
        (t0, c0), (t1, c1) = inside[0], inside[-1]
        return {n: 100.0 * (c1[n] - c0[n]) / (t1 - t0) for n in self.pids}


def _wait_file(path: Path, graph: NodeGraph, timeout: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while not path.exists():
        graph.check_alive()
        if time.monotonic() > deadline:
            raise RuntimeError(f'bare loop did not finish within {timeout} s')
        time.sleep(0.02)
    return json.loads(path.read_text())


def bare_run(layout: str, timing: str, steps: int, rate: float = 1000.0,
             executor: str = 'events', extra: Sequence[str] = ()) -> dict[str, Any]:
    """One run of the bare loop; the plant's result plus CPU % and peak RSS per process."""
    with isolated_domain() as domain, NodeGraph(domain) as graph, \
            tempfile.TemporaryDirectory(prefix='exosuit-bare-') as tmp:
        result_path = Path(tmp) / 'result.json'
        for roles in BARE_LAYOUTS[layout]:
            graph.start_command(roles.replace(',', '+'), [
                sys.executable, BARE, '--nodes', roles, '--timing', timing, '--rate', str(rate),
                '--steps', str(steps), '--executor', executor, '--result', str(result_path),
                *extra])
        pids = {p.name: p.pid for p in graph.processes}
        with CpuSampler(pids) as sampler:
            result = _wait_file(result_path, graph, 60.0 + 10.0 * steps / rate)
            time.sleep(0.05)  # one more CPU sample after the end of the window
        cpu = sampler.cpu_pct(result['mono_start'], result['mono_end'] + 0.05)
        result['processes'] = {n: {'pid': pid, 'cpu_pct': cpu[n], 'peak_rss_mb': peak_rss_mb(pid)}
                               for n, pid in pids.items()}
        graph.stop()
    return result


def project_lockstep(deployment: str, steps: int, executor: str = 'events') -> dict[str, Any]:
    summary = run_trial(TrialConfig(controller='agc', payload_kg=3.0, duration_s=steps / 1000.0,
                                    deployment=deployment, executor=executor))
    assert summary.run is not None
    return {'steps_per_s': summary.lockstep_steps_per_s,
            'processes': {name: asdict(usage) for name, usage in summary.run.processes.items()},
            'missed': summary.missed_commands}


def project_realtime(deployment: str, rate: float, duration: float,
                     executor: str = 'events', settle: float = 0.5) -> dict[str, Any]:
    """
    Run the graph with the plant on a wall timer; return the plant's timing figures, CPU, RSS.

    ``deployment``: a spec of ``exosuit_control.trials.deployment``, optionally followed by
    ``MONITOR_NICE`` (the monitor's own process started with ``--nice``).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from exosuit_control.ros import qos
    from exosuit_control.ros.nodes.runner import make_executor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    # Every node in real-time mode: the safety watchdogs then run on wall time, as on a suit.
    config = TrialConfig(controller='agc', payload_kg=3.0, duration_s=duration, rate_hz=rate,
                         plant={'timing': 'realtime', 'min_subscribers': 3},
                         controller_params={'timing': 'realtime'}, cable={'timing': 'realtime'})
    parameters = node_parameters(config)
    with isolated_domain() as domain, NodeGraph(domain,
                                                extra_args=['--executor', executor]) as graph:
        spec, niced = (deployment.removesuffix(MONITOR_NICE),
                       deployment.endswith(MONITOR_NICE))
        for group in parse_deployment(spec):
            alone = group == ('metabolic_monitor',)
            graph.start_group({name: parameters[name] for name in group},
                              node_args=['--nice', '10'] if niced and alone else ())
        pids = {p.name: p.pid for p in graph.processes}
        plant: dict[str, str] = {}
        with ros_context(domain) as context:
            watcher = Node('bench_watcher', context=context)

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for status in msg.status:
                    if status.name == 'arm_plant':
                        plant.clear()
                        plant.update((kv.key, kv.value) for kv in status.values)

            watcher.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics,
                                        qos.COMMAND)
            spinner = make_executor('events', context)
            spinner.add_node(watcher)
            deadline = time.monotonic() + 60.0 + 10.0 * duration

            def spin_until(condition: Callable[[], bool], what: str) -> None:
                graph.spin_until(spinner, condition, what, deadline)

            client = AsyncParameterClient(watcher, 'arm_plant')
            spin_until(lambda: client.services_are_ready()
                       and watcher.count_subscribers('/joint_states') >= 3
                       and watcher.count_subscribers('/assist_torque_cmd') >= 1
                       and watcher.count_subscribers('/motor_torque_cmd') >= 1, 'the graph')
            settled = time.monotonic() + settle  # as the bare plant waits after matching
            spin_until(lambda: time.monotonic() > settled, 'settling')
            with CpuSampler(pids) as sampler:
                start = time.monotonic()
                set_parameters(client, [Parameter('autostart', value=True)], spin_until,
                               'autostart')
                spin_until(lambda: plant.get('finished') == 'true', 'the run to finish')
                end = time.monotonic()
                time.sleep(0.05)
            cpu = sampler.cpu_pct(start, end + 0.05)
            result: dict[str, Any] = {k: float(v) for k, v in plant.items()
                                      if k not in ('finished',)}
            result['processes'] = {n: {'pid': pid, 'cpu_pct': cpu[n],
                                       'peak_rss_mb': peak_rss_mb(pid)}
                                   for n, pid in pids.items()}
        graph.stop()
    return result


@contextlib.contextmanager
def wire_switched_off() -> Any:
    """``EXOSUIT_WIRE=0`` for node processes started meanwhile and for nodes built here."""
    from exosuit_control.ros import conversions
    saved = os.environ.get('EXOSUIT_WIRE'), conversions.USE_WIRE
    os.environ['EXOSUIT_WIRE'] = '0'
    conversions.USE_WIRE = False
    try:
        yield
    finally:
        if saved[0] is None:
            os.environ.pop('EXOSUIT_WIRE', None)
        else:
            os.environ['EXOSUIT_WIRE'] = saved[0]
        conversions.USE_WIRE = saved[1]


def sweep_wall() -> float:
    start = time.monotonic()
    for controller, payload in SWEEP:
        summary = run_trial(TrialConfig(controller=controller, payload_kg=payload,
                                        deployment='in-process'))
        if summary.missed_commands != 0:
            raise RuntimeError(f'sweep trial {controller} {payload} kg missed commands')
    return time.monotonic() - start


# -- reporting ---------------------------------------------------------------------------------
def spread(values: Sequence[float]) -> str:
    values = [v for v in values if not math.isnan(v)]
    if not values:
        return 'n/a'
    med = statistics.median(values)
    digits = 3 if abs(med) < 10 else 0 if abs(med) >= 100 else 1
    if len(values) == 1:
        return f'{med:.{digits}f}'
    return f'{med:.{digits}f} [{min(values):.{digits}f}–{max(values):.{digits}f}]'


def machine() -> dict[str, Any]:
    model = ''
    with contextlib.suppress(OSError):
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    from importlib.metadata import version
    return {'cpu': model, 'cores': os.cpu_count(), 'python': platform.python_version(),
            'rclpy': version('ros-jazzy-rclpy'), 'load_average_start': os.getloadavg()[0],
            'date': time.strftime('%Y-%m-%d %H:%M %Z')}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--duration', type=float, default=4.0, help='s of sim time per run')
    parser.add_argument('--only', default='lockstep,realtime,pure,sweep,wire',
                        help='comma-separated sections')
    parser.add_argument('--deployments', default='separate,board,loop,one',
                        help='realtime deployments to measure (each also with the monitor at '
                        'nice 10 where it has a process of its own)')
    parser.add_argument('--json', type=Path, help='write every raw result here')
    parser.add_argument('--from-json', type=Path, nargs='+', metavar='JSON',
                        help='report saved runs instead of measuring (several: their repeats '
                        'pooled, each still paired within its own repeat)')
    parser.add_argument('--verbose', action='store_true', help='CPU and RSS of every run')
    parser.add_argument('--write-docs', action='store_true',
                        help="replace docs/performance.md's tables with this report (needs its "
                        'raw results in the repository: --json or --from-json under bench/)')
    args = parser.parse_args(argv)
    if args.from_json:
        raw = pool([json.loads(path.read_text()) for path in args.from_json])
    else:
        raw = measure(args)
        if args.json:
            args.json.write_text(json.dumps(raw, indent=1))
    text = report(raw, verbose=args.verbose)
    print()
    print(text)
    if args.write_docs:
        sources = list(args.from_json or ([args.json] if args.json else []))
        try:
            names = [str(Path(source).resolve().relative_to(ROOT)) for source in sources]
        except ValueError:
            names = []
        if not names:
            print('--write-docs needs the raw results inside the repository (--json bench/...)',
                  file=sys.stderr)
            return 1
        docs = ROOT / 'docs' / 'performance.md'
        content = docs.read_text()
        begin = f'<!-- performance:begin sources={",".join(names)} -->'
        head, rest = re.split(r'<!-- performance:begin[^>]*-->', content, maxsplit=1)
        _, tail = rest.split('<!-- performance:end -->', 1)
        docs.write_text(f'{head}{begin}\n{text}\n<!-- performance:end -->{tail}')
    return 0


def pool(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Several saved runs as one: every figure's repeats one after another."""
    if len(runs) == 1:
        return runs[0]
    metas = [run.get('meta', {}) for run in runs]
    raw: dict[str, Any] = {'meta': {
        **metas[0], 'date': ' and '.join(m.get('date', '?') for m in metas),
        'repeat': sum(m.get('repeat', 0) for m in metas),
        'command': '; '.join(m.get('command', 'bench/perf.py') for m in metas),
        'load_average_end': metas[-1].get('load_average_end', math.nan)}}
    for run in runs:
        for key, values in run.items():
            if key != 'meta':
                raw.setdefault(key, []).extend(values)
    return raw


def measure(args: argparse.Namespace) -> dict[str, Any]:
    sections = set(args.only.split(','))
    steps = round(args.duration * 1000)
    raw: dict[str, Any] = {'meta': {**machine(), 'repeat': args.repeat,
                                    'duration_s': args.duration,
                                    'command': ' '.join(['bench/perf.py', *sys.argv[1:]])}}

    def record(key: str, value: Any) -> Any:
        raw.setdefault(key, []).append(value)
        print(f'  {key}: {_brief(value)}', flush=True)
        return value

    for r in range(args.repeat):
        print(f'repeat {r + 1}/{args.repeat}', flush=True)
        if 'lockstep' in sections:
            for layout in BARE_LAYOUTS:
                record(f'bare lockstep {layout}', bare_run(layout, 'lockstep', steps))
            record('bare lockstep 1 process (single)',
                   bare_run('1 process', 'lockstep', steps, executor='single'))
            for layout in ('3 processes', '1 process'):
                for variant, extra in VARIANTS.items():
                    record(f'bare lockstep {layout} ({variant})',
                           bare_run(layout, 'lockstep', steps, extra=extra))
            for deployment in ('separate', 'board', 'one', 'in-process'):
                record(f'project lockstep {deployment}', project_lockstep(deployment, steps))
            record('project lockstep in-process (single)',
                   project_lockstep('in-process', steps, executor='single'))
        if 'realtime' in sections:
            for rate in (500.0, 1000.0):
                n = round(args.duration * rate)
                for layout in BARE_LAYOUTS:
                    record(f'bare realtime {rate:g} {layout}',
                           bare_run(layout, 'realtime', n, rate))
                for spec in args.deployments.split(','):
                    variants = [spec] + ([spec + MONITOR_NICE] if ('metabolic_monitor',)
                                         in parse_deployment(spec) else [])
                    for deployment in variants:
                        record(f'project realtime {rate:g} {deployment}',
                               project_realtime(deployment, rate, args.duration))
        if 'wire' in sections:
            for deployment in ('separate', 'in-process'):
                record(f'wire on lockstep {deployment}', project_lockstep(deployment, steps))
                with wire_switched_off():
                    record(f'wire off lockstep {deployment}',
                           project_lockstep(deployment, steps))
        if 'pure' in sections:
            record('pure', pure.measure())
        if 'sweep' in sections:
            record('sweep in-process wall s', sweep_wall())
    raw['meta']['load_average_end'] = os.getloadavg()[0]
    return raw


def _brief(value: Any) -> str:
    if isinstance(value, dict):
        keys = ('steps_per_s', 'on_time_pct', 'latency_p99_ms', 'missed')
        return ', '.join(f'{k} {value[k]:.4g}' for k in keys if k in value)
    return f'{value:.4g}' if isinstance(value, float) else str(value)


def _ratios(raw: dict[str, Any], project: str, bare: str, key: str) -> list[float]:
    return [p[key] / b[key] for p, b in zip(raw.get(project, []), raw.get(bare, []))
            if b[key] > 0]


def _values(raw: dict[str, Any], run: str, key: str) -> list[float]:
    return [x[key] for x in raw.get(run, [])]


def _median(values: Sequence[float]) -> float:
    values = [v for v in values if not math.isnan(v)]
    return statistics.median(values) if values else math.nan


LOCKSTEP_ROWS = (('separate', '3 processes'), ('board', 'plant, controller+transmission'),
                 ('one', '1 process'), ('in-process', '1 process'))


def report(raw: dict[str, Any], verbose: bool = False) -> str:
    meta = raw.get('meta', {})
    lines = [f"Measured {meta.get('date', '?')} with `{meta.get('command', 'bench/perf.py')}` "
             f"on {meta.get('cores', '?')} cores ({meta.get('cpu', '?')}), Python "
             f"{meta.get('python', '?')}, rclpy {meta.get('rclpy', '?')}, Fast DDS; load average "
             f"{meta.get('load_average_start', math.nan):.1f} at the start and "
             f"{meta.get('load_average_end', math.nan):.1f} at the end (the machine is shared). "
             f"{meta.get('repeat', '?')} repeats; median [min–max]; each ratio is taken within "
             'a repeat (project and bare run back to back) and then summarised.', '']
    if 'bare lockstep 3 processes' in raw:
        lines += ['**Lockstep** (AGC at 3 kg, 4000 steps; steps/s of the stepping loop)', '',
                  '| deployment | project steps/s | bare rclpy, same layout | steps/s | ratio |',
                  '|---|---|---|---|---|']
        for deployment, bare in LOCKSTEP_ROWS:
            p, b = f'project lockstep {deployment}', f'bare lockstep {bare}'
            lines.append(f'| {deployment} | {spread(_values(raw, p, "steps_per_s"))} | {bare} | '
                         f'{spread(_values(raw, b, "steps_per_s"))} | '
                         f'{spread(_ratios(raw, p, b, "steps_per_s"))} |')
        p, b = 'project lockstep in-process (single)', 'bare lockstep 1 process (single)'
        single = spread(_values(raw, p, 'steps_per_s'))
        lines.append(f'| in-process, `--executor single` | {single}'
                     f' | 1 process, SingleThreadedExecutor | '
                     f'{spread(_values(raw, b, "steps_per_s"))} | '
                     f'{spread(_ratios(raw, p, b, "steps_per_s"))} |')
        lines += ['', 'Other bare loops in the same runs, for context (steps/s; *wire*: raw '
                  "subscriptions and serialised publishing, the project's fast path; *ping*: one "
                  'message per hop, the kind of loop behind the ceilings quoted in issue 6):', '',
                  '| bare loop | graph topics | graph topics, wire | ping | ping, wire |',
                  '|---|---|---|---|---|']
        for layout in ('3 processes', '1 process'):
            cells = [spread(_values(raw, f'bare lockstep {layout}{v}', 'steps_per_s'))
                     for v in ('', ' (wire)', ' (ping)', ' (ping, wire)')]
            lines.append(f'| {layout} | ' + ' | '.join(cells) + ' |')
        lines.append('')
    realtime = [k for k in raw if k.startswith('project realtime')]
    if realtime:
        lines += ['**Real time** (AGC at 3 kg, 4 s; the plant steps on a wall timer; *on time*: '
                  'the command for a sample came back before the next tick)', '',
                  '| rate | deployment | on time % | bare, same loop layout: on time % | ratio |'
                  ' latency p50 / p99 / max (ms) | bare latency p50 / p99 / max (ms) |'
                  ' tick jitter p99 / max (ms) |', '|---|---|---|---|---|---|---|---|']
        for key in realtime:
            _, _, rate, deployment = key.split(' ', 3)
            bare_layout = PROJECT_FOR_BARE[deployment.removesuffix(MONITOR_NICE)]
            bare = f'bare realtime {rate} {bare_layout}'

            def col(run: str, name: str) -> str:
                return spread(_values(raw, run, name))
            lines.append(
                f'| {rate} Hz | {deployment} | {col(key, "on_time_pct")} | {bare_layout}: '
                f'{col(bare, "on_time_pct")} | {spread(_ratios(raw, key, bare, "on_time_pct"))}'
                f' | {col(key, "latency_p50_ms")} / {col(key, "latency_p99_ms")} / '
                f'{col(key, "latency_max_ms")} | {col(bare, "latency_p50_ms")} / '
                f'{col(bare, "latency_p99_ms")} / {col(bare, "latency_max_ms")} | '
                f'{col(key, "tick_jitter_p99_ms")} / {col(key, "tick_jitter_max_ms")} |')
        lines.append('')
    if 'wire on lockstep separate' in raw:
        lines += ['**Wire fast path** (lockstep steps/s with the default wire path and with '
                  '`EXOSUIT_WIRE=0`, message objects, back to back)', '',
                  '| deployment | wire | message objects | ratio |', '|---|---|---|---|']
        for deployment in ('separate', 'in-process'):
            on, off = f'wire on lockstep {deployment}', f'wire off lockstep {deployment}'
            lines.append(f'| {deployment} | {spread(_values(raw, on, "steps_per_s"))} | '
                         f'{spread(_values(raw, off, "steps_per_s"))} | '
                         f'{spread(_ratios(raw, on, off, "steps_per_s"))} |')
        lines.append('')
    process_runs = [k for k in raw if k.startswith(('project', 'bare'))
                    and 'in-process' not in k and '(' not in k
                    and (verbose or k in ('project lockstep separate', 'bare lockstep 3 processes',
                                          'project realtime 1000 separate',
                                          'bare realtime 1000 3 processes',
                                          'project realtime 1000 board',
                                          'project realtime 1000 one'))]
    if process_runs:
        lines += ['**Processes** (CPU % of one core over the stepping window, all threads; peak '
                  'RSS = VmHWM)', '', _process_table(raw, process_runs), '',
                  'In-process trials run inside the bench process, whose memory high-water mark '
                  'is not a node figure; `one` is all four nodes in one process.', '']
    if 'pure' in raw:
        lines += ['**Pure layer** (µs per call, best of 5 passes over the 4000 samples of an '
                  'offline AGC trial at 3 kg)', '', '| computation | µs |', '|---|---|']
        for name in raw['pure'][0]:
            lines.append(f'| {name.removesuffix("_us")} | {spread(_values(raw, "pure", name))} |')
        lines.append('')
    if 'sweep in-process wall s' in raw:
        lines += ['**Default sweep** (none/GC/AGC × 0/3/5/10 kg × 4 s at 1 kHz, in-process, '
                  f'one trial after another, start-up included): '
                  f'{spread(raw["sweep in-process wall s"])} s wall.', '']
    lines += targets(raw)
    return '\n'.join(lines)


def targets(raw: dict[str, Any]) -> list[str]:
    """Issue 6's targets against the medians measured (nothing here is a fixed figure)."""
    rows = []

    def row(what: str, value: float, text: str, ok: bool | None) -> None:
        verdict = '–' if ok is None or math.isnan(value) else ('met' if ok else '**not met**')
        rows.append(f'| {what} | {text} | {verdict} |')

    def ratio(project: str, bare: str, key: str) -> float:
        return _median(_ratios(raw, project, bare, key))

    if 'project lockstep separate' in raw:
        r = ratio('project lockstep separate', 'bare lockstep 3 processes', 'steps_per_s')
        row('separate-process lockstep ≥ 0.8 × bare', r, f'{r:.3f} ×', r >= 0.8)
        r = ratio('project lockstep in-process', 'bare lockstep 1 process', 'steps_per_s')
        row('one-process lockstep ≥ 0.5 × bare (events)', r, f'{r:.3f} × (in-process)', r >= 0.5)
    if 'sweep in-process wall s' in raw:
        w = _median(raw['sweep in-process wall s'])
        row('default sweep in-process ≤ 15 s', w, f'{w:.1f} s', w <= 15.0)
    for variant in ('separate', 'separate' + MONITOR_NICE):
        if f'project realtime 500 {variant}' in raw:
            r = ratio(f'project realtime 500 {variant}', 'bare realtime 500 3 processes',
                      'on_time_pct')
            row('on time at 500 Hz, separate processes ≥ 0.99 × bare', r,
                f'{r:.4f} × (`{variant}`)', r >= 0.99)
    if 'project realtime 1000 one' in raw:
        r = ratio('project realtime 1000 one', 'bare realtime 1000 1 process', 'on_time_pct')
        row('on time at 1 kHz, one process ≥ 0.99 × bare', r, f'{r:.4f} × (`one`)', r >= 0.99)
        best = max((k for k in raw if k.startswith('project realtime 1000 ')),
                   key=lambda k: _median(_values(raw, k, 'on_time_pct')))
        name = best.removeprefix('project realtime 1000 ')
        row('best on-time deployment at 1 kHz', math.inf,
            f"`{name}`: {_median(_values(raw, best, 'on_time_pct')):.1f} %", None)
    if 'project realtime 1000 separate' in raw:
        runs = raw['project realtime 1000 separate']
        cpu = _median([x['processes']['agc_controller']['cpu_pct'] for x in runs])
        bare = _median([x['processes']['controller']['cpu_pct']
                        for x in raw.get('bare realtime 1000 3 processes', [])])
        row('controller node ≤ 15 % of a core at 1 kHz', cpu,
            f'{cpu:.1f} % (bare controller: {bare:.1f} %)', cpu <= 15.0)
    node_runs = [x for k in ('project lockstep separate', 'project realtime 500 separate',
                             'project realtime 1000 separate') for x in raw.get(k, [])]
    if node_runs:
        peak = max(p['peak_rss_mb'] for x in node_runs for p in x['processes'].values())
        shared = [p['peak_rss_mb'] for k in raw if k.startswith('project') and k.endswith(' one')
                  for x in raw[k] for p in x['processes'].values()]
        extra = f'; all four in one process: {max(shared):.1f} MB' if shared else ''
        row('every node process ≤ 80 MB RSS', peak, f'largest single-node process '
            f'{peak:.1f} MB{extra}', peak <= 80.0)
    if not rows:
        return []
    return ['**Targets** (issue 6; medians of the figures above)', '',
            '| target | measured | |', '|---|---|---|', *rows, '']


def _process_table(raw: dict[str, Any], keys: list[str]) -> str:
    lines = ['| run | process | CPU % | peak RSS (MB) |', '|---|---|---|---|']
    for key in keys:
        runs = raw[key]
        for name in runs[0]['processes']:
            cpu = spread([x['processes'][name]['cpu_pct'] for x in runs])
            rss = spread([x['processes'][name]['peak_rss_mb'] for x in runs])
            lines.append(f'| {key} | {name} | {cpu} | {rss} |')
    return '\n'.join(lines)


if __name__ == '__main__':
    raise SystemExit(main())
