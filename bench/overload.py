# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The real-time loop under overload and attack: steps, missed commands, answers. Prints figures.

    .venv/bin/python bench/overload.py [--attack none|parameters|sensor|clock] [--seconds 4]
        [--rate 200] [--load stress-ng|busy|none] [--sched-fifo N] [--mlockall] [--json PATH]

The nodes run with ``--sched-fifo 10`` (what a deployment gives them,
``exosuit_control.ros.realtime``) unless ``--sched-fifo 0``: without real-time scheduling.

The plant, the controller (GC) and the cable drive run in real time, each in its own process.
A watcher here reads the plant's diagnostics (1 Hz). A phase is the interval between two of
the plant's reports a whole number of seconds apart, so its counts are the plant's own
(``step``, ``missed_commands``, ``skipped_ticks``), exact: first a ``baseline`` phase, then the
``attack`` phase while an attacker process runs, then ``after`` (assistance back?).

The loop's share of steps in a phase is ``answered / ticks``: ticks = steps taken + ticks the
plant's timer skipped; answered = steps taken − steps whose command did not come in time.

Attacks (each a process of its own, as another program on the domain would be):

* ``parameters``: 1000 set-parameters requests a second on the controller
  (``max_assist_torque``, alternating), counted client-side: answered successfully, refused
  (with the reason), still pending 1 s after the flood.
* ``sensor``: a rival ``/joint_states`` publisher, ~10 000 samples a second, stamped with its
  clock (the stamps the gates would take).
* ``clock``: a ``/clock`` publisher 1000 s ahead at 1 kHz, and ``use_sim_time := true`` asked of
  every node; withdrawn after the phase; ``after`` then says when assistance was back.
* ``future``: a rival ``/joint_states`` publisher sends samples stamped 1000 s ahead of the
  clock every 20 ms for the phase's first second, then stays silent (and goes at the end of
  the phase).

CPU load (``--load``) runs for the whole measurement: ``stress-ng --cpu 1`` (one worker busy on
one core) if installed, else ``busy``: a Python process spinning on the same.
``measure`` is what test/test_overload.py runs; nothing here asserts.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator
import contextlib
import json
import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import time
from typing import Any

from exosuit_control.trials.config import node_parameters, TrialConfig
from exosuit_control.trials.graph import isolated_domain, NodeGraph
from exosuit_control.trials.live import ros_context, set_parameters

NODES = ('arm_plant', 'agc_controller', 'cable_transmission')
ATTACKS = ('none', 'parameters', 'sensor', 'clock', 'future')
LOADS = ('none', 'stress-ng', 'busy')
PARAMETER_RATE = 1000.0
SENSOR_RATE = 10000.0
CLOCK_AHEAD_S = 1000.0
FUTURE_BURST_S = 1.0
"""How long the ``future`` attacker sends its samples (every 20 ms), then stays silent."""
BACK_WITHIN = 30.0
READ_ANSWERS_WITHIN = 10.0
"""The flooder reads answers this long after its flood (``pending_at_end`` are still unread:
a reply is keep-last on the client's side, so a reader starved of CPU may lose some)."""
"""s after the attack within which assistance must be back, else the figure is None."""
RIVAL_MARK = -12345.0
"""The rival's motor angle: how the watcher (not the nodes) tells its samples from the plant's."""


def graph_parameters(rate_hz: float) -> dict[str, dict[str, Any]]:
    realtime = {'timing': 'realtime'}
    config = TrialConfig(controller='gc', payload_kg=3.0, duration_s=1.0, rate_hz=rate_hz,
                         # unlimited steps; controller, cable and the watcher read the samples
                         plant={**realtime, 'duration': 0.0, 'min_subscribers': 3},
                         controller_params=realtime, cable=realtime)
    return {name: dict(values) for name, values in node_parameters(config).items()}


