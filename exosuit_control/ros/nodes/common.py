# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What every node does the same way.

Callbacks that cannot end the node, parse-or-count subscriptions, publisher identity, counted
publications and diagnostics.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import importlib
import time
import traceback
from typing import Any, cast

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from exosuit_control.control.admission import (
    Admission,
    ParameterAdmission,
    RateLimit,
    RateSettings,
    Requested,
    TIME_SOURCE_PARAMETER,
)
from exosuit_control.control.safety import Fault
from exosuit_control.control.supervision import CableSupervisor, ControllerSupervisor
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import MalformedMessage, Parsed, wire_parser
from exosuit_control.ros.inputs import (
    FROZEN_AFTER,
    gated_events,
    Input,
    Inputs,
    Live,
    RECOVER_AFTER,
    WATCH_PERIOD,
)
from exosuit_control.ros.typed_node import TypedLifecycleNode, TypedNode
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.event_handler import (
    EventHandler,
    PublisherEventCallbacks,
    QoSPublisherMatchedInfo,
    QoSSubscriptionMatchedInfo,
    SubscriptionEventCallbacks,
)
from rclpy.expand_topic_name import expand_topic_name
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.timer import Timer


class CountingPublisher(Publisher):
    """A publisher that counts the messages it sends."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.published = 0
        self.reports_matches = False
        """Its node's /diagnostics say how many readers it has matched (``matched <topic>``)."""

    def publish(self, msg: object) -> None:
        super().publish(msg)
        self.published += 1


class ReportPublisher(CountingPublisher):
    """The /diagnostics publisher of ``Reports``: it tells them of every report sent."""

    reports: Reports | None = None

    def publish(self, msg: object) -> None:
        super().publish(msg)
        if self.reports is not None:
            self.reports.sent()


REPORT_RATE = RateSettings(rate=10.0, burst=20.0)
"""Reports ``Reports`` sends besides the node's own (on a new reader, once quiet) at most."""


