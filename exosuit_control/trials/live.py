# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A trial run live through the node graph: start, step in lockstep, record, stop.

``LiveTrial`` holds one trial's node processes (or, ``in-process``, its nodes), the observer that
records what they publish and, with a bag, the recorder; ``record_trial`` runs it through and
summarises it (``summary``), ``compare`` runs unassisted, GC and AGC at one payload. Every process
is stopped whatever happens: Ctrl-C, SIGTERM, an error, a node that dies.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import contextlib
from dataclasses import dataclass, field, replace
import functools
import gc
import json
import os
from pathlib import Path
import time
from typing import cast, Protocol, TYPE_CHECKING

from exosuit_control.control.controllers import MODES
from exosuit_control.ros import interrupts
from exosuit_control.ros.recording import (
    DEFAULT_TOPICS,
    MUSCLE_TRUTH_STREAMS,
    MUSCLE_TRUTH_TOPICS,
    recorded_topic,
    Recording,
    STREAMS,
    TRIAL_METADATA_KEY,
    TRIAL_TOPICS,
)
from exosuit_control.ros.requests import answered_any, Resends
from exosuit_control.trials.config import (
    DomainBusy,
    node_parameters,
    ParameterValue,
    TrialConfig,
    TrialError,
)
from exosuit_control.trials.deployment import IN_PROCESS, NODES, parse_deployment
from exosuit_control.trials.graph import (
    GHOST_TIME,
    isolated_domain,
    keyed,
    NodeGraph,
    parameter_args,
    probe_domain,
    ros_context,
    WarmHost,
)
from exosuit_control.trials.procstat import CpuWindow, ProcessUsage
from exosuit_control.trials.summary import (
    bag_info,
    BagInfo,
    Comparison,
    comparison,
    summarise,
    TrialRun,
    TrialSummary,
)

if TYPE_CHECKING:  # rclpy is imported where it is used: `exosuit-trial --help` stays fast
    from exosuit_control.data.bag_process import BagProcess
    from rcl_interfaces.srv import SetParameters
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient


REALTIME_BAGS = (
    'a real-time trial is not recorded by exosuit-trial yet: its recorder waits for a /clock '
    'that a real-time plant does not publish, and its loss check for a count of commands that '
    'the controller, zeroing a silent input every watchdog period, never stops raising; record '
    'a lockstep trial, or run trial_recorder beside the graph yourself (docs/bags.md)')
"""Why ``--bag`` and ``--timing realtime`` do not go together."""
RECORDED_STREAMS = (*TRIAL_TOPICS, '/clock')
"""Topics whose newest stamp tells that the recorder has the trial's last sample."""


WATCHED_TOPICS = RECORDED_STREAMS
"""The trial's topics, each with one publisher at most: a second is another graph's."""


class _Closing(Protocol):
    """The in-process recorder's call a trial makes (``ros.nodes.trial_recorder``)."""

    def close(self) -> None:
        """Close the bag (it stays a node, subscribed: what comes is dropped)."""


@dataclass(frozen=True)
class TrialResult:
    summary: TrialSummary
    recording: Recording
    """What the observer saw, the summary's source (``results`` plots it)."""
    phases: Mapping[str, float] = field(default_factory=dict)
    """Wall time (s) of each phase of the trial, in order (``LiveTrial.phases``)."""

    @property
    def bag(self) -> BagInfo | None:
        """With a bag: its path, storage, message count, size and the recorder's loss check."""
        return None if self.summary.run is None else self.summary.run.bag