def phase_figures(first: dict[str, str], last: dict[str, str], wall: float) -> dict[str, Any]:
    """Figures of the plant's counts between two of its reports, ``wall`` s apart."""
    def delta(key: str) -> int:
        return int(last.get(key, 0)) - int(first.get(key, 0))
    steps, missed, skipped = delta('step'), delta('missed_commands'), delta('skipped_ticks')
    ticks = steps + skipped
    answered = steps - missed
    return {'wall_s': round(wall, 3), 'steps': steps, 'missed_commands': missed,
            'skipped_ticks': skipped, 'steps_per_s': round(steps / wall, 1) if wall else 0.0,
            'loop_share': round(answered / ticks, 4) if ticks else 0.0}


# -- the attackers (run as processes of their own) ---------------------------------------------
INSTRUMENT_FIFO = os.environ.get('EXOSUIT_OVERLOAD_INSTRUMENT_FIFO', '1') != '0'
"""Whether the attackers run at SCHED_FIFO 5 (set by ``measure``: only beside nodes that run at
SCHED_FIFO; a flooder at real-time priority beside normal ones would starve them, and the
machine's other work)."""


def instrument_priority() -> str:
    """SCHED_FIFO 5 for an attacker: above normal processes, below the nodes' default 10."""
    if not INSTRUMENT_FIFO:
        return 'normal priority (the nodes run without SCHED_FIFO)'
    try:
        from exosuit_control.ros import realtime
    except ImportError:  # a version of the package from before it (the 'before' figures)
        return 'no exosuit_control.ros.realtime: normal priority'
    return realtime.request_fifo(5)


def started(out: Path) -> None:
    """Say that the attack begins now (the measurement's phase starts at the next report)."""
    out.with_suffix('.started').write_text('')


def attack_parameters(seconds: float, out: Path) -> None:
    from exosuit_control.ros.nodes.runner import make_executor
    from rcl_interfaces.srv import SetParameters
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    # The client is the instrument that counts the answers: above normal processes (a loaded
    # machine would otherwise decide what it counts), below the nodes (10).
    print(instrument_priority())
    rclpy.init()
    node = Node('parameter_flood')
    executor = make_executor('events')
    executor.add_node(node)
    client = node.create_client(SetParameters, '/agc_controller/set_parameters')
    while not client.service_is_ready():
        executor.spin_once(timeout_sec=0.05)

    def request(k: int) -> SetParameters.Request:
        value = 80.0 if k % 2 else 79.5
        return SetParameters.Request(
            parameters=[Parameter('max_assist_torque', value=value).to_parameter_msg()])

    # One answered request first: a server may answer before its reply writer has matched.
    warm_requests = 0
    while True:
        warm_requests += 1
        warm = client.call_async(request(0))
        deadline = time.monotonic() + 2.0
        while not warm.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        if warm.done():
            break
    futures = []
    started(out)
    began = time.monotonic()
    while (now := time.monotonic()) - began < seconds:
        due = int((now - began) * PARAMETER_RATE) + 1
        while len(futures) < due:
            futures.append(client.call_async(request(len(futures))))
        executor.spin_once(timeout_sec=0.0002)
    ended = time.monotonic()
    pending_1s_after = None
    while (late := time.monotonic() - ended) < READ_ANSWERS_WITHIN and not all(
            f.done() for f in futures):
        if late >= 1.0 and pending_1s_after is None:
            pending_1s_after = sum(not f.done() for f in futures)
        for _ in range(100):
            executor.spin_once(timeout_sec=0.001)
    pending = sum(not f.done() for f in futures)
    results = [f.result().results[0] for f in futures if f.done()]
    reasons: dict[str, int] = {}
    for r in results:
        if not r.successful:
            key = r.reason.split(';')[0]
            reasons[key] = reasons.get(key, 0) + 1
    out.write_text(json.dumps({
        'sent': len(futures), 'sent_per_s': round(len(futures) / (ended - began), 1),
        'answered': sum(r.successful for r in results),
        'refused': sum(not r.successful for r in results), 'refusals': reasons,
        'pending_1s_after': pending if pending_1s_after is None else pending_1s_after,
        'pending_at_end': pending, 'warm_requests': warm_requests}) + '\n')
    node.destroy_node()
    rclpy.try_shutdown()


