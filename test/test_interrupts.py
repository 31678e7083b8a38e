# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Ctrl-C and SIGTERM in the command-line tools and nodes: KeyboardInterrupt, never mid-spin."""

from __future__ import annotations

import os
import signal
import time

from exosuit_control.ros import interrupts
from exosuit_control.trials.deployment import NODES
from exosuit_control.trials.graph import isolated_domain, NodeGraph
import pytest


@pytest.fixture
def installed():
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    interrupts.install()
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_outside_a_deferred_block_interrupts_at_once(installed, sig):
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), sig)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_a_deferred_block_interrupts_when_it_ends(installed, sig):
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts.deferred():
            with interrupts.deferred():  # nested: only the outermost block raises
                os.kill(os.getpid(), sig)
                reached.append('inner')
            reached.append('outer')  # the handler has run by now, and raised nothing
        reached.append('after')
    assert reached == ['inner', 'outer']
    with interrupts.deferred():  # handled once: the next block is not interrupted
        reached.append('next')
    assert reached[-1] == 'next'


def test_after_the_first_signal_later_ones_are_ignored(installed):
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
    os.kill(os.getpid(), signal.SIGINT)  # shutting down: nothing is raised, here or in rclpy
    os.kill(os.getpid(), signal.SIGTERM)
    with interrupts.deferred():
        os.kill(os.getpid(), signal.SIGTERM)  # nor when a block ends


def test_shutting_down_ignores_every_signal(installed):
    interrupts.shutting_down()
    os.kill(os.getpid(), signal.SIGINT)
    os.kill(os.getpid(), signal.SIGTERM)


# A running graph in one process (the four nodes stepping, unlimited), and the signal patterns a
# launch without a terminal, `timeout` or a supervisor send: a second (and third) signal while
# the nodes destroy themselves. Delays in seconds between the signals; the second one lands in
# destroy or shutdown at some of them (before the fix: exit -6, 'terminate called after throwing
# an instance of pybind11::error_already_set', or a KeyboardInterrupt traceback, exit 130).
PATTERNS = {
    'INT INT 1 ms': ((signal.SIGINT, 0.001), (signal.SIGINT, 0.0)),
    'INT INT 10 ms': ((signal.SIGINT, 0.01), (signal.SIGINT, 0.0)),
    'INT INT 30 ms': ((signal.SIGINT, 0.03), (signal.SIGINT, 0.0)),
    'TERM TERM 5 ms': ((signal.SIGTERM, 0.005), (signal.SIGTERM, 0.0)),
    'INT TERM INT 5 ms': ((signal.SIGINT, 0.005), (signal.SIGTERM, 0.005),
                          (signal.SIGINT, 0.0)),
}


@pytest.mark.parametrize('pattern', list(PATTERNS))
def test_repeated_signals_while_a_graph_shuts_down_end_it_cleanly(pattern):
    with isolated_domain() as domain, NodeGraph(domain) as graph:
        proc = graph.start_group(dict.fromkeys(NODES))
        deadline = time.monotonic() + 120.0
        while 'started:' not in proc.log_tail():  # the plant steps: every node spins
            assert proc.alive(), proc.log_tail()
            assert time.monotonic() < deadline, proc.log_tail()
            time.sleep(0.05)
        for sig, then in PATTERNS[pattern]:
            os.kill(proc.pid, sig)
            time.sleep(then)
        code = proc.popen.wait(timeout=60)
        log = proc.log_tail(200)
    assert code == 0, log
    assert 'terminate called' not in log and 'Traceback' not in log, log


RESTARTING = """
import os, sys
from exosuit_control.ros.nodes.common import CountingNode
from exosuit_control.ros.nodes.runner import run

class Restarting(CountingNode):
    def __init__(self):
        super().__init__('restarting')
        start = int(os.environ.get('EXOSUIT_TEST_STARTS', '0'))
        print(f'start {start} pid {os.getpid()} args {sys.argv[1:]}', flush=True)
        os.environ['EXOSUIT_TEST_STARTS'] = str(start + 1)
        self.create_timer(0.05, (lambda: self.request_restart('the test asks')) if start == 0
                          else self.request_exit)

sys.exit(run(Restarting, sys.argv))
"""


def test_a_node_that_asks_for_a_restart_runs_again_in_the_same_process(ros_domain):
    """
    A node asks for a restart (a steady input deaf after a renewal, ``ros.inputs``).

    Its process destroys its nodes, shuts its context down and executes itself again, with the
    same interpreter, arguments and PID; the new process runs as the first did.
    """
    import subprocess
    import sys

    env = {**os.environ}
    env.pop('EXOSUIT_TEST_STARTS', None)
    done = subprocess.run([sys.executable, '-c', RESTARTING, '--executor', 'events'], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    starts = [line.split() for line in done.stdout.splitlines() if line.startswith('start ')]
    assert [s[1] for s in starts] == ['0', '1'], done.stdout
    assert starts[0][3] == starts[1][3]  # the same PID
    assert starts[0][5:] == starts[1][5:] == ["['--executor',", "'events']"]
    assert 'restarting this process: the test asks' in done.stderr