class LiveTrial:
    """
    One trial's graph, observer and (with ``bag``) recorder, stopped whatever happens.

    ``start`` waits for the graph (and the recorder) to connect and starts the plant,
    ``wait_finished`` for the last sample, ``wait_recorded`` for the recorder to hold what the
    nodes report publishing, ``stop`` stops every process (SIGINT first: the recorder closes
    its bag). ``run_trial`` does all four; tests use the steps to act in between.
    """

    def __init__(self, config: TrialConfig, bag: Path | str | None = None,
                 storage: str = 'mcap', domain: int | None = None,
                 console: Mapping[str, ParameterValue] | None = None,
                 warm: WarmGraph | None = None) -> None:
        self.config = config
        self.warm = warm
        """The sweep's warm graph to run in (in-process only): its domain, context and
        recorder; the trial's own nodes and observer are made afresh (``WarmGraph``)."""
        if warm is not None and (config.deployment != warm.deployment or console is not None
                                 or warm.namespace != config.namespace
                                 or warm.executor != config.executor
                                 or (bag is not None and warm.storage != storage)):
            raise TrialError('a warm graph runs trials of its deployment, namespace, executor '
                             'and storage, without a console')
        self.console = None if console is None else dict(console)
        """With it, an operator console (``exosuit_console``) starts beside the graph with
        these parameters (``port`` etc.); ``console_url`` is then its URL with the token."""
        self.console_url: str | None = None
        self.foxglove_url: str | None = None
        """The console's Foxglove endpoint (``ws://...``) when its ``foxglove`` is true."""
        self.domain = domain
        """The ROS domain to run on; None: a free one (``graph.isolated_domain``)."""
        self.bag_path = Path(bag) if bag is not None else None
        if self.bag_path is not None and config.timing != 'lockstep':
            raise TrialError(REALTIME_BAGS)
        self.storage = storage
        self.timeout = config.timeout_s or 60.0 + 30.0 * config.duration_s
        self.lockstep = config.timing == 'lockstep'
        self._stack = contextlib.ExitStack()
        self.in_process = config.deployment == IN_PROCESS
        self.processes = () if self.in_process else parse_deployment(config.deployment)
        self.nodes: list[Node] = []
        """The graph's nodes when they run in this process (``in-process``)."""
        self.pids: dict[str, int] = {}
        self.process_stats: dict[str, ProcessUsage] = {}
        """CPU % and peak RSS of each node process over the stepping loop (``procstat``)."""
        self._usage: CpuWindow | None = None
        self.codes: dict[str, int | None] = {}
        self.may_exit: set[str] = set()
        self.rivals_expected = False
        """A test that adds publishers of its own beside the graph's: no foreign-graph watch."""
        """Processes whose exit does not end the trial (a test that kills the recorder)."""
        self._bag_opened = False
        self._built: list[WarmHost] = []
        """The warm graph's processes that hold this trial's nodes (``_build_hosts``)."""
        """The recorder has (or has been started with) this trial's bag."""
        self.phases: dict[str, float] = {}
        """Wall time (s) of each phase so far, in order: ``domain free`` (on a given domain:
        the last trial's nodes gone from discovery), ``entered`` (processes started,
        nodes made), ``connected`` (the observer matched every stream), ``recorder ready``,
        ``started`` (the plant accepted autostart; in-process the nodes step in that spin
        too), ``finished`` (the last sample seen), ``recorded``, ``stopped``; what the bench
        (bench/trial_overhead.py) reports."""
        self._phase_start = time.monotonic()
        self._context: Context | None = None
        """The trial's context when made before its graph (``_domain``)."""
        self.recorder: Node | None = None
        """With a bag, in-process: the recorder, a node of this process (``start_recorder``)."""

    def mark(self, phase: str) -> None:
        """Note the wall time since the last phase ended as ``phase``'s (``phases``)."""
        now = time.monotonic()
        self.phases[phase] = self.phases.get(phase, 0.0) + now - self._phase_start
        self._phase_start = now

    def __enter__(self) -> LiveTrial:
        # Imported here so that `exosuit-trial --help` does not pay for rclpy.
        from exosuit_control.ros.kept import node_options
        from exosuit_control.ros.nodes.observer import TrialObserver
        from exosuit_control.ros.nodes.registry import make_nodes, node_class
        from exosuit_control.ros.nodes.runner import make_executor
        from exosuit_control.ros.params import ParameterError
        from rclpy.task import Future

        stack = self._stack
        try:
            warm = self.warm
            if warm is not None:  # its domain probed once, its graph watched by each trial
                domain = warm.domain
                self.graph = warm.graph
            else:
                # Its writer's process imports while the domain is probed (0.3 s of listening).
                bags = (start_bag_process(stack) if self.in_process and self.bag_path is not None
                        else None)
                domain = self._domain(stack)
                self.graph = stack.enter_context(NodeGraph(
                    domain, extra_args=['--executor', self.config.executor],
                    namespace=self.config.namespace))
            ns = self.config.namespace
            self.context = (warm.context if warm is not None else self._context
                            or stack.enter_context(ros_context(domain)))
            if self.bag_path is not None:
                if warm is not None and warm.opened == self.bag_path:  # opened for this trial
                    warm.opened = None
                    self._bag_opened = True
                elif self.bag_path.exists():
                    raise TrialError(f'{self.bag_path} exists; a bag is never overwritten')
                elif warm is None:
                    self.recorder = start_recorder(
                        stack, self.graph, self.config, self.bag_path, self.storage,
                        self.context if self.in_process else None, bags)
                    self._bag_opened = True
                elif not warm.recording:
                    warm.start_recorder(self.config, self.bag_path)
                    self._bag_opened = True
            if warm is not None:
                self.recorder = warm.recorder_node
            parameters = node_parameters(self.config, recorder=self.bag_path is not None)
            if warm is not None and warm.hosts:
                stack.callback(self._clear_hosts)
                self._build_hosts(parameters)
            else:
                for group in self.processes:
                    self.graph.start_group({name: parameters[name] for name in group})
            if self.console is not None:
                self._start_console()
            stack.callback(self._destroy_nodes)
            for name in (NODES if self.in_process else ()):
                # The same parameter files a node process would get.
                args = ['--ros-args', *self.graph.namespace_args(),
                        *parameter_args(name, keyed(name, parameters[name], self.graph.key_file),
                                        self.graph.workdir)]
                try:
                    if warm is None:
                        self.nodes += make_nodes([name], context=self.context, cli_args=args)
                    else:  # on the rcl node of the last trial's, as a warm node process does
                        cli_args, overrides = node_options(args, name)
                        self.nodes.append(warm.kept.make(name, cli_args, functools.partial(
                            node_class(name), context=self.context, cli_args=cli_args,
                            parameter_overrides=overrides)))
                except ParameterError as refused:  # a node process says it and exits with 2
                    raise TrialError(str(refused)) from None
            streams = ((*STREAMS, *MUSCLE_TRUTH_STREAMS) if self.config.muscle_truth
                       else STREAMS)
            observer = functools.partial(TrialObserver, context=self.context, namespace=ns,
                                         streams=streams)
            if warm is not None:  # on the warm graph's rcl node: its readers matched at once
                self.observer = warm.kept.make('observer', (ns,), observer)
                stack.callback(warm.kept.release, self.observer)
            else:
                self.observer = observer()
                # Destroyed with the trial: a node left to the garbage collector keeps its DDS
                # participant, and the next trial on this domain would see it (a ghost).
                stack.callback(self.observer.destroy_node)
            self.executor = make_executor(self.config.executor, self.context)
            stack.callback(self.executor.shutdown)
            for node in (*self.nodes, self.observer):
                self.executor.add_node(node)
            if warm is not None:  # spun by this trial's executor while it runs
                for node in (warm.node, *([warm.recorder_node] if warm.recorder_node else [])):
                    self.executor.add_node(node)
                    stack.callback(self.executor.remove_node, node)
            elif self.recorder is not None:
                self.executor.add_node(self.recorder)
            # Done only when the watch finds another graph: spin_until_future_complete runs its
            # timeout otherwise (and in-process, with events always queued, the whole trial:
            # hence the watch is a timer of the observer's, not a look between two spins).
            self._idle = Future()
            self._busy: str | None = None
            self.observer.create_timer(self.WATCH_PERIOD, self._watch_domain)
            self.pids = ({IN_PROCESS: os.getpid()} if self.in_process
                         else {p.name: p.pid for p in self.graph.processes})
            self.deadline = time.monotonic() + self.timeout
            self.mark('entered')
        except BaseException:
            stack.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def _domain(self, stack: contextlib.ExitStack) -> int:
        """
        Return the domain to run on: the given one once free of other graphs, or a free one.

        On the given one, the trial's context is made here, and a node on it to listen through
        that stays to the trial's end (``free_domain``).
        """
        if self.domain is None:
            return stack.enter_context(isolated_domain())
        import rclpy

        self._context = stack.enter_context(ros_context(self.domain))
        probe = rclpy.create_node('_exosuit_domain_probe', context=self._context)
        stack.callback(probe.destroy_node)  # with the trial, not before it (``probe_domain``)
        free_domain(self.domain, self.config.namespace, probe)
        self.mark('domain free')
        return self.domain

    CONSOLE_NICE = 5
    """The console's process runs this much nicer than the graph's: the loop wins the CPU."""

    def _start_console(self) -> None:
        """
        Start ``exosuit_console`` in the graph's domain and namespace, stopped with it.

        Waits until it serves and keeps its URL (with the token) in ``console_url``.
        """
        url_file = self.graph.workdir / 'console.url'
        self.graph.start('exosuit_console', {**(self.console or {}), 'url_file': str(url_file)},
                         node_args=['--nice', str(self.CONSOLE_NICE)])
        # Generous: at nice 5 on a loaded machine its start-up (imports) can take a while.
        deadline = time.monotonic() + 180.0
        proc = self.graph.processes[-1]
        while not (url_file.is_file() and url_file.read_text().strip()):
            if not proc.alive():
                raise TrialError(f'exosuit_console exited with status {proc.popen.returncode}:'
                                 f'\n{proc.log_tail()}')
            if time.monotonic() > deadline:
                raise TrialError('timed out waiting for exosuit_console to serve:\n'
                                 f'{proc.log_tail()}')
            time.sleep(0.05)
        self.console_url = url_file.read_text().strip()
        if (self.console or {}).get('foxglove'):
            import urllib.request

            base = self.console_url.split('?')[0]
            with urllib.request.urlopen(f'{base}api/state', timeout=30) as answer:
                self.foxglove_url = json.loads(answer.read()).get('foxglove')

    HOST_TIMEOUT = 120.0
    """s a warm node process may take to make a trial's nodes (OpenSim's model loads)."""
    CLEAR_TIMEOUT = 30.0
    """s it may take to destroy them (~0.1 s unloaded)."""

    def _build_hosts(self, parameters: Mapping[str, Mapping[str, object]]) -> None:
        """Have the warm graph's processes make this trial's nodes, all at once."""
        assert self.warm is not None
        hosts = self.warm.hosts
        for host in hosts:
            host.send(build={name: ['--ros-args', *parameter_args(
                name, parameters[name], self.graph.workdir, self.graph.env)]
                for name in host.nodes})
        self._built = list(hosts)
        errors = []
        for host in hosts:
            try:
                answer = host.answer(self.HOST_TIMEOUT)
            except RuntimeError as lost:
                self.warm.broken = True
                raise TrialError(str(lost)) from None
            if 'error' in answer:  # a node process says it and exits with 2
                errors.append(str(answer['error']))
        if errors:
            raise TrialError('; '.join(errors))

    def _clear_hosts(self) -> None:
        """
        Have the warm graph's processes destroy this trial's nodes (once).

        One that does not (its log's end kept in the graph's ``failure_logs``) breaks the warm
        graph: the sweep starts another for the next trial. This trial's results stand.
        """
        built, self._built = self._built, []
        for host in built:
            host.send(clear=True)
        for host in built:
            try:
                host.answer(self.CLEAR_TIMEOUT)
            except RuntimeError as lost:
                assert self.warm is not None
                self.warm.broken = True
                self.graph.failure_logs[host.process.name] = str(lost)

    def _destroy_nodes(self) -> None:
        nodes, self.nodes = self.nodes, []
        if not nodes:  # node processes: nothing of theirs here to collect
            return
        if self.warm is not None:  # their rcl nodes kept: their end changes no ROS graph
            while nodes:
                self.warm.kept.release(nodes.pop())
            return
        while nodes:  # no name left on a node here for the collection below to miss it
            nodes.pop().destroy_node()
        # A destroyed lifecycle node (controller, cable) stays in the ROS graph until the
        # garbage collector has its Python object (rclpy's state machine, in a reference
        # cycle, holds it): the next trial on the domain would see it as another graph's, and
        # on a warm graph its late end would take the next trial's node of the same name out
        # of the ROS graph (``ros.nodes.host``).
        gc.collect()

    @property
    def final_stamp(self) -> int:
        """
        Return the stamp of the trial's last sample (ns).

        In lockstep it is known; in real time it is the plant's clock at its last tick, which the
        plant reports when it finishes (-1 until then).
        """
        if self.lockstep:
            return self.config.steps * self.config.dt_ns
        return int(self.status('arm_plant').get('last_stamp', -1))

    @property
    def recording(self) -> Recording:
        return self.observer.recording

    def status(self, node: str) -> dict[str, str]:
        return self.recording.diagnostics.get(node, {})

    WATCH_PERIOD = 0.5
    """s between two looks at the domain for another graph (``ros.domain.foreign_graph``)."""

    def _watch_domain(self) -> None:
        """Note (and end the spin) if another graph shares the domain (``ros.domain``)."""
        from exosuit_control.ros.domain import foreign_graph

        if self.rivals_expected or self._busy is not None:
            return
        reason = foreign_graph(self.observer, self.config.namespace, WATCHED_TOPICS)
        if reason is not None:
            self._busy = f'{reason} (ROS domain {self.graph.domain}): the trial stopped'
            self._idle.set_result(None)

    def spin_until(self, condition: Callable[[], bool], what: str,
                   timeout: float | None = None) -> None:
        deadline = self.deadline if timeout is None else time.monotonic() + timeout
        next_check = 0.0
        while not condition():
            now = time.monotonic()
            if now >= next_check:  # waitpid on every process: not on every event
                next_check = now + 0.1
                for proc in self.graph.processes:
                    if not proc.alive() and proc.name not in self.may_exit:
                        raise TrialError(f'{proc.name} exited with status '
                                         f'{proc.popen.returncode}:\n{proc.log_tail()}')
            if self._busy is not None:
                raise DomainBusy(self._busy)
            if now > deadline:
                raise TrialError(f'timed out waiting for {what}')
            # 10 ms at a time, not one event: in-process the executor runs every node's
            # callbacks in between without coming back here.
            with interrupts.deferred():
                self.executor.spin_until_future_complete(self._idle, timeout_sec=0.01)

    def start(self) -> None:
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        self.spin_until(self.observer.connected, 'the graph to connect')
        self.mark('connected')
        if self.bag_path is not None:
            if not self._bag_opened:  # a warm recorder: it closed the last bag, opens ours
                self._recorder_path(str(self.bag_path), custom_data=str(recorder_parameters(
                    self.config, self.bag_path, self.storage)['custom_data']))
                self._bag_opened = True
                self.mark('recorder told')
            self.spin_until(lambda: self._recorder_status().get('ready') == 'true',
                            'the recorder to connect')
            self.mark('recorder ready')
        # The derived streams are volatile and their writers do not wait for readers: the
        # plant starts once they have matched the observer and the recorder (qos.STATE).
        recorded = self.bag_path is not None
        self.spin_until(lambda: self.observer.derived_matched(recorded),
                        "the estimate's and the energy's writers to match the trial's readers")
        client = AsyncParameterClient(self.observer, 'arm_plant')
        self.spin_until(lambda: client.services_are_ready(), 'arm_plant parameter services')
        result = set_parameters(client, [Parameter('autostart', value=True)], self.spin_until,
                                'arm_plant to accept autostart')
        if result is None or not result.results[0].successful:
            raise TrialError(f'arm_plant refused to start: {result}')
        self.mark('started')
        self._usage = CpuWindow(self.pids)
        self._usage.start()

    def wait_finished(self) -> None:
        rec = self.recording
        grace: list[float] = []

        def finished() -> bool:
            # Each stream is reliable and in order: its last sample means all of them.
            final = self.final_stamp
            if not (self.status('arm_plant').get('finished') == 'true' and final in rec.joints
                    and final in rec.human_torque and final in rec.reference
                    and final in rec.energy
                    and (final in rec.metabolic_power or not self.config.muscle_truth)):
                return False
            if final in rec.estimates or self.lockstep:
                return final in rec.estimates
            # Real time: the controller takes the newest sample and may never have seen the
            # last one; its estimate, if it comes, comes within a second.
            if not grace:
                grace.append(time.monotonic())
            return time.monotonic() - grace[0] > 1.0

        self.spin_until(finished, f'the trial to finish ({self.config.steps} steps)')
        self.mark('finished')
        if self._usage is not None:
            self.process_stats = self._usage.stop()  # while the processes still run

    def _recorder_status(self) -> dict[str, str]:
        """Return the recorder's newest status if it is of this trial's bag, else {}."""
        status = self.status('trial_recorder')
        return status if status.get('path') == str(self.bag_path) else {}

    def _recorder_path(self, path: str, **more: str) -> None:
        """Set the warm recorder's ``path`` (``more`` first): close its bag, open ``path``'s."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        client = (self.warm.recorder if self.warm is not None
                  else AsyncParameterClient(self.observer, 'trial_recorder'))
        self.spin_until(lambda: client.services_are_ready(), 'trial_recorder parameter services')
        parameters = [Parameter(k, value=v) for k, v in {**more, 'path': path}.items()]
        result = set_parameters(client, parameters, self.spin_until,
                                f'trial_recorder to take path {path!r}')
        refused = [r.reason for r in (result.results if result is not None else [])
                   if not r.successful]
        if result is None or refused:
            raise TrialError(f'trial_recorder refused path {path!r}: {refused or result}')

    def recorded(self) -> bool:
        """
        Return whether the recorder holds what the trial published.

        That is the last sample of every stream and all that was reported.
        """
        status = self._recorder_status()
        return status.get('complete') == 'true' and all(
            int(status.get(f'newest {recorded_topic(self.config.namespace, topic)}', -1))
            >= self.final_stamp
            for topic in RECORDED_STREAMS
            if topic != '/elbow/acceleration' or self.config.acceleration_published)

    def wait_recorded(self, timeout: float = 10.0) -> bool:
        """Wait (at most ``timeout``) for ``recorded``; False if it did not happen: loss."""
        try:
            self.spin_until(self.recorded, 'the recorder', timeout)
        except TrialError:
            return False
        finally:
            self.mark('recorded')
        return True

    def stop(self) -> dict[str, int | None]:
        """
        Stop every process (the recorder last); return their exit codes.

        On a warm graph nothing stops: the recorder closes this trial's bag and waits for the
        next (``WarmGraph``); the nodes go when the trial's ``with`` ends.
        """
        if self.warm is None:
            self.codes = self.graph.stop(last=('trial_recorder',))
            if self.recorder is not None:  # in-process: its bag closed, whole, here
                cast(_Closing, self.recorder).close()
        else:
            if self.bag_path is not None and self._bag_opened:
                self._recorder_path('')  # answered once the bag is closed
            self._clear_hosts()
            self.codes = {}
        self.mark('stopped')
        return self.codes


def free_domain(domain: int, namespace: str, node: Node | None = None) -> None:
    """
    Raise ``DomainBusy`` if another graph publishes the trial topics on ``domain`` (given).

    Waited out for a while (``GHOST_TIME``): on a domain given to every trial of a sweep, the
    last trial's nodes may still be in discovery data a moment after they ended. ``node``: one
    of the graph's own that stays, to listen through (``probe_domain``).
    """
    from exosuit_control.ros.domain import foreign_graph

    reason = probe_domain(domain, lambda graph: foreign_graph(
        graph, namespace, WATCHED_TOPICS, own=0), patience=GHOST_TIME, node=node)
    if reason is not None:
        raise DomainBusy(f'{reason} (ROS domain {domain}): choose another ROS_DOMAIN_ID, or '
                         'leave it unset for a free one')


class WarmGraph:
    """
    One ROS domain, rclpy context and trial recorder for a sweep's trials (issue 23).

    Each trial on it (``LiveTrial(..., warm=graph)``) has its nodes made afresh, as on a fresh
    graph: same parameters, same state from zero, so the same messages bit for bit. In-process
    they are made in this context, on the trial's own executor; in node processes
    (``deployment``), by warm processes started once here (``exosuit_suit --warm``,
    ``ros.nodes.host``), one per process of the deployment, which make a trial's nodes on its
    orders and destroy them at its end, keeping their rcl nodes for the next (``ros.kept``), as
    this graph keeps the observer's: endpoints on a node the domain knows are matched at once, a
    new node's up to a second late. What it saves is what does not change between trials:
    the domain probe (once here; each trial watches the domain as it runs), the context, the
    node processes' start-up (imports, rclpy, their DDS participants) and the recorder's
    (``trial_recorder`` closes a trial's bag and opens the next one when its ``path`` is set;
    it refuses that while a plant reports a trial running). A trial that fails or trips a
    fault should not leave anything behind for the next: ``run_sweep`` then starts another warm
    graph (and so does a warm process that stopped answering: ``broken``).
    """

    def __init__(self, namespace: str = '', executor: str = 'events', storage: str = 'mcap',
                 domain: int | None = None, deployment: str = IN_PROCESS,
                 first_bag: tuple[TrialConfig, Path] | None = None) -> None:
        self.namespace, self.executor, self.storage = namespace, executor, storage
        self.deployment = deployment
        self._given = domain
        self._first_bag = first_bag
        """The first trial and its bag: the recorder starts with the graph, on that bag."""
        self.recording = False
        """The recorder process runs (started here for ``first_bag``, else by the first trial
        with a bag)."""
        self._bags: BagProcess | None = None
        """The first bag's writer process, started first (``start_bag_process``)."""
        self.recorder_node: Node | None = None
        """The recorder, in-process: a node in this process, its bags written by a child."""
        self.opened: Path | None = None
        """The bag the recorder was started on that no trial has taken yet (``first_bag``)."""
        self.hosts: list[WarmHost] = []
        """The warm node processes (none in-process)."""
        self.broken = False
        """A warm process failed to make or destroy a trial's nodes: start another graph."""
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> WarmGraph:
        with contextlib.ExitStack() as stack:  # all undone if a step fails
            # The first bag's writer imports while the domain is probed (0.3 s of listening).
            self._bags = (start_bag_process(stack) if self.deployment == IN_PROCESS
                          and self._first_bag is not None else None)
            self.domain = (self._given if self._given is not None
                           else stack.enter_context(isolated_domain()))
            self.context = stack.enter_context(ros_context(self.domain))
            import rclpy
            from rclpy.parameter_client import AsyncParameterClient

            # The recorder's parameter client, kept: matched once, not once a trial. Hidden
            # (underscore): no visible node of another graph to the domain checks.
            self.node = rclpy.create_node('_exosuit_warm_graph', context=self.context,
                                          namespace=self.namespace or None)
            stack.callback(self.node.destroy_node)
            if self._given is not None:  # listened to through that node (``probe_domain``)
                free_domain(self._given, self.namespace, self.node)
            self.graph = stack.enter_context(NodeGraph(
                self.domain, extra_args=['--executor', self.executor], namespace=self.namespace))
            if self.deployment != IN_PROCESS:  # starting while this process sets up
                self.hosts = [self.graph.start_host(group)
                              for group in parse_deployment(self.deployment)]
            self._stack = stack
            if self._first_bag is not None:  # so is the recorder, on the first trial's bag
                config, bag = self._first_bag
                if bag.exists():
                    raise TrialError(f'{bag} exists; a bag is never overwritten')
                self.start_recorder(config, bag)
                self.opened = bag
            from exosuit_control.ros.kept import KeptNodes
            from exosuit_control.ros.nodes.observer import TrialObserver
            self.kept = KeptNodes()
            """The rcl nodes of the trials' observers and in-process nodes (``ros.kept``); the
            observer's made now: known to the domain when the first trial's nodes come."""
            stack.callback(self.kept.destroy)
            self.kept.release(self.kept.make('observer', (self.namespace,), lambda: (
                TrialObserver(context=self.context, namespace=self.namespace))))
            if self.deployment == IN_PROCESS:  # and so are the nodes' (a trial's arguments)
                for name in NODES:  # a trial's arguments but its parameter files
                    self.kept.reserve(name, name, ['--ros-args', *self.graph.namespace_args()],
                                      context=self.context)
            self.recorder = AsyncParameterClient(self.node, 'trial_recorder')
            self._stack = stack.pop_all()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def start_recorder(self, config: TrialConfig, bag: Path) -> None:
        """Start the recorder on ``bag``: its process, or in-process its node, for the graph."""
        self.recorder_node = start_recorder(
            self._stack, self.graph, config, bag, self.storage,
            self.context if self.deployment == IN_PROCESS else None, self._bags)
        self.recording = True