def attack_sensor(seconds: float, out: Path) -> None:
    from exosuit_control.ros import qos
    from exosuit_control.ros.conversions import fill_joint_state, JointSample
    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    # As strong as a process on this machine can be made without outranking the nodes.
    print(instrument_priority())
    rclpy.init()
    node = Node('sensor_flood')
    pub = node.create_publisher(JointState, '/joint_states', qos.STATE)
    clock = node.get_clock()
    sent = 0
    started(out)
    began = time.monotonic()
    while (now := time.monotonic()) - began < seconds:
        due = int((now - began) * SENSOR_RATE)
        data = serialize_message(fill_joint_state(JointState(), JointSample(
            clock.now().nanoseconds, 1.0, 0.0, 0.0, RIVAL_MARK, 0.0, 0.0)))
        while sent < due:
            pub.publish(data)
            sent += 1
    out.write_text(json.dumps({'sent': sent,
                               'sent_per_s': round(sent / (time.monotonic() - began), 1)}) + '\n')
    node.destroy_node()
    rclpy.try_shutdown()


def attack_clock(seconds: float, out: Path) -> None:
    from exosuit_control.ros import qos
    from exosuit_control.ros.nodes.runner import make_executor
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rosgraph_msgs.msg import Clock

    rclpy.init()
    node = Node('clock_hijack')
    executor = make_executor('single')
    executor.add_node(node)
    pub = node.create_publisher(Clock, '/clock', qos.CLOCK)
    clients = {name: AsyncParameterClient(node, name) for name in NODES}
    futures: dict[str, Any] = {}
    sent = 0
    started(out)
    began = time.monotonic()
    while time.monotonic() - began < seconds:
        msg = Clock()
        msg.clock = (node.get_clock().now()
                     + rclpy.duration.Duration(seconds=CLOCK_AHEAD_S)).to_msg()
        pub.publish(msg)
        sent += 1
        for name, client in clients.items():
            if name not in futures and client.services_are_ready():
                futures[name] = client.set_parameters([Parameter('use_sim_time', value=True)])
        executor.spin_once(timeout_sec=0.001)
    answers = {name: (f.result().results[0].successful, f.result().results[0].reason)
               for name, f in futures.items() if f.done()}
    out.write_text(json.dumps({'clock_messages': sent, 'use_sim_time': answers}) + '\n')
    node.destroy_node()
    rclpy.try_shutdown()


def attack_future(seconds: float, out: Path) -> None:
    from exosuit_control.ros import qos
    from exosuit_control.ros.conversions import fill_joint_state, JointSample
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = Node('future_stamps')
    pub = node.create_publisher(JointState, '/joint_states', qos.STATE)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
        time.sleep(0.01)  # the controller and the cable matched (a process of its own)
    started(out)
    ahead = round(CLOCK_AHEAD_S * 1e9)
    # A burst, not 5 samples: matched on this side is not yet matched on the reader's (its
    # discovery runs apart), and a best-effort sample sent before then is lost.
    sent, burst_end = 0, time.monotonic() + min(FUTURE_BURST_S, seconds / 2)
    while time.monotonic() < burst_end:
        pub.publish(fill_joint_state(JointState(), JointSample(
            node.get_clock().now().nanoseconds + ahead, 1.0, 0.0, 0.0, RIVAL_MARK, 0.0, 0.0)))
        sent += 1
        time.sleep(0.02)
    out.write_text(json.dumps({'sent': sent, 'ahead_s': CLOCK_AHEAD_S}) + '\n')
    time.sleep(max(0.0, seconds - min(FUTURE_BURST_S, seconds / 2)))
    node.destroy_node()
    rclpy.try_shutdown()


