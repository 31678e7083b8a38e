# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The console's ROS side: one graph's observer, its parameter and lifecycle clients, their thread.

The thread spins them without ever holding up the graph.

``ConsoleNode`` is the trial's observer (``ros.nodes.observer.TrialObserver``) with more streams
(the torque commands, the metabolic power, the excitation measure), a ``LatestRecording`` that
keeps the newest sample of each stream only, and ``qos.CONSOLE`` subscriptions (best effort,
depth 1): DDS keeps the newest sample and drops the rest, and no writer ever waits for the
console. ``Bridge`` runs the node in a thread of its own that wakes ``spin_rate`` times a
second, takes what is there and sleeps; the web side (``console.server``) reads the snapshot it
makes and hands it control requests as jobs (``submit``), whose answers come back as
``concurrent.futures.Future`` s. Nothing of the web side runs in an rclpy callback.

Every control goes through the interfaces a command-line user has: the nodes'
``~/set_parameters`` (``ros2 param set``) and ``~/change_state`` (``ros2 lifecycle set``)
services, so the nodes' own validation answers, with their reasons.
"""

from __future__ import annotations

from collections.abc import Callable
import concurrent.futures
import queue
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from exosuit_control.console.stop import STOP_PATHS
from exosuit_control.params.registry import GRAPH
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import (
    MalformedMessage,
    named_values_parser,
    stamp_to_ns,
)
from exosuit_control.ros.nodes.observer import TrialObserver
from exosuit_control.ros.recording import STREAMS
from exosuit_control.ros.requests import answered_any, Resends
from exosuit_sim.arm import ArmParams
from exosuit_sim.energy import ENERGY_NAMES
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

GRAPH_NODES = GRAPH
"""The nodes of a graph the console watches and steers (in its namespace)."""
MANAGED_NODES = ('cable_transmission',)
"""Nodes with the standard lifecycle services."""
ESTIMATE_NAMES = ('inertia', 'damping', 'sigma', 'prediction_error', 'excitation')
"""/agc/estimate's entries (``agc_controller.ESTIMATE_NAMES``)."""
ALIVE_WITHIN = 3.0
"""A node whose report is older than this (s; they report at 1 Hz) is shown as silent."""
DISCOVERY_WAIT = 5.0
"""Wall seconds a request waits for its service to be discovered (a console just started)
before the console says it is not there."""
CALL_TIMEOUT = 10.0
"""Wall seconds a service call may take before the console says it timed out."""


class ConsoleError(RuntimeError):
    """A control request that could not be made (no such node, service not there, timeout)."""


class Latest:
    """The newest sample of one stream: ``latest[stamp] = value`` keeps only the last."""

    __slots__ = ('stamp', 'value', 'count', '_events')

    def __init__(self, events: list[int]) -> None:
        self.stamp: int | None = None
        self.value: Any = None
        self.count = 0
        self._events = events

    def __setitem__(self, stamp: int, value: object) -> None:
        self.stamp, self.value = stamp, value
        self.count += 1
        self._events[0] += 1


EnergyValue = tuple[float, float, dict[str, tuple[float, float]]]
"""Total energy (J), total power (W), and each term's (energy, power) by its name."""


def energy_and_power(msg: Any) -> tuple[int, EnergyValue]:
    """/metabolic/energy: (stamp, (total energy J, total power W, {term: (energy, power)}))."""
    names = list(msg.name)
    if 'total' not in names or len(msg.position) != len(names) or len(msg.velocity) != len(names):
        raise MalformedMessage('metabolic energy without a total', stamp_to_ns(msg.header.stamp))
    i = names.index('total')
    terms = {name: (float(e), float(p)) for name, e, p in zip(names, msg.position, msg.velocity)
             if name in ENERGY_NAMES}
    return stamp_to_ns(msg.header.stamp), (float(msg.position[i]), float(msg.velocity[i]), terms)


