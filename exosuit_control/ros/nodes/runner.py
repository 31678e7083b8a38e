# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The Jazzy ``main()`` idiom shared by every node executable.

``rclpy.init`` → build the node → spin → on Ctrl-C, SIGTERM or external shutdown destroy the
node and ``try_shutdown``. The executor is chosen with ``--executor events|single`` before
``--ros-args`` (default: ``events``, rclpy's ``EventsExecutor``, several times cheaper per
message than the ``SingleThreadedExecutor``). ``--nice N`` lowers the process's CPU priority
(``os.nice``): for a node outside the control loop (the metabolic monitor) sharing a machine
with it, so that the loop wins whenever both want the CPU. ``--sched-fifo N`` (default 0: off;
a deployment gives 10) and ``--mlockall`` (default off) ask for real-time scheduling and locked
memory for a process whose nodes run in real time (``exosuit_control.ros.realtime``; one log
line where the OS refuses).

One executor thread per process, on purpose. rclpy 7.1's ``EventsExecutor`` runs every
callback in one thread and ignores callback groups; its ``MultiThreadedExecutor`` honours them
but is the Python executor, several times dearer per message, and with the GIL a second thread
adds no CPU, only a wait for the interpreter lock (5 ms switch interval, a whole 200 Hz step).
So the loop is kept ahead of service traffic by making that traffic cheap instead: every
set-parameters request passes ``control.admission`` first (a flood is refused in ~20 µs a
request, answered, never queued for long; see docs/performance.md).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import gc
import os
import signal
import sys
import time

from exosuit_control.params.table import help_text, Param
from exosuit_control.ros import interrupts, realtime
from exosuit_control.ros.dds import use_suit_profile
from exosuit_control.ros.params import ParameterError
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rclpy.utilities import try_shutdown

EXECUTORS = ('events', 'single')


def make_executor(kind: str, context: Context | None = None) -> Executor:
    if kind == 'events':
        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'executor must be one of {EXECUTORS}, got {kind!r}')


def freeze_start_up_objects() -> None:
    """
    Move everything allocated so far to the collector's permanent generation.

    A node process holds some 40 000 tracked objects after start-up (rclpy, messages, the
    models); a full collection walks them all, 7 ms here, i.e. seven missed ticks at 1 kHz
    whenever it happens. Frozen, they are never walked again; the collector only sees what
    the steps allocate. Done once per process, after the nodes are built.
    """
    gc.collect()
    gc.freeze()


def spin(executor: Executor, context: Context, nodes: Sequence[Node] = ()) -> None:
    """
    Spin until the context shuts down, or SIGINT/SIGTERM (``KeyboardInterrupt``).

    An exception that still escapes the executor (the nodes guard their own callbacks; this is
    for whatever rclpy runs outside them) is handed to the nodes as a failed callback and the
    spin goes on: nothing but a signal, a shutdown or a node's ``request_exit`` (a player that
    has played its bag) ends a node process.

    Not ``executor.spin()``: with rclpy 7.1.6's EventsExecutor an unbounded wait never fires
    timers (checked here), while a wait with a timeout fires them on time. Not ``spin_once``
    either, which comes back to Python after every event: ``spin_until_future_complete`` on a
    future stays in the executor for the whole second, unless a signal completes the future
    (``exosuit_control.ros.interrupts``): then the loop ends between two callbacks.
    """
    stop = Future()

    def end(_: object = None) -> None:
        if not stop.done():
            stop.set_result(None)

    for node in nodes:  # a node that has done its work (trial_player) ends the process
        requested = getattr(node, 'exit_requested', None)
        if isinstance(requested, Future):
            requested.add_done_callback(end)
    with interrupts.deferred(wake=end):
        while context.ok() and not stop.done():
            try:
                executor.spin_until_future_complete(stop, timeout_sec=1.0)
            except ExternalShutdownException:
                raise
            except Exception as exc:  # the process boundary: log, go safe, keep spinning
                if not context.ok():
                    raise
                hand_to_nodes(nodes, exc)


def hand_to_nodes(nodes: Sequence[Node], exc: Exception) -> None:
    """Hand an exception that escaped the executor to each node as a failed callback."""
    for node in nodes:
        failed = getattr(node, 'callback_failed', None)
        if failed is not None:
            failed('the executor', exc)


def drain(executor: Executor, quiet: float = 0.05, limit: float = 1.0) -> None:
    """
    Run what is still queued or on its way.

    Spin until nothing came for ``quiet`` seconds (at most ``limit``). A signal meanwhile is
    deferred like in ``spin``.
    """
    end = time.monotonic() + limit
    with interrupts.deferred():
        while time.monotonic() < end:
            began = time.monotonic()
            executor.spin_once(timeout_sec=quiet)
            if time.monotonic() - began >= quiet:
                return


