# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A warm node process: one sweep's trials, one after another, each on nodes made afresh.

``exosuit_suit --nodes ... --warm`` starts like any node process (imports, ``rclpy.init``, its
DDS participant) and then takes its orders from the process that started it, one JSON object a
line on standard input, answering one a line on its standard output (anything else the process
prints goes to standard error, its log):

``{"build": {NODE: [ARG, ...], ...}}``
    Make these nodes (of the process's ``--nodes``) with these node arguments (``--ros-args
    --params-file ...``, what a fresh process would get), add them to the executor and spin
    them. Answer ``{"up": [NODE, ...]}``, or ``{"error": REASON}`` (a refused parameter: what a
    fresh process prints before it exits with 2).
``{"clear": true}``
    Destroy the nodes. Answer ``{"idle": true}`` once they are gone (collected too: a destroyed
    lifecycle node stays in the ROS graph until its Python object is).
end of input
    Destroy the nodes and exit 0 (as do SIGINT and SIGTERM, at any time).

What is kept from one trial to the next is what does not depend on it: the interpreter with its
imports, the context and its participant, and each node's rcl node (``ros.kept``: endpoints made
on a node the domain knows are matched at once, a new node's up to a second late). Every node is
a new object made from its parameters, its parameter files read as a new process reads them; the
sweep's warm-graph test checks that the bags and the summary are the same bit for bit.

Orders come through a pipe only the parent holds, never over ROS: no process on the domain can
make a host build, clear or reconfigure anything.
"""

from __future__ import annotations

from collections.abc import Sequence
import faulthandler
import functools
import gc
import json
import os
import queue
import signal
import sys
import threading
from typing import IO

from exosuit_control.params.registry import SHORT_NAMES
from exosuit_control.ros import interrupts
from exosuit_control.ros.kept import KeptNodes, node_options
from exosuit_control.ros.nodes.registry import node_class
from exosuit_control.ros.nodes.runner import hand_to_nodes, make_executor
from exosuit_control.ros.params import ParameterError
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future
from rclpy.utilities import ok, try_shutdown

WAIT = 0.05
"""s an idle host waits for an order, and a spinning one spins between two looks at them."""


def _answers() -> IO[str]:
    """Return the pipe to the parent (standard output); standard output goes to the log now."""
    answers = os.fdopen(os.dup(sys.stdout.fileno()), 'w', buffering=1)
    sys.stdout.flush()
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    return answers


def _read_orders(fd: int, orders: queue.SimpleQueue[bytes | None]) -> None:
    """
    Put each line read from ``fd`` on ``orders`` (None at its end).

    Read from the descriptor, not ``sys.stdin``: a thread blocked in a buffered read holds the
    buffer's lock, and Python's finalisation, at the host's exit on a signal, aborted on it
    (``could not acquire lock for <stdin> at interpreter shutdown``, exit -6).
    """
    pending = b''
    while chunk := os.read(fd, 65536):
        *lines, pending = (pending + chunk).split(b'\n')
        for line in lines:
            if line.strip():
                orders.put(line + b'\n')
    if pending.strip():
        orders.put(pending)
    orders.put(None)


class Host:
    """The nodes of one trial, made and destroyed on orders (``serve``)."""

    def __init__(self, names: Sequence[str], executor_kind: str, answers: IO[str]) -> None:
        self.names, self.executor_kind, self.answers = list(names), executor_kind, answers
        self.nodes: list[Node] = []
        self.kept = KeptNodes()
        """The nodes' rcl nodes, from one trial to the next."""
        self.executor: Executor | None = None
        """The trial's own executor, made with its nodes: one that has had nodes removed and
        others added crashed the process here (rclpy 7.1.6's EventsExecutor, SIGSEGV)."""

    def reserve(self) -> None:
        """Make the nodes' rcl nodes now, before the first trial (``KeptNodes.reserve``)."""
        for name in self.names:  # with the arguments of a build, parameter files read apart
            self.kept.reserve(name, SHORT_NAMES.get(name, name), ['--ros-args'])

    def answer(self, **reply: object) -> None:
        self.answers.write(json.dumps(reply) + '\n')

    def obey(self, line: bytes) -> None:
        """Carry out one order; any mistake in it is answered, never raised."""
        try:
            order = json.loads(line)
        except ValueError:
            self.answer(error=f'not JSON: {line[:80]!r}')
            return
        if not isinstance(order, dict):
            self.answer(error=f'an order is a JSON object, got {line[:80]!r}')
        elif 'build' in order:
            self.build(order['build'])
        elif order.get('clear') is True:
            self.clear()
            self.answer(idle=True)
            # The last trial's objects (a lifecycle node is in a reference cycle) go now, not
            # in the next trial's loop, and after the answer: the parent has the trial's
            # summary to make meanwhile. Their rcl nodes are kept: their end changes no graph.
            gc.collect()
        else:
            self.answer(error=f'unknown order {sorted(order)}; orders: build, clear')

    def build(self, nodes: object) -> None:
        if self.nodes:
            self.answer(error='nodes already built: clear them first')
            return
        if not (isinstance(nodes, dict) and set(nodes) <= set(self.names) and nodes
                and all(isinstance(a, list) and all(isinstance(s, str) for s in a)
                        for a in nodes.values())):
            self.answer(error=f'build takes {{NODE: [ARG, ...]}} of {self.names}')
            return
        try:
            for name, args in nodes.items():
                cli_args, overrides = node_options(args, name)
                self.nodes.append(self.kept.make(name, cli_args, functools.partial(
                    node_class(name), cli_args=cli_args, parameter_overrides=overrides)))
        except (ParameterError, RuntimeError) as refused:
            self.clear()
            self.answer(error=str(refused))
            return
        self.executor = make_executor(self.executor_kind)
        for node in self.nodes:
            self.executor.add_node(node)
        # As a node process does once (runner.freeze_start_up_objects), undone by ``clear``;
        # collected since the last trial (``obey``), so only this build's garbage is frozen.
        gc.freeze()
        self.answer(up=[n.get_name() for n in self.nodes])

    def clear(self) -> None:
        gc.unfreeze()  # so that the collector can have the nodes destroyed below
        if self.executor is not None:  # first, as a trial in-process does (trials.live)
            self.executor.shutdown()
            self.executor = None
        nodes, self.nodes = self.nodes, []
        while nodes:  # the rcl nodes kept, nothing else
            self.kept.release(nodes.pop())