_CONSOLE_PARSERS: dict[str, Callable[[Any], tuple[int, object]]] = {
    '/agc/estimate': named_values_parser(ESTIMATE_NAMES),
    '/metabolic/energy': energy_and_power,
}
CONSOLE_STREAMS: tuple[tuple[str, str, Callable[[Any], tuple[int, object]], str], ...] = (
    *((topic, msgtype, _CONSOLE_PARSERS.get(topic, parse), attr)
      for topic, msgtype, parse, attr in STREAMS),
)
"""The trial observer's streams (``ros.recording.STREAMS``), the estimate read with the
excitation measure and the metabolic stream for its total energy and power. Not the loop's own
topics (``/joint_states``, ``/assist_torque_cmd``, ``/motor_torque_cmd``): every reader of a
topic costs its writer a send, and those writers are the loop's critical path (a lockstep trial
lost a quarter of its steps/s and more with a console reading the two commands too). The torques
shown are those the plant applied (``/ground_truth/joint_states``: τ_a, τ_m over the last
step)."""


class LatestRecording:
    """
    What the observer records, newest only.

    One ``Latest`` per stream, each node's latest report and when it came (monotonic s).
    """

    def __init__(self) -> None:
        self.events = [0]
        """How many samples and reports came: the spin loop takes until nothing more came."""
        events = self.events
        self.joints, self.human_torque, self.reference = (Latest(events), Latest(events),
                                                          Latest(events))
        self.estimates, self.energy = Latest(events), Latest(events)
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.levels: dict[str, int] = {}
        self.heard: dict[str, float] = {}
        self.reports = 0

    def add_diagnostics(self, name: str, values: dict[str, str]) -> None:
        self.diagnostics[name] = values
        self.heard[name] = time.monotonic()
        self.reports += 1
        self.events[0] += 1


_PARAMETER_EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE)


class ConsoleNode(TrialObserver):
    """
    The console's node: the graph's observer, and its nodes' parameter and lifecycle client.

    ``-r __ns:=/left_arm`` watches the graph in /left_arm.
    """

    def __init__(self, context: Context | None = None, namespace: str = '',
                 cli_args: list[str] | None = None) -> None:
        self.latest = LatestRecording()
        # TrialObserver takes the namespace from its argument; a remapped __ns comes through
        # cli_args (rclpy applies it to the node).
        super().__init__(context=context, namespace=namespace, name='exosuit_console',
                         recording=self.latest, streams=CONSOLE_STREAMS, profile=qos.CONSOLE,
                         cli_args=cli_args)
        ns = self.get_namespace().rstrip('/')
        self.graph_namespace = ns
        self._prefix = f'{ns.strip("/")}/' if ns else ''
        self.parameters: dict[str, dict[str, object]] = {n: {} for n in GRAPH_NODES}
        """The graph's nodes' parameters as last heard (GetParameters, /parameter_events)."""
        self.parameter_names: dict[str, list[str]] = {}
        self.set_clients = {n: self.create_client(SetParameters, f'{n}/set_parameters')
                            for n in GRAPH_NODES}
        self.get_clients = {n: self.create_client(GetParameters, f'{n}/get_parameters')
                            for n in GRAPH_NODES}
        self.change_clients = {n: self.create_client(ChangeState, f'{n}/change_state')
                               for n in MANAGED_NODES}
        self.state_clients = {n: self.create_client(GetState, f'{n}/get_state')
                              for n in MANAGED_NODES}
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_parameter_event,
                                 _PARAMETER_EVENTS)
        self.graph_nodes: set[str] = set()
        """Names of the graph's nodes that discovery sees now (in this namespace)."""

    def full_name(self, node: str) -> str:
        return f'{self.graph_namespace}/{node}'

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:  # record_diagnostics, with the level kept
            if self._prefix and not status.name.startswith(self._prefix):
                continue
            name = status.name[len(self._prefix):]
            self.latest.levels[name] = int.from_bytes(status.level, 'little') \
                if isinstance(status.level, bytes) else int(status.level)
        super()._on_diagnostics(msg)

    def _on_parameter_event(self, msg: ParameterEvent) -> None:
        ns, _, node = msg.node.rpartition('/')
        if ns != self.graph_namespace or node not in self.parameters:
            return
        known = self.parameters[node]
        for p in (*msg.new_parameters, *msg.changed_parameters):
            known[p.name] = parameter_value_to_python(p.value)
        for p in msg.deleted_parameters:
            known.pop(p.name, None)
        self.latest.events[0] += 1