class Reports:
    """
    A node's ``/diagnostics`` publisher, and its report sent when a reader needs it, not later.

    ``report()`` (the node's own ``_publish_diagnostics``) goes out on the node's period and on
    its own events, and also here:

    * **a new reader**: when more subscribers on ``/diagnostics`` have matched than at the
      last look (a trial recorder that needs each publisher's counts before it is ``ready``,
      an observer), within ``QUIET`` s rather than up to a period later;
    * **once quiet**: when the node has published since its last report and then nothing for
      ``QUIET`` s (a lockstep trial that finished: the recorder's count of the last messages is
      complete only with a report made after them).

    Both are bounded (``REPORT_RATE``): any process can make readers come and go, or stall the
    loop; a refused one waits for the next period, and is counted (``reports refused``).
    """

    QUIET = 0.02
    """s without a publication (after some) that make the node report: lockstep's end. A
    trial's wrap-up waits for these reports (0.05 s cost it 0.06 s more a trial); at 1 kHz in
    real time the loop is never that quiet unless stalled, and the reports are bounded."""

    def __init__(self, node: CountingNode, report: Callable[[], None],
                 timer: bool = True) -> None:
        self.node, self.report = node, report
        self.limit = RateLimit(REPORT_RATE)
        self.publisher = node.create_publisher(
            DiagnosticArray, '/diagnostics', qos.COMMAND, publisher_class=ReportPublisher)
        assert isinstance(self.publisher, ReportPublisher)
        self.publisher.reports = self
        self._reported = self._seen = -1
        """Messages the node had published at its last report, and at the last quiet look."""
        self._readers = 0
        """Readers of /diagnostics matched at the last look."""
        # Looked at from a timer, not from the publisher's matched event: with that event a
        # transmission stopped (SIGSTOP) past its DDS lease did not pair again after SIGCONT
        # (test_impostors), and a look every QUIET s is soon enough.
        if timer:  # else the node calls look() from a timer of its own
            node.create_timer(self.QUIET, self.look,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _published(self) -> int:
        return sum(p.published for p in self.node.publishers
                   if isinstance(p, CountingPublisher) and p is not self.publisher)

    def sent(self) -> None:
        self._reported = self._published()

    def _prompt(self) -> None:
        if self.limit.admit(time.monotonic()):
            self.report()

    def look(self) -> None:
        """Report if a reader came or the node went quiet since the last look."""
        readers = self.publisher.get_subscription_count()
        published = self._published()
        if readers > self._readers or (published == self._seen
                                       and published != self._reported):
            self._prompt()
        self._readers, self._seen = readers, published

    @property
    def counts(self) -> dict[str, int]:
        """Its counts for /diagnostics: the prompt reports refused (rate)."""
        return {'reports refused': self.limit.refused}


def refusal(response: object, request: object, reason: str) -> object:
    """Return ``response`` filled as a refusal where its type can say so (parameter services)."""
    if hasattr(response, 'results') and hasattr(request, 'parameters'):  # SetParameters
        response.results = [SetParametersResult(successful=False, reason=reason)
                            for _ in request.parameters]
    elif hasattr(response, 'result') and isinstance(response.result, SetParametersResult):
        response.result = SetParametersResult(successful=False, reason=reason)
    return response


class CountingNode(TypedNode):
    """
    A node whose callbacks cannot end it and whose publishers count what they send.

    **The node boundary.** Every subscription, timer and service callback (rclpy's own
    parameter services included) runs inside a guard: an exception is caught, counted, logged
    with its traceback the first time (then at 1, 2, 4, 8, … occurrences per callback), and
    handed to ``on_internal_error``, where a node drives its outputs to zero or safe and says so
    in ``/diagnostics``; the node keeps serving. A service whose callback fails answers with a
    refusal (a set-parameters request: ``successful=False`` and the reason), never nothing.

    **The parameter services' door** (``control.admission``). Every ``SetParameters`` and
    ``SetParametersAtomically`` request is checked before rclpy sees it: admitted at 50
    parameters a second (bursts of 100), names that are not valid ROS parameter names refused,
    a change of ``use_sim_time`` refused (the time source is fixed at start-up); each refusal
    carries its reason and is counted (``parameter_requests_refused``,
    ``parameter_names_refused``, ``time_source_changes_refused`` in ``diagnostics()``).
    A request that only latches STOP (a parameter of ``STOP_PARAMETERS`` set true) is never
    refused for the rate: a flood must not be what keeps the suit running.

    **Counting.** Its publishers, the parameter-event publisher included, count what they send;
    ``diagnostics()`` reports the counts (``published /topic``), which is what the trial
    recorder checks its bag against.

    **Matches.** A publisher made with ``report_matches=True`` (a volatile derived stream,
    ``qos.STATE``) also has its count of matched readers in ``diagnostics()``
    (``matched /topic``), and a change of it publishes the node's status at once
    (``_publish_diagnostics``), at most 10 a second, bursts of 20 (``MATCH_REPORTS``): a
    reader cannot tell whether the writer has matched it yet, so a trial waits for the writer
    to say so before its first sample (``trials.live``). Any process can make readers come and
    go; a flood of them costs the node a report per event at most, and the reports past the
    limit are carried by the next periodic one.

    **Inputs.** A subscription made with ``create_input`` is made again, with the same
    arguments, after the process did not run for ``inputs.FROZEN_AFTER`` (a freeze its DDS
    peers may have dropped it for, after which its old readers may stay deaf): logged, and
    counted as ``inputs_renewed`` in ``diagnostics()`` (``ros.inputs``).
    """

    STOP_PARAMETERS: frozenset[str] = frozenset()
    """The node's STOP latches (bool parameters; true stops): let in whatever the rate."""

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.exit_requested = Future()
        """Done when the node asks its process to end (``request_exit``); ``runner.spin``
        then stops spinning, as on SIGINT."""
        self.restart_requested = ''
        """Why the node asked for its process to start again (``request_restart``), if it did."""
        self.recovery_checks: list[Callable[[], str | None]] = []
        """What must hold ``inputs.RECOVER_AFTER`` after a renewal (why not, else None): its
        pairings (``pairing.CommandVerifier.unrecovered``, ``CommandProver.unrecovered``)."""
        # Services made while Node.__init__ ran (parameters, type description) went through
        # create_service below already, except those rclpy builds by hand: guard those too.
        for service in self.services:
            if not getattr(service.callback, 'guarded', False):
                service.callback = self._guard_service(service.callback,
                                                       f'service {service.srv_name}')
        self.match_reports = RateLimit(MATCH_REPORTS)
        """Status reports on changes of matches admitted (see the class)."""
        self.parameter_admission = ParameterAdmission()
        """The door of the set-parameters services (``control.admission``): rate, names,
        time source; its counts go to /diagnostics."""
        for service in self.services:
            if service.srv_type is SetParameters:
                service.callback = self._admit_each(service.callback)
            elif service.srv_type is SetParametersAtomically:
                service.callback = self._admit_all(service.callback)
        self.inputs = Inputs(self._detach_subscription, self._destroy_detached)
        """The node's renewable subscriptions (``create_input``), made again after a freeze."""
        self.create_timer(WATCH_PERIOD, self._watch_inputs,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _admission(self, parameters: list[Any]) -> Admission:
        current = self.get_parameter(TIME_SOURCE_PARAMETER).value
        requested = [Requested(
            p.name, self.has_parameter(p.name), p.name == TIME_SOURCE_PARAMETER and not (
                p.value.type == ParameterType.PARAMETER_BOOL and p.value.bool_value == current),
            p.name in self.STOP_PARAMETERS and p.value.type == ParameterType.PARAMETER_BOOL
            and p.value.bool_value is True)
            for p in parameters]
        admission = self.parameter_admission
        before = sum(admission.counts.values())
        verdict = admission.check(time.monotonic(), requested)
        refused = sum(admission.counts.values())
        if refused > before and refused & (refused - 1) == 0:  # 1, 2, 4, …: a flood logs little
            first = verdict.whole or next(r for r in verdict.each if r)
            self.get_logger().warning(
                f'refused a parameter request ({refused} so far, '
                f'{", ".join(f"{k} {v}" for k, v in admission.counts.items() if v)}): {first}')
        return verdict

    def _admit_each(self, serve: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
        """Serve SetParameters through the door: each refused parameter gets its own reason."""
        def call(request: Any, response: Any) -> Any:
            verdict = self._admission(request.parameters)
            if verdict.whole is not None:
                return refusal(response, request, verdict.whole)
            if verdict.admitted:
                return serve(request, response)
            request.parameters = [p for p, r in zip(request.parameters, verdict.each)
                                  if r is None]
            served = iter(serve(request, response).results if request.parameters else ())
            response.results = [SetParametersResult(successful=False, reason=r) if r
                                else next(served) for r in verdict.each]
            return response
        call.guarded = True  # type: ignore[attr-defined]
        return self._guard_service(call, 'parameter admission')

    def _admit_all(self, serve: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
        """Serve SetParametersAtomically through the door: one refused parameter refuses all."""
        def call(request: Any, response: Any) -> Any:
            verdict = self._admission(request.parameters)
            reason = verdict.whole or next((r for r in verdict.each if r), None)
            if reason is not None:
                return refusal(response, request, reason)
            return serve(request, response)
        call.guarded = True  # type: ignore[attr-defined]
        return self._guard_service(call, 'parameter admission')

    def request_exit(self) -> None:
        """End the process this node runs in once the current callback returns."""
        if not self.exit_requested.done():
            self.exit_requested.set_result(None)

    def create_publisher(self, *args: Any, report_matches: bool = False,
                         **kwargs: Any) -> Publisher:
        kwargs.setdefault('publisher_class', CountingPublisher)
        if report_matches:
            kwargs['event_callbacks'] = PublisherEventCallbacks(
                matched=self.guarded(self._matches_changed, 'matched event of a publisher'))
        publisher = super().create_publisher(*args, **kwargs)
        if report_matches and isinstance(publisher, CountingPublisher):
            publisher.reports_matches = True
        return publisher

    def _matches_changed(self, info: QoSPublisherMatchedInfo) -> None:
        if self.match_reports.admit(time.monotonic()):
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        """Publish this node's /diagnostics status now (a node with a status overrides it)."""

    def create_subscription(self, msg_type: object, topic: str, callback: Callable[[Any], None],
                            qos_profile: QoSProfile | int, **kwargs: Any) -> Subscription:
        events = kwargs.get('event_callbacks')
        name = expand_topic_name(topic, self.get_name(), self.get_namespace())  # as ROS shows it
        if events is not None and events.matched is not None:
            events.matched = self.guarded(events.matched, f'matched event of {name}')
        return super().create_subscription(
            msg_type, topic, self.guarded(callback, f'subscription {name}'), qos_profile,
            **kwargs)

    def create_input(self, msg_type: object, topic: str, callback: Callable[..., None],
                     qos_profile: QoSProfile | int, *, steady: bool = False,
                     **kwargs: object) -> Input:
        """
        Subscribe to an input the node acts on: made again after a freeze (``ros.inputs``).

        Use it for every subscription the node's decisions depend on (a deaf one is a lock-out).
        ``steady``: a stream that flows all the time while its publisher runs (a loop input);
        one still unheard after a renewal makes the node ask for a restart (``request_restart``).
        """
        events = kwargs.pop('event_callbacks', None)
        if events is not None and not isinstance(events, SubscriptionEventCallbacks):
            raise TypeError(f'event_callbacks must be SubscriptionEventCallbacks, got {events!r}')

        def make(on_message: Callable[[object], None], live: Live) -> Subscription:
            # Each reader's callbacks muted once it retires.
            return self.create_subscription(msg_type, topic, on_message, qos_profile,
                                            event_callbacks=gated_events(events, live), **kwargs)
        return self.inputs.add(make, callback, steady)

    def _detach_subscription(self, subscription: Subscription) -> None:
        """Take ``subscription`` out of the node's entities, not destroying it (``ros.inputs``)."""
        if subscription in self._subscriptions:
            self._subscriptions.remove(subscription)
            # rclpy 7.1 annotates the list of handlers as one handler.
            for handler in cast('list[EventHandler]', subscription.event_handlers):
                self.remove_waitable(handler)
            self._wake_executor()  # type: ignore[no-untyped-call]  # it lets go of them

    def _destroy_detached(self, subscription: Subscription) -> None:
        """Destroy a reader ``_detach_subscription`` took out (the executor holds it no more)."""
        subscription.destroy()

    def destroy_node(self) -> None:
        self.inputs.release()  # the retired readers, which the node no longer lists
        super().destroy_node()

    def _watch_inputs(self) -> None:
        now = time.monotonic()
        frozen = self.inputs.watch(now)
        if frozen is not None:
            self.get_logger().warning(
                f'this process did not run for {frozen:.1f} s (longer than {FROZEN_AFTER:g} s: '
                'its peers may have dropped it): every input subscription made again, so that '
                'DDS matches it afresh')
            self._publish_diagnostics()
        unheard = self.inputs.after_renewal(now)
        if unheard is not None:
            reasons = [f'{topic} unheard' for topic in unheard]
            reasons += [r for r in (check() for check in self.recovery_checks) if r]
            if reasons:
                reason = (f'{"; ".join(reasons)} {RECOVER_AFTER:g} s after its readers were '
                          'made again (a channel between a peer and this process broken below '
                          'the readers)')
                if self._in_lockstep():  # the trial's pace: never restarted
                    self.get_logger().error(
                        f'not recovered from a freeze: {reason}; a node in lockstep is not '
                        'restarted (its trial would not survive it)')
                else:
                    self.request_restart(reason)

    def _in_lockstep(self) -> bool:
        """Whether this node runs in a lockstep trial (its ``timing``, else sim time)."""
        lockstep = getattr(self, '_lockstep', None)
        if isinstance(lockstep, bool):
            return lockstep
        return bool(self.get_parameter('use_sim_time').value)

    def request_restart(self, reason: str) -> None:
        """
        Ask for this node's process to be started again, with the same arguments.

        A node executable (``runner.run_nodes``) then ends its spin, destroys its nodes, shuts
        its context down (its DDS participant says goodbye) and executes itself anew: same PID,
        a new participant. Nodes made in another process (a trial in-process, a warm node
        process) only log it: their process is not theirs to restart.
        """
        if self.restart_requested:
            return
        self.restart_requested = reason
        self.get_logger().error(f'restarting this process: {reason}')
        self.request_exit()

    def create_timer(self, timer_period_sec: float, callback: Callable[[], object],
                     *args: Any, **kwargs: Any) -> Timer:
        return super().create_timer(timer_period_sec, self.guarded(callback, 'timer'), *args,
                                    **kwargs)

    def create_service(self, srv_type: Any, srv_name: str,
                       callback: Callable[[Any, Any], Any], **kwargs: Any) -> Service:
        return super().create_service(
            srv_type, srv_name, self._guard_service(callback, f'service {srv_name}'), **kwargs)

    def guarded(self, callback: Callable[..., Any], where: str) -> Callable[..., Any]:
        """Return ``callback`` inside the node boundary (see the class)."""
        def call(*args: object) -> object:
            try:
                return callback(*args)
            except Exception as exc:  # the node boundary: nothing may end the node
                self.callback_failed(where, exc)
                return None
        call.guarded = True  # type: ignore[attr-defined]
        return call

    def _guard_service(self, callback: Callable[[Any, Any], Any],
                       where: str) -> Callable[[Any, Any], Any]:
        def call(request: Any, response: Any) -> Any:
            try:
                return callback(request, response)
            except Exception as exc:  # the node boundary: answer, never end the node
                self.callback_failed(where, exc)
                return refusal(response, request, f'request refused: {exc}')
        call.guarded = True  # type: ignore[attr-defined]
        return call

    def callback_failed(self, where: str, exc: BaseException) -> None:
        """Count and log a failed callback, then let the node go safe (``on_internal_error``)."""
        failures: dict[str, int] = self.__dict__.setdefault('callback_failures', {})
        n = failures.get(where, 0) + 1
        if n == 1 or len(failures) < 64:  # bounded: the places are the node's own callbacks
            failures[where] = n
        logger = self.get_logger()
        if n == 1:
            logger.error(f'{where} failed; the node keeps running with its outputs safe:\n'
                         + ''.join(traceback.format_exception(exc)))
        elif n & (n - 1) == 0:
            logger.error(f'{where} failed {n} times; the last: {type(exc).__name__}: {exc}')
        try:
            self.on_internal_error(Fault('internal_error', f'internal error in {where}: '
                                         f'{type(exc).__name__}: {exc}'))
        except Exception as inner:  # going safe must not end the node either
            logger.error(f'going safe after that failed too: {inner!r}')

    def on_internal_error(self, fault: Fault) -> None:
        """Drive the node's outputs to zero or safe after a failed callback (override)."""

    @property
    def internal_errors(self) -> int:
        return sum(self.__dict__.get('callback_failures', {}).values())


MATCH_REPORTS = RateSettings(rate=10.0, burst=20.0)
"""Status reports a node publishes on changes of its writers' matches: a trial's start makes a
few; a flood of readers coming and going gets the rest in the periodic report."""

TRANSITION_RATE = RateSettings(rate=10.0, burst=20.0)
"""Lifecycle transitions a node admits: ``ros2 lifecycle set`` or a manager sends a few."""

INACTIVE = Fault('inactive', 'not active (lifecycle state)')
"""The fault a managed node's watchdog holds while the node is not ``active``."""


class ManagedNode(CountingNode, TypedLifecycleNode):
    """
    A ``CountingNode`` with the standard lifecycle (``rclpy.lifecycle``).

    It has the ``~/change_state``, ``~/get_state``, … services that ``ros2 lifecycle`` uses.

    Transitions are admitted at ``TRANSITION_RATE`` (10 a second, bursts of 20); beyond, a
    request is answered ``success=False`` at once and counted (``transition_limit.refused``).

    Its subscriptions and publishers exist in every state, so the loop never stalls on it: in
    any state but ``active`` the node still answers every sample, with zero torque
    (``torque_if_active``), and a node that becomes active again resumes through its
    watchdog's recovery, as after any fault. A transition callback that fails leaves the node
    inactive (rclpy turns the exception into ERROR, then ``on_error`` → unconfigured).

    A subclass has a ``supervisor`` (``supervision``'s, with its watchdog), ``_emit(command)``
    and ``_publish_diagnostics()``.
    """

    supervisor: ControllerSupervisor | CableSupervisor

    active = False
    """In the ``active`` state: only then is a non-zero torque commanded."""

    def __init__(self, node_name: str, **kwargs: object) -> None:
        super().__init__(node_name, **kwargs)
        # Any process may call ~/change_state: a transition the current state does not have is
        # refused here, with a reason in the log (rclpy would raise, and the node boundary
        # would count an internal error).
        service = self._service_change_state
        change = service.callback
        self.transition_limit = RateLimit(TRANSITION_RATE)
        """Lifecycle transitions admitted: a flood of ~/change_state is refused, answered."""

        def checked(request: Any, response: Any) -> Any:
            limit = self.transition_limit
            if not limit.admit(time.monotonic()):
                if limit.refused & (limit.refused - 1) == 0:  # 1, 2, 4, …: a flood logs little
                    self.get_logger().warning(
                        f'refused lifecycle transition ({limit.refused} so far): transitions '
                        f'are limited to {TRANSITION_RATE.rate:g} a second (bursts of '
                        f'{TRANSITION_RATE.burst:g})')
                response.success = False
                return response
            wanted = request.transition
            offered = self._state_machine.available_transitions
            if not any(wanted.label == label if wanted.label else wanted.id == tid
                       for tid, label, *_ in offered):
                self.get_logger().warning(
                    f'refused lifecycle transition {wanted.label[:64] or wanted.id!r} in state '
                    f'{self.lifecycle_state}: it offers {", ".join(t[1] for t in offered)}')
                response.success = False
                return response
            return change(request, response)

        service.callback = self._guard_service(checked, f'service {service.srv_name}')

    _starting = False

    def start_lifecycle(self, autostart: bool) -> None:
        """
        Start the lifecycle; call at the end of ``__init__``.

        With ``autostart``, configure and activate now (quietly: ``lifecycle_changed`` is for
        transitions of a running node).
        """
        if autostart:
            self._starting = True
            try:
                self.trigger_configure()
                self.trigger_activate()
            finally:
                self._starting = False

    def _transition(self, to_active: bool, what: str) -> TransitionCallbackReturn:
        was_active, self.active = self.active, to_active
        self.get_logger().info(f'lifecycle: {what}')
        if not self._starting:
            self.lifecycle_changed(was_active)
        return TransitionCallbackReturn.SUCCESS

    # rclpy calls one method per transition; each says what the node now does.
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition(False, 'configured (inactive: zero torque)')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition(True, 'active (torque resumes after the watchdog recovery)')

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition(False, 'inactive: zero torque')

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition(False, 'cleaned up (unconfigured: zero torque)')

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition(False, 'shut down: zero torque until the process ends')

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition(False, 'error: zero torque (unconfigured)')

    @property
    def lifecycle_state(self) -> str:
        """Return the current state's label (``unconfigured``, ``inactive``, ``active``, …)."""
        return str(self._state_machine.current_state[1])

    def torque_if_active(self, stamp: int, torque: float) -> float:
        """
        Return the torque to send for the sample ``stamp``.

        That is ``torque`` while active, else zero with the watchdog held tripped (``INACTIVE``).
        """
        if self.active:
            return torque
        sup = self.supervisor
        sup.watchdog.feed(sup.now(stamp, time.monotonic()), INACTIVE)
        return 0.0

    def lifecycle_changed(self, was_active: bool) -> None:
        """
        Zero the torque when the node stops being active; log the change, put it in /diagnostics.

        Called after every transition. The zero comes at once, not at the next sample.
        """
        if was_active and not self.active:
            sup = self.supervisor
            sup.watchdog.feed(sup.now(sup.newest(), time.monotonic()), INACTIVE)
        self._emit(None)  # logs a trip
        self._publish_diagnostics()

    def _emit(self, command: Any) -> None:
        raise NotImplementedError


MATCHED_PREFIX = 'matched '
"""A status value ``matched <topic>``: the readers that node's writer of the topic matched."""


def publication_counts(node: Node) -> dict[str, int]:
    """
    Return how many messages each counting publisher of ``node`` has sent so far.

    Keyed ``published <topic>``; and, for a publisher that reports its matches,
    ``matched <topic>``: how many readers it has matched now.
    """
    counts: dict[str, int] = {}
    for pub in node.publishers:
        if isinstance(pub, CountingPublisher):
            key = f'published {pub.topic_name}'
            counts[key] = counts.get(key, 0) + pub.published
            if pub.reports_matches:
                counts[f'{MATCHED_PREFIX}{pub.topic_name}'] = pub.get_subscription_count()
    return counts


def message_class(msgtype: str) -> type:
    """Return the rclpy message class of ``package/msg/Type``."""
    package, kind, name = msgtype.split('/')
    message: type = getattr(importlib.import_module(f'{package}.{kind}'), name)
    return message


def starts_with_time(msg_class: Any) -> bool:
    """
    Return whether the type's first field is a ``std_msgs/Header`` or ``builtin_interfaces/Time``.

    (``rosgraph_msgs/Clock`` starts with a ``Time``.) ``wire.cdr_stamp`` reads that field from
    the wire bytes.
    """
    fields = list(msg_class.get_fields_and_field_types().items())
    return bool(fields) and fields[0][1] in ('std_msgs/Header', 'builtin_interfaces/Time')


class Matches:
    """
    How many publishers each subscription has ever matched.

    That is the DDS matched status's ``total_count`` (summed over the readers a renewed input
    of the node's ``inputs`` had, ``ros.inputs``), kept up to date by the subscription's
    matched event: with the current count it tells a replaced publisher from the same one
    (``safety.SourceGate``).
    """

    def __init__(self, inputs: Inputs) -> None:
        self.total: dict[str, int] = {}
        self._base: dict[str, int] = {}
        """Per topic, the matches of the readers the input had before its current one."""
        self._reader: dict[str, int] = {}
        """Per topic, the current reader's ``total_count``."""
        inputs.on_renewal(self.renewed)  # required: a renewed reader must be a new epoch

    def renewed(self) -> None:
        """
        Every input has a new reader: a new epoch at once, and its matches add to the old.

        The renewal itself counts as one match, before any event of the new reader comes: a
        reader matches before its matched event is handled, and a publisher matched in between
        must not find the old epoch, the one paired (``Verifier.trusted``). The new reader's
        first match is then another new epoch.
        """
        for topic in self.total:
            self._base[topic], self._reader[topic] = self.total[topic] + 1, 0
            self.total[topic] = self._base[topic]

    def events(self, topic: str, on_change: Callable[[], None] | None = None
               ) -> SubscriptionEventCallbacks:
        """
        Return the event callbacks to subscribe ``topic`` with.

        ``on_change`` runs after every match or unmatch.
        """
        self.total.setdefault(topic, 0)
        self._base.setdefault(topic, 0)
        self._reader.setdefault(topic, 0)

        def matched(info: QoSSubscriptionMatchedInfo) -> None:
            # The total, not its change: the EventsExecutor hands the status over already read
            # (every ``*_change`` 0).
            self._reader[topic] = max(self._reader[topic], int(info.total_count))
            self.total[topic] = self._base[topic] + self._reader[topic]
            if on_change is not None:
                on_change()

        return SubscriptionEventCallbacks(matched=matched)


def subscribe_parsed(node: Node, msg_type: object, topic: str, profile: QoSProfile,
                     parse: Callable[[Any], tuple[int, Parsed]],
                     handle: Callable[[int, Parsed], None],
                     counts: dict[str, int],
                     rejected: Callable[[MalformedMessage], None] | None = None
                     ) -> Subscription:
    """
    Subscribe; hand ``handle(stamp, value)`` what ``parse`` makes of each message.

    A message ``parse`` rejects (``MalformedMessage``) is counted in ``counts['malformed']``
    and dropped: the node never crashes on it and nothing downstream sees it. ``rejected``, if
    given, hears of it (e.g. to answer that sample with zero torque). Where ``conversions`` has
    a wire counterpart of ``parse`` the subscription is raw and that counterpart reads the
    serialised bytes (same values, same refusals, no message object).
    """
    from_wire = wire_parser(parse)
    read = parse if from_wire is None else from_wire

    def callback(msg: Any) -> None:
        try:
            stamp, value = read(msg)
        except MalformedMessage as exc:
            counts['malformed'] += 1
            if rejected is not None:
                rejected(exc)
            return
        handle(stamp, value)

    return node.create_subscription(msg_type, topic, callback, profile,
                                    raw=from_wire is not None)


def status_name(node: Node) -> str:
    """
    Return the name of ``node``'s status in /diagnostics.

    That is its namespace and name without the leading slash (``cable_transmission``;
    ``left_arm/cable_transmission`` beside another arm).
    """
    return node.get_fully_qualified_name().lstrip('/')


def diagnostics(node: Node, message: str, values: Mapping[str, object],
                level: bytes = DiagnosticStatus.OK) -> DiagnosticArray:
    """
    Return a one-status DiagnosticArray named after ``node``, with its publication counts.

    The count for ``/diagnostics`` includes the array being made, which the caller publishes.
    """
    counts = publication_counts(node)
    reports = getattr(node, 'reports', None)
    if isinstance(reports, Reports):
        counts = {**reports.counts, **counts}
    admission = getattr(node, 'parameter_admission', None)
    if admission is not None:
        counts = {**admission.counts, 'parameter_requests_admitted': admission.admitted,
                  **counts}
    inputs = getattr(node, 'inputs', None)
    if isinstance(inputs, Inputs):
        counts = {'inputs_renewed': inputs.renewals, **counts}
    if 'published /diagnostics' in counts:
        counts['published /diagnostics'] += 1
    status = DiagnosticStatus(
        level=level, name=status_name(node), hardware_id='exosuit', message=message,
        values=[KeyValue(key=k, value=str(v)) for k, v in {**values, **counts}.items()])
    array = DiagnosticArray(status=[status])
    array.header.stamp = node.get_clock().now().to_msg()
    return array