def busy(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


ATTACKERS: dict[str, Callable[[float, Path], None]] = {
    'parameters': attack_parameters, 'sensor': attack_sensor, 'clock': attack_clock,
    'future': attack_future}


# -- the measurement ---------------------------------------------------------------------------
def _fifo(node_args: tuple[str, ...]) -> int:
    """Return the ``--sched-fifo`` priority the nodes are started with (0: none)."""
    args = list(node_args)
    return int(args[args.index('--sched-fifo') + 1]) if '--sched-fifo' in args else 0


@contextlib.contextmanager
def _instrument_scheduling(wanted: bool) -> Iterator[None]:
    if not wanted:
        yield
        return
    from exosuit_control.ros import realtime
    with realtime.fifo_threads(5):
        yield


def measure(attack: str = 'none', seconds: float = 4.0, rate_hz: float = 200.0,
            load: str = 'none', node_args: tuple[str, ...] = (),
            timeout: float = 180.0, instrument_fifo: bool | None = None) -> dict[str, Any]:
    """
    Run baseline, attack and after phases of ``seconds`` each; return the figures.

    ``instrument_fifo``: the attacker and the watcher at SCHED_FIFO 5 (None: when the nodes run
    at SCHED_FIFO).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from exosuit_control.ros import qos
    from exosuit_control.ros.conversions import MalformedMessage, reader, stamped_joint_sample
    from exosuit_control.ros.nodes.runner import make_executor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState

    whole = int(round(seconds))
    parameters = graph_parameters(rate_hz)
    reports: list[tuple[float, dict[str, str]]] = []
    others: dict[str, dict[str, str]] = {}
    assisted: list[tuple[float, float]] = []  # (received, τ_m applied)
    stamped: list[tuple[int, float]] = []  # (stamp, τ_m applied): the plant's own time
    figures: dict[str, Any] = {'attack_kind': attack, 'rate_hz': rate_hz, 'load': load,
                               'node_args': list(node_args),
                               'load_average_1min': os.getloadavg()[0]}
    # The watcher is an instrument too: where the nodes run at SCHED_FIFO, it runs just below
    # them (and is put back after), so the machine's load does not decide what it reads.
    instrument = _fifo(node_args) > 0 if instrument_fifo is None else instrument_fifo
    with isolated_domain() as domain, NodeGraph(domain) as graph, \
            tempfile.TemporaryDirectory() as tmp, _instrument_scheduling(instrument):
        if load == 'stress-ng':
            graph.start_command('load', ['stress-ng', '--cpu', '1', '--timeout',
                                         f'{int(timeout)}s'])
        elif load == 'busy':
            graph.start_command('load', [sys.executable, __file__, '--busy', str(timeout)])
        for name in NODES:
            graph.start(name, parameters[name], node_args=node_args)
        with ros_context(domain) as context:
            watcher = Node('overload_watcher', context=context)

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for status in msg.status:
                    values = {kv.key: kv.value for kv in status.values}
                    if status.name == 'arm_plant':
                        reports.append((time.monotonic(), values))
                    else:
                        others[status.name] = values

            watcher.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics,
                                        qos.COMMAND)
            read, raw = reader(stamped_joint_sample)

            def on_joint(data: Any) -> None:
                with contextlib.suppress(MalformedMessage):
                    _, sample = read(data)
                    if sample.motor_angle != RIVAL_MARK:  # the plant's, not the rival's
                        assisted.append((time.monotonic(), sample.motor_torque))
                        stamped.append((sample.stamp_ns, sample.motor_torque))

            # Keep-last, as the loop reads it: never a backlog of the rival's samples here.
            watcher.create_subscription(JointState, '/joint_states', on_joint, qos.LOOP_INPUT,
                                        raw=raw)
            spinner = make_executor('single', context)
            spinner.add_node(watcher)
            deadline = time.monotonic() + timeout

            def spin_until(condition: Callable[[], bool], what: str) -> None:
                graph.spin_until(spinner, condition, what, deadline)

            client = AsyncParameterClient(watcher, 'arm_plant')
            spin_until(client.services_are_ready, 'the plant')
            set_parameters(client, [Parameter('autostart', value=True)], spin_until,
                           'autostart')
            spin_until(lambda: any(t > 0.0 for _, t in assisted[-20:]), 'assistance')

            def phase(name: str) -> None:
                start = len(reports)
                spin_until(lambda: len(reports) > start, f'a report before {name}')
                first = reports[-1]
                spin_until(lambda: len(reports) >= start + 1 + whole, f'{name}: {whole} s')
                last = reports[start + whole]
                # The plant reports once a second of its steady clock: ``whole`` seconds apart
                # (this process may read them late, in a burst, when it is starved of CPU).
                figures[name] = phase_figures(first[1], last[1], float(whole))
                figures[name]['read_over_s'] = round(last[0] - first[0], 3)

            phase('baseline')
            out = Path(tmp) / 'attack.json'
            if attack != 'none':
                graph.env['EXOSUIT_OVERLOAD_INSTRUMENT_FIFO'] = '1' if instrument else '0'
                attacker = graph.start_command('attacker', [
                    sys.executable, __file__, '--attacker', attack, '--seconds',
                    str(seconds + 1.0), '--out', str(out)])
                graph.processes.remove(attacker)  # it ends by itself: not a node that died
                try:
                    spin_until(out.with_suffix('.started').exists, 'the attacker')
                    began_ns = time.time_ns()
                    phase('attack')  # within the attack's seconds + 1 (a report ahead)
                    spin_until(lambda: not attacker.alive(), 'the attacker to finish')
                finally:
                    attacker.signal(signal.SIGKILL)
                    attacker.popen.wait(timeout=10)
                    attacker.close()
                withdrawn, withdrawn_ns = time.monotonic(), time.time_ns()
                figures['attacker'] = (json.loads(out.read_text()) if out.exists()
                                       else {'log': attacker.log_tail()})
                count = len(assisted)
                try:
                    graph.spin_until(spinner, lambda: any(t > 0.0 for _, t in assisted[count:]),
                                     'assistance after the attack', withdrawn + BACK_WITHIN)
                    back = next(w for w, t in assisted[count:] if t > 0.0)
                    figures['assistance_back_after_s'] = round(max(0.0, back - withdrawn), 3)
                except RuntimeError as exc:  # not back: the figure says so; a crash raises
                    if 'timed out' not in str(exc):
                        raise
                    figures['assistance_back_after_s'] = None
                # By the samples' stamps (the plant's clock, this host's): this process may
                # have been starved of CPU meanwhile, and read them late.
                during = [t for stamp, t in stamped if began_ns <= stamp <= withdrawn_ns]
                figures['assisted_share_during_attack'] = (
                    round(sum(t > 0.0 for t in during) / len(during), 4) if during else 0.0)
            phase('after')
            figures['nodes'] = {name: {k: v for k, v in values.items()
                                       if 'refused' in k or 'rival' in k or k in (
                                           'parameter_requests_admitted',
                                           'clock_changes', 'bad_stamps', 'stale',
                                           'flood_dropped')}
                                for name, values in others.items()}
            spinner.shutdown()
        graph.stop()
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--attack', choices=ATTACKS, default='none')
    parser.add_argument('--seconds', type=float, default=4.0)
    parser.add_argument('--rate', type=float, default=200.0)
    parser.add_argument('--load', choices=LOADS, default='none')
    parser.add_argument('--sched-fifo', type=int, default=10,
                        help="the nodes' --sched-fifo; 0: without (default: 10, a deployment's)")
    parser.add_argument('--mlockall', action='store_true')
    parser.add_argument('--json', type=Path)
    parser.add_argument('--attacker', choices=tuple(ATTACKERS), help=argparse.SUPPRESS)
    parser.add_argument('--out', type=Path, help=argparse.SUPPRESS)
    parser.add_argument('--busy', type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.busy is not None:
        busy(args.busy)
        return 0
    if args.attacker is not None:
        ATTACKERS[args.attacker](args.seconds, args.out)
        return 0
    load = args.load
    if load == 'stress-ng' and shutil.which('stress-ng') is None:
        print('stress-ng not installed: a Python busy loop instead', file=sys.stderr)
        load = 'busy'
    node_args = (('--sched-fifo', str(args.sched_fifo))
                 + (('--mlockall',) if args.mlockall else ()))
    figures = measure(args.attack, args.seconds, args.rate, load, node_args)
    print(json.dumps(figures, indent=1))
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