class _Call:
    """One service call in flight: its request, the rclpy future, the caller's future."""

    def __init__(self, client: Any, request: object, result: concurrent.futures.Future[object],
                 resend: bool, timeout: float = CALL_TIMEOUT) -> None:
        self.client, self.request, self.result = client, request, result
        self.futures = [client.call_async(request)]
        """Every copy of the request in flight: an idempotent one (a parameter set, which names
        its values) is sent again on ``ros.requests``' schedule until one is answered, as an
        answer can be lost while discovery still matches the response side."""
        now = time.monotonic()
        self.timeout = timeout
        self.deadline = now + timeout
        self.resends = Resends(now) if resend else None

    def forget(self) -> None:
        """Drop the copies still in flight (their answers, if they come, are not wanted)."""
        for future in self.futures:
            if not future.done():
                self.client.remove_pending_request(future)


class Bridge:
    """
    ``ConsoleNode`` spun in a thread of its own: a snapshot for the web side, and its jobs.

    The loop wakes ``spin_rate`` times a second, runs the queued jobs, takes every sample that
    is there (DDS kept the newest of each stream) and sleeps again; while a service call is in
    flight it waits on the node instead, so answers come at once.
    """

    def __init__(self, context: Context, node: ConsoleNode, spin_rate: float = 30.0) -> None:
        self.context, self.node = context, node
        self.period = 1.0 / spin_rate
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(node)
        self._jobs: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self._calls: list[_Call] = []
        self._waiting: list[tuple[Any, object, concurrent.futures.Future[object], bool, float,
                                  float]] = []
        """Requests for a service discovery has not shown yet: (client, request, result,
        resend, until when to wait, how long the call may take then)."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='console-ros', daemon=True)
        self._next_graph_look = 0.0
        self._next_parameter_fetch: dict[str, float] = dict.fromkeys(GRAPH_NODES, 0.0)
        self.spins = 0
        self.watched_until = 0.0
        """Until when (monotonic s) the web side wants a snapshot after every wake-up."""
        self.on_spin: Callable[[], None] | None = None
        """Called in this thread after each wake-up's samples were taken (the Foxglove
        endpoint's ``publish``)."""
        self.latest: tuple[float, dict[str, object]] | None = None
        """(when, snapshot): the newest snapshot, made in this thread; the web side only reads
        the reference, so a page never waits for the ROS thread."""

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.remove_node(self.node)
        self.executor.shutdown()

    # -- the ROS thread -------------------------------------------------------------------------
    def _run(self) -> None:
        events = self.node.latest.events
        while not self._stop.is_set() and self.context.ok():
            began = time.monotonic()
            self._run_jobs()
            try:
                for _ in range(256):  # what came since the last wake-up, then sleep
                    before = events[0]
                    self.executor.spin_once(timeout_sec=0.0)
                    if events[0] == before:
                        break
                while (self._calls or self._waiting) and not self._stop.is_set():
                    self.executor.spin_once(timeout_sec=0.005)
                    self._check_calls()
                    self._run_jobs()
                    if time.monotonic() - began > self.period:
                        break
                self._look_at_graph(began)
                if self.on_spin is not None:
                    self.on_spin()
                if began < self.watched_until:
                    self.latest = (time.monotonic(), self.snapshot())
            except Exception as exc:  # keep watching whatever a callback did
                if not self.context.ok():
                    break
                self.node.get_logger().error(f'console spin failed: {exc!r}')
            self.spins += 1
            self._stop.wait(max(0.0, self.period - (time.monotonic() - began)))

    def _run_jobs(self) -> None:
        while True:
            try:
                job = self._jobs.get_nowait()
            except queue.Empty:
                return
            job()

    def _check_calls(self) -> None:
        now = time.monotonic()
        # Withdrawn by the caller (a cancelled future): not sent, or no more copies sent.
        self._waiting = [w for w in self._waiting if not w[2].cancelled()]
        for call in [c for c in self._calls if c.result.cancelled()]:
            self._calls.remove(call)
            call.forget()
        for waiting in list(self._waiting):
            client, request, result, resend, deadline, timeout = waiting
            if client.service_is_ready():
                self._waiting.remove(waiting)
                self._calls.append(_Call(client, request, result, resend, timeout))
            elif now > deadline:
                self._waiting.remove(waiting)
                result.set_exception(ConsoleError(
                    f'{client.srv_name} is not available (is the node running?)'))
        for call in list(self._calls):
            done = answered_any(call.futures)
            if done is not None:
                self._calls.remove(call)
                call.forget()
                exc = done.exception()
                if exc is not None:
                    call.result.set_exception(exc)
                else:
                    call.result.set_result(done.result())
            elif now > call.deadline:
                self._calls.remove(call)
                call.forget()
                call.result.set_exception(ConsoleError(
                    f'{call.client.srv_name}: no answer within {call.timeout:g} s'))
            elif call.resends is not None and call.resends.due(now):
                call.futures.append(call.client.call_async(call.request))

    def _look_at_graph(self, now: float) -> None:
        """
        Look, once a second, at which of the graph's nodes discovery sees.

        Then fetch the parameters of those whose values the console does not know yet.
        """
        if now < self._next_graph_look:
            return
        self._next_graph_look = now + 1.0
        node = self.node
        ns = node.graph_namespace or '/'
        self.node.graph_nodes = {name for name, namespace in node.get_node_names_and_namespaces()
                                 if namespace == ns and name in GRAPH_NODES}
        for name in GRAPH_NODES:
            if (not node.parameters[name] and now >= self._next_parameter_fetch[name]
                    and node.get_clients[name].service_is_ready()):
                self._next_parameter_fetch[name] = now + 5.0
                self._fetch_parameters(name)

    def _fetch_parameters(self, name: str) -> None:
        from exosuit_control.params.registry import TABLES

        names = [p.name for p in TABLES[name]]
        result: concurrent.futures.Future[object] = concurrent.futures.Future()

        def fetched(f: concurrent.futures.Future[Any]) -> None:
            if f.exception() is None:
                values = f.result().values
                self.node.parameters[name].update(
                    {n: parameter_value_to_python(v) for n, v in zip(names, values)
                     if v.type != 0})
        result.add_done_callback(fetched)
        self._calls.append(_Call(self.node.get_clients[name],
                                 GetParameters.Request(names=names), result, resend=True))

    # -- for the web side -----------------------------------------------------------------------
    def watched_snapshot(self, max_age: float) -> dict[str, object] | None:
        """
        Return the newest snapshot if it is at most ``max_age`` old (s), else None.

        Either way, ask for one after every wake-up for the next 2 s.
        """
        self.watched_until = time.monotonic() + 2.0
        latest = self.latest
        if latest is None or time.monotonic() - latest[0] > max_age:
            return None
        return dict(latest[1])

    def submit(self, job: Callable[[], object]) -> concurrent.futures.Future[Any]:
        """Run ``job`` in the ROS thread; its result (or exception)."""
        done: concurrent.futures.Future[object] = concurrent.futures.Future()

        def run() -> None:
            try:
                done.set_result(job())
            except Exception as exc:
                done.set_exception(exc)
        self._jobs.put(run)
        return done

    def _call(self, client: object, request: object, resend: bool,
              timeout: float | None = None) -> concurrent.futures.Future[object]:
        """
        Call ``client`` with ``request`` from the ROS thread; the answer's future.

        ``timeout``: how long discovery and the call may take each (s; None: ``DISCOVERY_WAIT``
        and ``CALL_TIMEOUT``), after which the future fails with a ``ConsoleError`` naming the
        service.
        """
        result: concurrent.futures.Future[object] = concurrent.futures.Future()

        def start() -> None:
            self._waiting.append((client, request, result, resend,
                                  time.monotonic() + (DISCOVERY_WAIT if timeout is None
                                                      else timeout),
                                  CALL_TIMEOUT if timeout is None else timeout))
        self._jobs.put(start)
        return result

    def set_parameter(self, node: str, name: str, value: object,
                      timeout: float | None = None) -> concurrent.futures.Future[Any]:
        """
        Set a node's parameter, as ``ros2 param set <ns>/node name value`` does.

        The future's result is the node's ``SetParametersResult`` (successful, reason);
        ``timeout`` as ``_call`` takes it.
        """
        if node not in self.node.set_clients:
            raise ConsoleError(f'no node {node!r} in this graph: one of {", ".join(GRAPH_NODES)}')
        request = SetParameters.Request(parameters=[typed(node, name, value).to_parameter_msg()])
        return self._call(self.node.set_clients[node], request, resend=True, timeout=timeout)

    def change_state(self, node: str, transition: str) -> concurrent.futures.Future[Any]:
        """``ros2 lifecycle set <ns>/node transition``: the result's ``success``."""
        if node not in self.node.change_clients:
            raise ConsoleError(f'{node!r} has no lifecycle: only {", ".join(MANAGED_NODES)}')
        request = ChangeState.Request(transition=Transition(label=transition))
        return self._call(self.node.change_clients[node], request, resend=False)

    def get_state(self, node: str) -> concurrent.futures.Future[object]:
        return self._call(self.node.state_clients[node], GetState.Request(), resend=True)

    def snapshot(self) -> dict[str, object]:
        """
        Return what the page shows, now.

        The newest sample of every stream (sim seconds), every node's report and liveness,
        the parameters, the loop's health.
        """
        node, rec = self.node, self.node.latest
        samples: dict[str, object] = {}

        def put(key: str, latest: Latest, value: object) -> None:
            if latest.stamp is not None:
                samples[key] = [latest.stamp * 1e-9, value]

        j = rec.joints
        if j.value is not None:
            put('theta', j, j.value.angle)
            put('tau_a', j, j.value.assist_torque)
            put('tau_m', j, j.value.motor_torque)
        if rec.reference.value is not None:
            put('theta_ref', rec.reference, rec.reference.value)
        if rec.human_torque.value is not None:
            put('tau_h', rec.human_torque, rec.human_torque.value)
        est = rec.estimates.value
        if est is not None:
            put('sigma_hat', rec.estimates, est[2])
            put('inertia_hat', rec.estimates, est[0])
            put('damping_hat', rec.estimates, est[1])
            put('prediction_error', rec.estimates, est[3])
            if est[4] >= 0.0:
                put('excitation', rec.estimates, est[4])
        if rec.energy.value is not None:
            put('energy', rec.energy, rec.energy.value[0])
            put('power', rec.energy, rec.energy.value[1])
        sigma = true_sigma(node.parameters['arm_plant'],
                           None if j.stamp is None else j.stamp * 1e-9)
        if sigma is not None and j.stamp is not None:
            samples['sigma'] = [j.stamp * 1e-9, sigma]
        now = time.monotonic()
        nodes = {}
        for name in sorted(set(rec.diagnostics) | set(GRAPH_NODES)):
            values = rec.diagnostics.get(name, {})
            heard = rec.heard.get(name)
            nodes[name] = {
                'level': rec.levels.get(name),
                'message': values.get('_message', ''),
                'values': {k: v for k, v in values.items() if not k.startswith('_')},
                # Whole seconds: the page shows them, and the nodes' part of a snapshot then
                # changes once a second, not at every frame (console.server.SLOW_PARTS).
                'age': None if heard is None else int(now - heard),
                'alive': heard is not None and now - heard < ALIVE_WITHIN,
                'discovered': name in node.graph_nodes,
            }
        plant = rec.diagnostics.get('arm_plant', {})
        cable = rec.diagnostics.get('cable_transmission', {})
        loop: dict[str, object] = {key: plant.get(key) for key in (
            'step', 'steps', 'finished', 'missed_commands', 'stale_commands', 'refused_commands',
            'skipped_ticks', 'lockstep_steps_per_s')}
        step, missed = _int(plant.get('step')), _int(plant.get('missed_commands'))
        if step:
            loop['on_time_share'] = 1.0 - (missed or 0) / step
        loop['timing'] = node.parameters['arm_plant'].get('timing')
        stop_nodes = {path.node: latched(node.parameters[path.node].get(path.parameter),
                                         rec.diagnostics.get(path.node, {}).get(
                                             STOP_REPORTS[path.node]))
                      for path in STOP_PATHS}
        return {
            'namespace': node.graph_namespace or '/',
            'samples': samples,
            'nodes': nodes,
            'loop': loop,
            'stop': any(stop_nodes.values()),
            'stop_reported': cable.get('estop'),
            'stop_nodes': stop_nodes,
            'envelope': envelope_status(plant),
            'parameters': {n: dict(v) for n, v in node.parameters.items()},
        }