class WarmGraphs:
    """
    A run's warm graph, started for its first trial and replaced after a fault.

    A sweep's, or a study worker's for its trials without a bag. ``held`` holds it (closed
    with it); a trial of another deployment, namespace or executor gets another, and so does
    the next trial after a warm node process stopped answering (``WarmGraph.broken``).
    ``after`` drops it when a trial missed a command or left its bag incomplete: nothing of
    that graph for the next trial.
    """

    def __init__(self, held: contextlib.ExitStack, storage: str, domain: int | None) -> None:
        self.held, self.storage, self.domain = held, storage, domain
        self.graph: WarmGraph | None = None
        self._stack: contextlib.ExitStack | None = None

    def for_trial(self, config: TrialConfig, bag: Path | None = None) -> WarmGraph | None:
        """
        Return the warm graph ``config`` runs on: in this process or in node processes.

        ``bag``: the trial's; a new warm graph starts its recorder on it at once.
        """
        graph = self.graph
        if graph is not None and (graph.broken or (
                graph.namespace, graph.executor, graph.deployment) != (
                config.namespace, config.executor, config.deployment)):
            self.drop()
        if self.graph is None:
            self._stack = self.held.enter_context(contextlib.ExitStack())
            self.graph = self._stack.enter_context(WarmGraph(
                config.namespace, config.executor, self.storage, self.domain,
                config.deployment, None if bag is None else (config, bag)))
        return self.graph

    def drop(self) -> None:
        """Stop the warm graph: the next trial starts another."""
        if self._stack is not None:
            self._stack.close()
        self.graph, self._stack = None, None

    def after(self, result: TrialResult) -> None:
        """Drop the graph if ``result``'s trial tripped a fault (a missed command, a bag lost)."""
        if result.summary.missed_commands or (
                result.bag is not None and not (result.bag.complete and result.bag.lost == 0)):
            self.drop()