def serve(names: Sequence[str], executor_kind: str) -> int:
    """Take orders on standard input until it ends or a signal comes (module docstring)."""
    answers = _answers()
    faulthandler.register(signal.SIGUSR1)  # where it is, in its log, should it stop answering
    orders: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
    threading.Thread(target=_read_orders, args=(sys.stdin.fileno(), orders),
                     daemon=True).start()
    host = Host(names, executor_kind, answers)
    host.reserve()
    stop: Future = Future()

    def end(_: object = None) -> None:
        if not stop.done():
            stop.set_result(None)

    try:
        # Every signal deferred, idle or spinning: raised at once, it could land in a
        # finaliser the collector runs (``Future.__del__``, seen here), where Python prints
        # and drops it, and the host, its signals ignored from then on, waited for SIGKILL.
        with interrupts.deferred(wake=end):
            while ok() and not stop.done():
                if host.executor is not None:
                    try:
                        host.executor.spin_until_future_complete(stop, timeout_sec=WAIT)
                    except ExternalShutdownException:
                        raise
                    except Exception as exc:  # the process boundary, as in runner.spin
                        if not ok():
                            raise
                        hand_to_nodes(host.nodes, exc)
                    wait = 0.0
                else:
                    wait = WAIT
                try:
                    line = orders.get(timeout=wait) if wait else orders.get_nowait()
                except queue.Empty:
                    continue
                if line is None:
                    break
                host.obey(line)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        interrupts.shutting_down()
        host.clear()
        host.kept.destroy()
        try_shutdown()
    return 0