STOP_REPORTS = {'cable_transmission': 'estop', 'arm_plant': 'motor stop'}
"""The /diagnostics key in which each STOP path's node reports its latch."""


def latched(parameter: object, report: str | None) -> bool | None:
    """Return whether a STOP path is latched: its parameter as last heard, else its report."""
    if isinstance(parameter, bool):
        return parameter
    return None if report is None else report == 'true'


def envelope_status(plant: dict[str, str]) -> dict[str, object] | None:
    """
    Return the motor stage's envelope as the plant last reported it (None: never reported).

    ``tripped`` and its first reason now (``reason``, ``message``), how many trips and the last
    one's reason, the steps lowered by reason.
    """
    state = plant.get('envelope')
    if state is None:
        return None
    message = plant.get('_message', '')
    return {
        'tripped': state != 'clear',
        'reason': state,
        'message': message.split('envelope: ', 1)[1] if 'envelope: ' in message else '',
        'trips': _int(plant.get('envelope trips')),
        'last': plant.get('envelope last', ''),
        'counts': {key[len('envelope '):]: _int(value) for key, value in plant.items()
                   if key.startswith('envelope ') and key not in ('envelope trips',
                                                                  'envelope last')},
    }


def _int(text: str | None) -> int | None:
    try:
        return int(text) if text is not None else None
    except ValueError:
        return None


