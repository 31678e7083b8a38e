# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Start the node graph as separate processes on an isolated ROS domain, and always stop it.

Used by ``exosuit-trial`` and by the tests; no ``launch`` needed.

* ``isolated_domain()`` hands out a ROS_DOMAIN_ID no other user of this module on the machine
  holds (an exclusive ``flock`` per id), so concurrent trials and test runs never cross-talk.
* ``ros_environment()`` adds that id and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: without it
  Fast DDS multicasts discovery out of every network interface.
* ``executable()`` finds a node the way ``ros2 run`` does: ``<prefix>/lib/exosuit_control/<exe>``
  for the prefix that holds ``share/ament_index/resource_index/packages/exosuit_control``.
* ``NodeGraph`` makes the graph its own deployment key (``key_file``, in its work directory,
  mode 0600) and names it to every process it starts (``$EXOSUIT_KEY_FILE``). It starts
  processes in their own process groups, tied to this process with
  ``PR_SET_PDEATHSIG`` (they die with it even if it is SIGKILLed: ``orphan_guard`` asks for it
  and then execs the node), and on exit stops each with SIGINT, then SIGTERM, then SIGKILL.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
import contextlib
import fcntl
import json
import os
from pathlib import Path
import random
import select
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any, IO, TYPE_CHECKING

from exosuit_control.control.pairing import create_key, KEY_ENV
from exosuit_control.params.common import KEY_PARAMETER
from exosuit_control.params.registry import TABLES
from exosuit_control.ros import interrupts
from exosuit_control.ros.dds import use_suit_profile

if TYPE_CHECKING:  # rclpy is imported where it is used
    from rclpy.context import Context
    from rclpy.executors import Executor
    from rclpy.node import Node

PACKAGE = 'exosuit_control'
NODE_MODULES = {
    'arm_plant': 'exosuit_control.ros.nodes.arm_plant',
    'agc_controller': 'exosuit_control.ros.nodes.agc_controller',
    'cable_transmission': 'exosuit_control.ros.nodes.cable_transmission',
    'metabolic_monitor': 'exosuit_control.ros.nodes.metabolic_monitor',
    'trial_recorder': 'exosuit_control.ros.nodes.trial_recorder',
    'trial_player': 'exosuit_control.ros.nodes.trial_player',
    'exosuit_suit': 'exosuit_control.ros.nodes.suit',
    'exosuit_console': 'exosuit_control.console.server',
}
_LOCK_DIR = Path(tempfile.gettempdir()) / 'exosuit_control-domains'
_MAX_DOMAIN = 101  # highest id whose ports stay clear of the ephemeral range (ROS 2 docs)
_COOLDOWN = 30.0  # s; longer than Fast DDS's default participant lease (20 s)
_HELD = 'held'  # what a lock file says while its id is taken; then, when it was released


@contextlib.contextmanager
def isolated_domain(probe: bool = True) -> Iterator[int]:
    """
    Hold a ROS domain id for the duration of the ``with`` block.

    Other ROS users on the host take no lock file: with ``probe``, an id is only handed out once
    a short listen (``probe_domain``) has seen no ROS node on it, and one that has nodes is left
    alone as if just released (it cools down).

    An id released less than ``_COOLDOWN`` seconds ago is skipped while others are free: a
    participant that died without saying goodbye (SIGKILL) stays in Fast DDS's discovery data
    until its lease runs out (20 s by default), and a new graph on that id would see its ghost
    publishers — which the safety chain rightly treats as rivals. A holder that was itself
    killed (its lock file still says held) released the id when it died, some time before it
    is found free: it counts as released then.
    """
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(range(1, _MAX_DOMAIN + 1))
    random.Random(os.getpid() ^ time.monotonic_ns()).shuffle(ids)
    for cooling_ok in (False, True):
        for domain in ids:
            handle = open(_LOCK_DIR / f'{domain}.lock', 'a+')
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            handle.seek(0)
            text = handle.read().strip()
            if text.startswith(_HELD):
                released = time.time()
                _note(handle, f'{released:.3f}')
            else:
                try:
                    released = float(text or 0.0)
                except ValueError:
                    released = 0.0
            if not cooling_ok and time.time() - released < _COOLDOWN:
                fcntl.flock(handle, fcntl.LOCK_UN)
                handle.close()
                continue
            if probe and probe_domain(domain) is not None:  # in use: leave it be
                _note(handle, f'{time.time():.3f}')
                fcntl.flock(handle, fcntl.LOCK_UN)
                handle.close()
                continue
            _note(handle, f'{_HELD} by {os.getpid()}')
            try:
                yield domain
            finally:
                _note(handle, f'{time.time():.3f}')
                fcntl.flock(handle, fcntl.LOCK_UN)
                handle.close()
            return
    raise RuntimeError(f'no free ROS domain id in 1..{_MAX_DOMAIN}')


