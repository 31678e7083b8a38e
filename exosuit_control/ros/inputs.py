# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A node's subscriptions made again after its process was frozen past the DDS lease.

A process stopped (SIGSTOP, a debugger, a machine that did not schedule it) for longer than
the participant lease (5 s with the suit's profile, ``ros.dds``) is dropped by its peers; when
it runs again they rediscover it and match its readers afresh. Its readers, though, were never
told: they keep what they knew of each writer from before, and Fast DDS (2.14, rmw_fastrtps
of Jazzy) does not always bring such a reader back in step with a writer that now treats it
as new. Seen here: a transmission stalled 8 s heard nothing from the plant or the controller
ever after, though both went on publishing and the graph listed them (about one stall in ten,
under load). Nothing but a new reader helps, so ``Inputs.watch`` notices the freeze (a steady
timer that did not run for ``FROZEN_AFTER``) and makes every ``Input`` of the node again, with
the same arguments. A new reader is a new match: the pairing asks its writer for the key again
and the source gates see a new match, so the node holds zero torque until both have passed,
as after any change of publisher.

**How an old reader goes.** Not by destroying it there and then: rclpy 7.1.6's EventsExecutor
keys its queued events by the address of the rcl entity, so a reader destroyed while the
freeze's backlog of its events is queued can be freed, its address reused and a stale event
run against what now lives there (a renewal that did that crashed a transmission with SIGSEGV).
Instead the old reader is *retired*: its callbacks and events are muted at once (each reader
knows its generation), it is taken out of its node's entities (the executor clears its
middleware callbacks and drops its queued events on the next update, without freeing it), and
only ``RETIRE_AFTER`` later, from a watch that ran on time (no backlog left), is it destroyed.

**When new readers are not enough** (a channel between a peer's process and this one broken
below the endpoints): ``RECOVER_AFTER`` past a renewal, ``after_renewal`` names the steady
inputs still unheard, and the node, with its own recovery checks (its pairings), asks for its
process to start again (``CountingNode.request_restart``).
"""

from __future__ import annotations

from collections.abc import Callable
import copy
import time

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.subscription import Subscription

FROZEN_AFTER = 4.0
"""s without a run of the watch before the node counts as frozen: the lease (5 s) less the
announcement period (1 s), when peers may have dropped this participant (``ros.dds``)."""
WATCH_PERIOD = 0.25
"""s between two runs of the watch (steady time)."""
RETIRE_AFTER = 2.0
"""s a retired reader is kept, detached and muted, before it is destroyed."""
RECOVER_AFTER = 3.0
"""s after a renewal by which a node must have recovered (a steady input that flowed before
the freeze heard again, its pairings made again); one that has not asks for a restart of its
process (``Inputs.after_renewal``)."""
FLOWING_WITHIN = 1.0
"""s before a freeze within which a steady input heard counts as flowing."""
EVENT_NAMES = ('deadline', 'incompatible_qos', 'liveliness', 'message_lost',
               'incompatible_type', 'matched')
"""The callbacks of ``SubscriptionEventCallbacks`` (rclpy 7.1), each muted with its reader."""

Live = Callable[[], bool]
"""Whether the reader a callback belongs to is still its input's current one."""


def gated(callback: Callable[..., object], live: Live) -> Callable[..., None]:
    """Return ``callback``, run only while ``live()`` (a retired reader's stale events drop)."""
    def gate(*args: object) -> None:
        if live():
            callback(*args)
    return gate


def gated_events(events: SubscriptionEventCallbacks | None,
                 live: Live) -> SubscriptionEventCallbacks | None:
    """Return a copy of ``events`` whose every callback is ``gated`` by ``live``."""
    if events is None:
        return None
    fresh = copy.copy(events)
    for name in EVENT_NAMES:
        callback = getattr(fresh, name, None)
        if callback is not None:
            setattr(fresh, name, gated(callback, live))
    return fresh