def add_process_options(parser: argparse.ArgumentParser) -> None:
    """``--executor`` and ``--nice``, the options every node executable takes."""
    parser.add_argument('--executor', choices=EXECUTORS, default='events',
                        help='rclpy executor (default: events)')
    parser.add_argument('--nice', type=int, default=0, metavar='N',
                        help='lower the CPU priority of this process by N (for nodes outside the '
                        'control loop)')
    parser.add_argument('--sched-fifo', type=_priority, default=realtime.DEFAULT_PRIORITY,
                        metavar='PRIORITY',
                        help='real time only: ask for SCHED_FIFO at this priority, 1-99 (a '
                        f'deployment: {realtime.DEPLOYMENT_PRIORITY}); 0: off (default: '
                        f'{realtime.DEFAULT_PRIORITY}; see exosuit_control.ros.realtime)')
    parser.add_argument('--mlockall', action='store_true',
                        help='real time only: lock the process memory (default: off)')


def _priority(text: str) -> int:
    value = int(text)
    if not 0 <= value <= 99:
        raise argparse.ArgumentTypeError(f'a SCHED_FIFO priority is 1-99 (0: off), got {value}')
    return value


def apply_realtime_options(options: argparse.Namespace, nodes: Sequence[Node]) -> None:
    """
    Ask for SCHED_FIFO and locked memory if the options say so and a node runs in real time.

    One log line each, through the first node, says what the OS granted or why not.
    """
    if not (options.sched_fifo or options.mlockall) or not nodes:
        return
    if all(getattr(node, '_lockstep', True) for node in nodes):
        return  # lockstep: its pace is the plant's (realtime.py)
    logger = nodes[0].get_logger()
    lines = ([realtime.request_fifo(options.sched_fifo)] if options.sched_fifo else []) + (
        [realtime.request_locked_memory()] if options.mlockall else [])
    for line in lines:
        (logger.info if 'refused' not in line else logger.warning)(line)


def init(argv: Sequence[str]) -> None:
    """
    ``rclpy.init`` with our signal handlers instead of rclpy's.

    rclpy's shut the context down at once, and a callback still running (a node working
    through queued samples) then fails to publish. Ours end the spin loop between callbacks
    (``spin``); the nodes are destroyed, then the context is shut down.
    """
    interrupts.install()
    use_suit_profile(os.environ)  # before the first participant: Fast DDS reads it once
    rclpy.init(args=list(argv), signal_handler_options=SignalHandlerOptions.NO)


def apply_process_options(options: argparse.Namespace) -> None:
    if options.nice:
        os.nice(options.nice)


def start_process(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """Parse the process options (and ``parser``'s own), apply them, init; return them."""
    add_process_options(parser)
    options = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    apply_process_options(options)
    init(argv)
    return options


def run(make_node: Callable[[], Node], args: Sequence[str] | None = None,
        parameters: Sequence[Param] = ()) -> int:
    """Run a single-node executable: its ``main``; ``--help`` lists its ``parameters``."""
    argv = list(sys.argv if args is None else args)
    prog = os.path.basename(argv[0]) if argv else None
    parser = argparse.ArgumentParser(
        prog=prog, description=(make_node.__doc__ or '').strip().split('\n')[0] or None,
        epilog=help_text(prog or 'NODE', parameters) if parameters else None,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    return run_nodes(lambda options: [make_node()], parser, argv)


def run_nodes(build: Callable[[argparse.Namespace], list[Node]],
              parser: argparse.ArgumentParser, argv: list[str]) -> int:
    """
    Run the nodes of one process on one executor; return the exit status.

    Parse the process options (and ``parser``'s own), init, build the nodes, spin them on one
    executor until Ctrl-C, SIGTERM or shutdown, destroy them.

    ``build`` gets the parsed options and, if it fails midway, destroys what it built.
    """
    options = start_process(parser, argv)
    nodes: list[Node] = []
    executor: Executor | None = None
    status = 0
    signalled = False
    try:
        nodes = build(options)
        apply_realtime_options(options, nodes)
        executor = make_executor(options.executor)
        for node in nodes:
            executor.add_node(node)
        freeze_start_up_objects()
        spin(executor, nodes[0].context, nodes)
    except KeyboardInterrupt:
        signalled = True  # a signal's end is never a restart
        # A node that must not lose what was already sent to it (a recorder) says so.
        if executor is not None and any(getattr(n, 'drain_on_stop', False) for n in nodes):
            drain(executor)  # later signals are ignored (interrupts): it ends within its limit
    except ExternalShutdownException:
        pass
    except ParameterError as exc:
        print(f'error: {exc}', file=sys.stderr)
        status = 2
    finally:
        interrupts.shutting_down()  # no KeyboardInterrupt inside rclpy's destroy and shutdown
        for node in nodes:
            node.destroy_node()
        try_shutdown()
    if not (status or signalled) and any(getattr(n, 'restart_requested', '') for n in nodes):
        restart_process()
    return status


def restart_process() -> None:
    """
    Execute this process again, with the interpreter and arguments it was started with.

    Same PID (whoever started it still waits on it), same environment, a new DDS participant:
    what a node asks for when its inputs stayed deaf after a freeze (``CountingNode.
    request_restart``). Called after the nodes are destroyed and the context shut down.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    for sig in (signal.SIGINT, signal.SIGTERM):  # ignored while ending: not in the new image
        signal.signal(sig, signal.SIG_DFL)
    os.execv(sys.executable, [sys.executable, *sys.orig_argv[1:]])