def true_sigma(plant: dict[str, Any], time_s: float | None) -> float | None:
    """
    Return σ of the simulated plant (``ArmParams.sigma``) from its parameters.

    The payload step is included; None until they are known (a real suit has no such
    parameters).
    """
    try:
        payload = float(plant['payload_mass'])
        at = float(plant.get('payload_step_time', -1.0))
        if at >= 0.0 and time_s is not None and time_s >= at:
            payload = float(plant['payload_step_mass'])
        return ArmParams(forearm_mass=float(plant['forearm_mass']),
                         forearm_length=float(plant['forearm_length']),
                         com_distance=float(plant['com_distance']),
                         wrist_distance=float(plant['wrist_distance']),
                         payload_mass=payload).sigma
    except (KeyError, TypeError, ValueError):
        return None


def typed(node: str, name: str, value: object) -> Parameter:
    """
    Return ``value`` as the parameter type the node's table gives ``name``.

    A JSON number for a double is a double, as ``ros2 param set`` makes it; anything else goes
    as it comes, for the node to refuse with its reason.
    """
    from exosuit_control.params.registry import TABLES

    row = next((p for p in TABLES.get(node, ()) if p.name == name), None)
    if (row is not None and isinstance(row.default, float) and isinstance(value, int)
            and not isinstance(value, bool)):
        value = float(value)
    if isinstance(value, (bool, int, float, str)):
        return Parameter(name, value=value)
    raise ConsoleError(f'{name}: a value must be a bool, a number or a string, got '
                       f'{type(value).__name__}')