class Input:
    """
    A subscription that can be made again with the same arguments (``renew``).

    ``make(on_message, live)`` subscribes with ``on_message`` as its callback and every event
    callback gated by ``live``; ``on_message`` hands ``callback`` what the current reader
    receives and notes when (``last_heard``). A ``steady`` input is a stream that flows all the
    time while its publisher runs (a loop input), so a renewed reader that hears nothing of it
    is deaf (``Inputs.after_renewal``). The input stands for its current subscription where
    the node asks about it (``topic_name``, ``get_publisher_count``).
    """

    def __init__(self, make: Callable[[Callable[[object], None], Live], Subscription],
                 callback: Callable[[object], object], steady: bool = False) -> None:
        self._make, self._callback, self.steady = make, callback, steady
        self.generation = 0
        self.last_heard: float | None = None
        """Steady time of the newest message the current reader passed on."""
        self.flowing = False
        """Whether it was heard just before the last renewal's freeze."""
        self.subscription = self._new()

    def _new(self) -> Subscription:
        generation = self.generation

        def live() -> bool:
            return self.generation == generation

        def on_message(msg: object) -> None:
            if self.generation == generation:
                self.last_heard = time.monotonic()
                self._callback(msg)
        return self._make(on_message, live)

    @property
    def topic_name(self) -> str:
        return str(self.subscription.topic_name)

    def get_publisher_count(self) -> int:
        return self.subscription.get_publisher_count()

    def renew(self, frozen_since: float) -> Subscription:
        """Make a new reader; mute the old one and return it (to be retired)."""
        old = self.subscription
        self.flowing = self.last_heard is not None and (
            self.last_heard >= frozen_since - FLOWING_WITHIN)
        self.generation += 1
        self.last_heard = None
        self.subscription = self._new()
        return old


class Inputs:
    """
    The ``Input`` subscriptions of one node, and the watch that renews them after a freeze.

    ``detach(subscription)`` takes a reader out of the node's entities without destroying it;
    ``destroy(subscription)`` destroys a detached one (see the module).
    """

    def __init__(self, detach: Callable[[Subscription], object],
                 destroy: Callable[[Subscription], object]) -> None:
        self._detach, self._destroy = detach, destroy
        self._all: list[Input] = []
        self._renewed: list[Callable[[], object]] = []
        self._last_watch: float | None = None
        self._retired: list[tuple[float, Subscription]] = []
        """(when, reader): detached and muted, destroyed ``RETIRE_AFTER`` later."""
        self._renewed_at: float | None = None
        """When the last renewal was, until ``after_renewal`` has looked at it."""
        self.renewals = 0
        """Times every input was made again (a freeze each)."""

    def add(self, make: Callable[[Callable[[object], None], Live], Subscription],
            callback: Callable[[object], object], steady: bool = False) -> Input:
        """Subscribe with ``make`` (a node's ``create_subscription``, gated), renewably."""
        made = Input(make, callback, steady)
        self._all.append(made)
        return made

    @property
    def retired(self) -> int:
        """Old readers not destroyed yet."""
        return len(self._retired)

    def watch(self, now: float) -> float | None:
        """
        Run from a steady timer every ``WATCH_PERIOD``; after a freeze, renew every input.

        Return how long the node was frozen when it renewed, else None. A run on time destroys
        the readers retired ``RETIRE_AFTER`` ago or longer.
        """
        last, self._last_watch = self._last_watch, now
        if last is None:
            return None
        if now - last >= FROZEN_AFTER:
            self.renew(now, frozen_since=last)
            return now - last
        if now - last < 2 * WATCH_PERIOD:
            self.release(now - RETIRE_AFTER)
        return None

    def on_renewal(self, callback: Callable[[], object]) -> None:
        """Have ``callback`` run after each renewal, before any event of the new readers."""
        self._renewed.append(callback)

    def renew(self, now: float, frozen_since: float | None = None) -> None:
        """Make every input again (``Input.renew``), retire the old readers, tell the callbacks."""
        for made in self._all:
            old = made.renew(now if frozen_since is None else frozen_since)
            self._detach(old)
            self._retired.append((now, old))
        self.renewals += 1
        self._renewed_at = now
        for callback in self._renewed:
            callback()

    def release(self, before: float = float('inf')) -> None:
        """Destroy the readers retired before ``before`` (all of them by default)."""
        keep = []
        for when, old in self._retired:
            if when <= before:
                self._destroy(old)
            else:
                keep.append((when, old))
        self._retired = keep

    def after_renewal(self, now: float) -> list[str] | None:
        """
        ``RECOVER_AFTER`` past the last renewal, once: the steady inputs still unheard.

        Those that flowed just before the freeze and whose new reader has heard nothing since
        (their topics). None when no renewal's look is due (before, and after it).

        New readers do not cure every freeze (docs/safety.md): about once in 25 stalls of 8 s at
        load 7-8 on two cores, one peer's process and this one stayed deaf to each other in
        one direction, below the endpoints (a renewed reader of the controller's heard nothing
        of it; or the controller heard none of this process's challenges). Only a new
        participant mends that: the node then asks for its process to start again
        (``CountingNode.request_restart``), with what else it finds not recovered.
        """
        if self._renewed_at is None or now - self._renewed_at < RECOVER_AFTER:
            return None
        self._renewed_at = None
        return [made.topic_name for made in self._all
                if made.steady and made.flowing and made.last_heard is None]