def set_parameters(client: AsyncParameterClient, parameters: list[Parameter],
                   spin_until: Callable[[Callable[[], bool], str], object],
                   what: str) -> SetParameters.Response | None:
    """
    Call ``client.set_parameters`` until answered (idempotent values only); return the response.

    An answer can be lost while discovery still matches the service's response side
    (``ros.requests``): the request is sent again on that module's short schedule, and the
    first answer to any copy is the answer.
    """
    futures = [client.set_parameters(parameters)]
    resends = Resends(time.monotonic())

    def answered() -> bool:
        if answered_any(futures) is not None:
            return True
        if resends.due(time.monotonic()):
            futures.append(client.set_parameters(parameters))
        return False

    spin_until(answered, what)
    done = answered_any(futures)  # copies still in flight complete futures nobody reads
    return None if done is None else done.result()


def start_bag_process(stack: contextlib.ExitStack) -> BagProcess:
    """Start an in-process recorder's bag writer (``start_recorder``), ended with ``stack``."""
    from exosuit_control.data.bag_process import BagProcess

    return stack.enter_context(BagProcess())


def start_recorder(stack: contextlib.ExitStack, graph: NodeGraph, config: TrialConfig,
                   bag: Path, storage: str, context: Context | None = None,
                   bags: BagProcess | None = None) -> Node | None:
    """
    Start the trial recorder on ``bag``, stopped with ``stack``; in ``context``: in this process.

    Its own process (``trial_recorder``), or with ``context`` a node of this process, which the
    caller spins, returned: an in-process trial's loop then delivers to a reader of its own
    process, not to another process's (which cost it about half its steps/s), and the bag is
    written by a child process (``data.bag_process``), not in the loop's thread. The same
    parameters and arguments either way: sim time from the graph's plant, whose clock is in the
    namespace too. ``bags``: its writer's process, if started already (``start_bag_process``).
    """
    ns = config.namespace
    remaps = [f'/clock:={ns}/clock'] if ns else []
    parameters = recorder_parameters(config, bag, storage)
    if context is None:
        graph.start('trial_recorder', parameters, remaps=remaps)
        return None
    from exosuit_control.ros.nodes.registry import node_class
    from exosuit_control.ros.params import ParameterError

    args = ['--ros-args', *graph.namespace_args(), *(a for r in remaps for a in ('-r', r)),
            *parameter_args('trial_recorder', parameters, graph.workdir)]
    bags = bags or start_bag_process(stack)
    try:
        recorder = node_class('trial_recorder')(bags=bags, context=context, cli_args=args)
    except ParameterError as refused:  # its process says it and exits with 2
        raise TrialError(str(refused)) from None
    stack.callback(recorder.destroy_node)  # the bag closed, before its writer ends
    return recorder