def _note(handle: IO[str], text: str) -> None:
    handle.seek(0)
    handle.truncate()
    handle.write(text + '\n')
    handle.flush()


def ros_environment(domain: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy; conflicts with the above
    env['PYTHONUNBUFFERED'] = '1'
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    use_suit_profile(env)
    # The ROS wheels' bootstrapper sets LD_LIBRARY_PATH once and marks it done for every child.
    # Something imported since (the opensim wheel does) may have rewritten LD_LIBRARY_PATH, so
    # let each node process compute its own again.
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    return env


@contextlib.contextmanager
def ros_context(domain: int) -> Iterator[Context]:
    """
    Yield an initialised rclpy context on ``domain``; shut it down on exit.

    Discovery is kept on this host. rcl reads the discovery range and static peers from the
    environment, and only in ``rcl_init``: the ``ROS_`` variables of ``graph.ros_environment``
    are set for that call and put back right after, so the caller's environment (another
    test's domain) stays as it was. Fast DDS reads its profile file once, at the process's first
    participant, which rmw_fastrtps makes with the context's first node, after ``rcl_init``:
    the suit's profile stays set in this process's environment (unless it names its own), as
    a node process's does. Put back with the rest, it was never read: this process's
    participants had Fast DDS's defaults (announced every 3 s, a 20 s lease), and a recorder
    started beside them was matched up to 3 s late (2026-12-25).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import try_shutdown

    def ours(key: str) -> bool:  # what rcl reads at init
        return key.startswith('ROS_')

    use_suit_profile(os.environ)

    wanted = {k: v for k, v in ros_environment(domain).items() if ours(k)}
    saved = {k: v for k, v in os.environ.items() if ours(k)}
    context = Context()
    try:
        for key in saved.keys() - wanted.keys():
            del os.environ[key]
        os.environ.update(wanted)
        rclpy.init(context=context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
    finally:
        for key in wanted.keys() - saved.keys():
            del os.environ[key]
        os.environ.update(saved)
    try:
        yield context
    finally:
        try_shutdown(context=context)


PROBE_TIME = 0.3
"""s ``probe_domain`` listens: Fast DDS announces a participant at once and again every 0.1 s at
first, so on one host an existing node is seen well within it."""


GHOST_TIME = 8.0
"""s a node of a process that just ended may still be in discovery data: the suit's DDS lease
(5 s, ``ros/fastdds_profile.xml``) and its announcement period, with a margin."""


def probe_domain(domain: int, check: Callable[[Node], str | None] | None = None,
                 wait: float = PROBE_TIME, patience: float = 0.0,
                 node: Node | None = None) -> str | None:
    """
    Listen to ``domain`` for ``wait`` seconds; return why it is not free, or None.

    ``check(node)`` says why from the ROS graph the probe's node sees (default: any node on it
    but hidden ones: ``ros.domain.visible_nodes``). With ``patience``, a reason seen is waited
    out for that long more (the nodes of a trial that just ended on this domain, killed or slow
    to say goodbye, leave with their lease): only one that stays is returned.

    ``node``: listen through it (a node of ``domain`` that stays), not a probe of its own. A
    probe destroyed just before a graph starts costs that graph: the endpoints made in the
    next seconds are matched late (the recorder's by the trial's observer 3 s late, measured
    2026-12-25, with the probe in a participant of its own or in the graph's).
    """
    from exosuit_control.ros.domain import visible_nodes
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    def any_node(graph: Node) -> str | None:
        found = visible_nodes(graph)
        return f'nodes {", ".join(found)} on it' if found else None

    with contextlib.ExitStack() as stack:
        if node is None:
            context = stack.enter_context(ros_context(domain))
            node = rclpy.create_node('_exosuit_domain_probe', context=context)
            stack.callback(node.destroy_node)
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        stack.callback(executor.shutdown)
        # To the end of the window even once a reason is seen: the graph may name a node a
        # moment after its endpoints appeared (_NODE_NAME_UNKNOWN_ until then).
        start = time.monotonic()
        while True:
            with interrupts.deferred():
                executor.spin_once(timeout_sec=0.02)
            reason = (check or any_node)(node)
            elapsed = time.monotonic() - start
            # Listened long enough to have heard of what is there: free as soon as nothing is
            # (a ghost gone), not free once something stayed through the patience.
            if elapsed >= wait and (reason is None or elapsed >= wait + patience):
                break
    return reason


def package_prefix(env: Mapping[str, str] | None = None) -> Path | None:
    """Return the install prefix of this package in the ament index, or None."""
    paths = (env or os.environ).get('AMENT_PREFIX_PATH', sys.prefix).split(os.pathsep)
    for prefix in [*paths, sys.prefix]:
        marker = Path(prefix, 'share', 'ament_index', 'resource_index', 'packages', PACKAGE)
        if prefix and marker.is_file():
            return Path(prefix)
    return None


def executable(name: str, env: Mapping[str, str] | None = None) -> list[str]:
    """Command that starts executable ``name`` of this package, as ``ros2 run`` would."""
    prefix = package_prefix(env)
    if prefix is not None:
        exe = prefix / 'lib' / PACKAGE / name
        if os.access(exe, os.X_OK):
            return [str(exe)]
    # Not installed in the ROS layout (e.g. an editable install): run the module directly.
    return [sys.executable, '-m', NODE_MODULES[name]]


def config_file(node: str, env: Mapping[str, str] | None = None) -> Path | None:
    """Return the installed default parameter file of ``node``."""
    prefix = package_prefix(env)
    candidates = [Path(__file__).resolve().parent.parent / 'config' / f'{node}.yaml']
    if prefix is not None:
        candidates.insert(0, prefix / 'share' / PACKAGE / 'config' / f'{node}.yaml')
    return next((c for c in candidates if c.is_file()), None)


def _yaml_scalar(value: object) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if value == value and abs(value) != float('inf') else str(value)
    if isinstance(value, str):
        return json.dumps(value)
    return str(value)


def parameter_yaml(node: str, values: Mapping[str, object]) -> str:
    """
    Return a ``--params-file`` document for ``node`` in any namespace.

    It is keyed ``/**/node``: a plain ``node`` would match only ``/node``; dotted names become
    nested maps.
    """
    tree: dict[str, Any] = {}
    for name, value in values.items():
        *parents, leaf = name.split('.')
        level = tree
        for part in parents:
            level = level.setdefault(part, {})
        level[leaf] = value

    def emit(mapping: Mapping[str, object], indent: int) -> list[str]:
        lines = []
        for key, value in mapping.items():
            if isinstance(value, Mapping):
                lines.append(' ' * indent + f'{key}:')
                lines.extend(emit(value, indent + 2))
            else:
                lines.append(' ' * indent + f'{key}: {_yaml_scalar(value)}')
        return lines

    return '\n'.join([f'/**/{node}:', '  ros__parameters:', *emit(tree, 4)]) + '\n'


def parameter_args(name: str, parameters: Mapping[str, object] | None, workdir: Path,
                   env: Mapping[str, str] | None = None) -> list[str]:
    """
    Return the ``--params-file`` arguments for node ``name``.

    Its installed default config, then ``parameters`` (written to ``workdir``), the same for a
    process or a node in this one.
    """
    args = []
    default = config_file(name, env)
    if default is not None:
        args += ['--params-file', str(default)]
    if parameters:
        overlay = workdir / f'{name}.params.yaml'
        overlay.write_text(parameter_yaml(name, parameters))
        args += ['--params-file', str(overlay)]
    return args


KEYED_NODES = tuple(name for name, table in TABLES.items() if KEY_PARAMETER in table)
"""The nodes on the command hops: those whose table declares ``auth.key_file``."""


def keyed(name: str, parameters: Mapping[str, object] | None,
          key_file: Path) -> Mapping[str, object] | None:
    """
    Return ``parameters`` of node ``name`` with ``auth.key_file`` set to ``key_file``.

    If the node has that parameter: for nodes built in this process (which
    ``$EXOSUIT_KEY_FILE`` in a child's environment does not reach).
    """
    if name not in KEYED_NODES:
        return parameters
    return {**(parameters or {}), KEY_PARAMETER.name: str(key_file)}


_ORPHAN_GUARD = Path(__file__).resolve().with_name('orphan_guard.py')


def dying_with_this_process(cmd: Sequence[str]) -> list[str]:
    """
    ``cmd`` run so that it gets SIGTERM when the calling thread ends (``orphan_guard``).

    Not a ``preexec_fn``: rclpy's threads may be running in this process, and Python code
    between fork and exec can then deadlock the child.
    """
    return [sys.executable, '-S', str(_ORPHAN_GUARD), str(os.getpid()), '--', *cmd]


class NodeProcess:
    def __init__(self, name: str, popen: subprocess.Popen[bytes], log_path: Path,
                 log: IO[bytes]) -> None:
        self.name, self.popen, self.log_path, self._log = name, popen, log_path, log

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def signal(self, sig: int) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.popen.pid, sig)

    def log_tail(self, lines: int = 30) -> str:
        with contextlib.suppress(OSError):
            if not self._log.closed:
                self._log.flush()
            return '\n'.join(self.log_path.read_text(errors='replace').splitlines()[-lines:])
        return ''

    def close(self) -> None:
        for pipe in (self.popen.stdin, self.popen.stdout):
            if pipe is not None:
                with contextlib.suppress(OSError):
                    pipe.close()
        self._log.close()


class WarmHost:
    """
    A warm node process of a graph (``NodeGraph.start_host``): its nodes made per trial.

    ``order`` writes one order to its standard input and reads its answer (module
    ``exosuit_control.ros.nodes.host`` for both).
    """

    def __init__(self, process: NodeProcess, nodes: tuple[str, ...]) -> None:
        self.process, self.nodes = process, nodes
        self._pending = b''

    def order(self, timeout: float, **order: object) -> dict[str, object]:
        """Send ``order``; return the host's answer (``answer``)."""
        self.send(**order)
        return self.answer(timeout)

    def send(self, **order: object) -> None:
        """Send ``order`` (its answer comes from ``answer``)."""
        popen = self.process.popen
        assert popen.stdin is not None
        try:
            popen.stdin.write(json.dumps(order).encode() + b'\n')
            popen.stdin.flush()
        except OSError:
            pass  # it has gone: ``answer`` says so

    def answer(self, timeout: float) -> dict[str, object]:
        """
        Return the host's answer to the oldest order not yet answered.

        Raises ``RuntimeError`` (with the end of its log) if the host exits or does not answer
        within ``timeout`` s.
        """
        popen = self.process.popen
        assert popen.stdout is not None
        deadline = time.monotonic() + timeout
        fd = popen.stdout.fileno()
        while b'\n' not in self._pending:
            left = deadline - time.monotonic()
            ready = select.select([fd], [], [], max(0.0, min(left, 0.1)))[0]
            chunk = os.read(fd, 65536) if ready else b''
            if ready and not chunk or not ready and not self.process.alive():
                raise RuntimeError(f'{self.process.name} exited with status '
                                   f'{popen.poll()}:\n{self.process.log_tail()}')
            if not ready and left <= 0:
                self.process.signal(signal.SIGUSR1)  # the host writes where it is to its log
                time.sleep(0.5)
                raise RuntimeError(f'{self.process.name} did not answer within {timeout:g} s:'
                                   f'\n{self.process.log_tail(60)}')
            self._pending += chunk
        line, self._pending = self._pending.split(b'\n', 1)
        answer: dict[str, object] = json.loads(line)
        return answer


class NodeGraph:
    """Processes of one graph; a context manager that always stops them all."""

    def __init__(self, domain: int, workdir: Path | None = None,
                 extra_args: Sequence[str] = (), namespace: str = '') -> None:
        self.domain = domain
        self.namespace = namespace
        """Every node's namespace ('' : the root), as ``-r __ns:=`` gives it."""
        self.env = ros_environment(domain)
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if workdir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix='exosuit-graph-')
            workdir = Path(self._tmp.name)
        self.workdir = workdir
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.key_file = self.workdir / 'deployment.key'
        """This graph's own deployment key (``control.pairing``), made for it, 0600; every
        process it starts finds it through ``$EXOSUIT_KEY_FILE``."""
        create_key(self.key_file)
        self.env[KEY_ENV] = str(self.key_file)
        self.extra_args = list(extra_args)
        self.processes: list[NodeProcess] = []
        self.failure_logs: dict[str, str] = {}
        """The end of the log of each process that stopped with a status other than 0."""

    def start(self, name: str, parameters: Mapping[str, object] | None = None,
              node_args: Sequence[str] = (), remaps: Sequence[str] = ()) -> NodeProcess:
        """
        Start executable ``name`` with its default config overlaid by ``parameters``.

        And ``remaps``: ``FROM:=TO`` rules.
        """
        cmd = [*executable(name, self.env), *self.extra_args, *node_args, '--ros-args',
               *self.namespace_args(), *(a for rule in remaps for a in ('-r', rule)),
               *parameter_args(name, parameters, self.workdir, self.env)]
        return self.start_command(name, cmd)

    def namespace_args(self) -> list[str]:
        return ['-r', f'__ns:={self.namespace}'] if self.namespace else []

    def start_group(self, nodes: Mapping[str, Mapping[str, object] | None],
                    node_args: Sequence[str] = ()) -> NodeProcess:
        """
        Start several nodes in one ``exosuit_suit`` process (one executor).

        Each with its default config overlaid by its parameters; a single node starts its own
        executable.
        """
        if len(nodes) == 1:
            ((name, parameters),) = nodes.items()
            return self.start(name, parameters, node_args)
        cmd = [*executable('exosuit_suit', self.env), '--nodes', ','.join(nodes),
               *self.extra_args, *node_args, '--ros-args', *self.namespace_args()]
        for name, parameters in nodes.items():
            cmd += parameter_args(name, parameters, self.workdir, self.env)
        return self.start_command('+'.join(nodes), cmd)

    def start_host(self, nodes: Sequence[str]) -> WarmHost:
        """
        Start a warm process for ``nodes`` (``exosuit_suit --warm``): it makes them on orders.

        Each trial ``build``s them with its parameters and ``clear``s them at its end
        (``WarmHost``, ``exosuit_control.ros.nodes.host``).
        """
        cmd = [*executable('exosuit_suit', self.env), '--nodes', ','.join(nodes), '--warm',
               *self.extra_args, '--ros-args', *self.namespace_args()]
        return WarmHost(self.start_command('+'.join(nodes), cmd, orders=True), tuple(nodes))

    def start_command(self, name: str, cmd: Sequence[str], orders: bool = False) -> NodeProcess:
        """
        Start ``cmd`` (any program) in this graph's environment, stopped with the graph.

        In its own process group; it gets SIGTERM if the thread calling this ends first (this
        process SIGKILLed, say), so call it from the thread that owns the graph. ``orders``:
        its standard input and output are pipes to this process (a ``WarmHost``), its log is
        what it writes to standard error.
        """
        log_path = self.workdir / f'{name}.log'
        log = open(log_path, 'wb')
        popen = subprocess.Popen(dying_with_this_process(cmd), env=self.env,
                                 stdin=subprocess.PIPE if orders else subprocess.DEVNULL,
                                 stdout=subprocess.PIPE if orders else log,
                                 stderr=log if orders else subprocess.STDOUT,
                                 process_group=0)
        proc = NodeProcess(name, popen, log_path, log)
        self.processes.append(proc)
        return proc

    def spin_until(self, executor: Executor, condition: Callable[[], bool], what: str,
                   deadline: float) -> None:
        """
        Spin ``executor`` until ``condition`` holds; raise if a node exits or time runs out first.

        That is, if a node process exits first or ``time.monotonic()`` passes ``deadline``.
        """
        while not condition():
            self.check_alive()
            if time.monotonic() > deadline:
                raise RuntimeError(f'timed out waiting for {what}')
            executor.spin_once(timeout_sec=0.05)

    def check_alive(self) -> None:
        """Raise if a node process has exited, with the end of its log."""
        for proc in self.processes:
            if not proc.alive():
                raise RuntimeError(f'{proc.name} exited with status {proc.popen.returncode}:\n'
                                   f'{proc.log_tail()}')

    def stop(self, timeout: float = 5.0, last: Sequence[str] = ()) -> dict[str, int | None]:
        """
        Stop every process (SIGINT, then SIGTERM, then SIGKILL); return exit codes.

        The processes named in ``last`` (a recorder) are stopped once the others have gone, so
        that they still take in what the others sent while stopping.
        """
        first = [p for p in self.processes if p.name not in last]
        for group in (first, [p for p in self.processes if p.name in last]):
            self._stop_processes(group, timeout)
        codes = {}
        for proc in self.processes:
            proc.signal(signal.SIGKILL)  # anything the node itself left in its group
            codes[proc.name] = proc.popen.poll()
            if codes[proc.name] != 0 and proc.name not in self.failure_logs:
                self.failure_logs[proc.name] = proc.log_tail()
            proc.close()
        return codes

    @staticmethod
    def _stop_processes(processes: Sequence[NodeProcess], timeout: float) -> None:
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0),
                          (signal.SIGKILL, 2.0)):
            running = [p for p in processes if p.alive()]
            if not running:
                break
            for proc in running:
                proc.signal(sig)
            deadline = time.monotonic() + wait
            for proc in running:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.popen.wait(timeout=max(0.0, deadline - time.monotonic()))

    def __enter__(self) -> NodeGraph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
        if self._tmp is not None:
            self._tmp.cleanup()