def recorder_parameters(config: TrialConfig, bag: Path,
                        storage: str = 'mcap') -> dict[str, ParameterValue]:
    """
    Return the trial recorder's parameters.

    Sim time stamps, the trial description as metadata (and, in a namespace, its topics).
    """
    recorded = (*DEFAULT_TOPICS, *MUSCLE_TRUTH_TOPICS) if config.muscle_truth else DEFAULT_TOPICS
    topics = {} if not config.namespace and recorded == DEFAULT_TOPICS else {'topics': ' '.join(
        recorded_topic(config.namespace, t) for t in recorded)}
    return {'path': str(bag), 'storage': storage, 'use_sim_time': True, **topics,
            'custom_data': json.dumps({TRIAL_METADATA_KEY: json.dumps(config.to_json())})}


def record_trial(config: TrialConfig, bag: Path | str | None = None,
                 storage: str = 'mcap', domain: int | None = None,
                 console: Mapping[str, ParameterValue] | None = None,
                 announce: Callable[[str], object] = print,
                 warm: WarmGraph | None = None) -> TrialResult:
    """
    Run one trial through the node graph (recording it into ``bag``); return summary and data.

    With ``console`` (its parameters), an operator console watches it; its URL with the token
    is ``announce``d before the trial starts. With ``warm``, on that sweep's warm graph.
    """
    with LiveTrial(config, bag, storage, domain, console, warm) as trial:
        if trial.console_url is not None:
            announce(f'console: {trial.console_url}  (the token in it steers the suit; '
                     'the page without it is read-only)')
        if trial.foxglove_url is not None:
            announce(f'Foxglove: {trial.foxglove_url}  (read-only; open it in Foxglove as a '
                     '"Foxglove WebSocket" connection)')
        trial.start()
        trial.wait_finished()
        if bag is not None and not trial.wait_recorded():
            announce(f'{bag}: the recorder did not show the whole trial held within 10 s; '
                     "the bag's delivery check says what is missing")
        codes = trial.stop()
    run = TrialRun(deployment=config.deployment, exit_codes=codes,
                   failure_logs=dict(trial.graph.failure_logs), pids=dict(trial.pids),
                   processes=dict(trial.process_stats),
                   bag=None if bag is None else bag_info(Path(bag)))
    trial.mark('closed')  # the trial's nodes, observer and context gone
    summary = replace(summarise(config, trial.recording), run=run)
    trial.mark('summary')
    return TrialResult(summary, trial.recording, dict(trial.phases))


def run_trial(config: TrialConfig, bag: Path | str | None = None,
              storage: str = 'mcap', domain: int | None = None,
              console: Mapping[str, ParameterValue] | None = None) -> TrialSummary:
    """Run one trial through the node graph; return its summary."""
    return record_trial(config, bag, storage, domain, console).summary


def compare(base: TrialConfig, log: Callable[[str], object] = print,
            bag_dir: Path | None = None, storage: str = 'mcap',
            domain: int | None = None) -> Comparison:
    """Run unassisted, GC and AGC at one payload; the paper's Table 5 and Fig. 8 measures."""
    trials = {}
    for controller in MODES:
        log(f'  running {controller} at {base.payload_kg:g} kg ...')
        trials[controller] = run_trial(
            replace(base, controller=controller),
            bag=None if bag_dir is None else bag_dir / controller, storage=storage,
            domain=domain)
    return comparison(base.payload_kg, trials)
