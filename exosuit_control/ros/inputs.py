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
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.subscription import Subscription

FROZEN_AFTER = 4.0
"""s without a run of the watch before the node counts as frozen: the lease (5 s) less the
announcement period (1 s), when peers may have dropped this participant (``ros.dds``)."""
WATCH_PERIOD = 0.25
"""s between two runs of the watch (steady time)."""


class Input:
    """
    A subscription that can be made again with the same arguments (``renew``).

    It stands for the subscription where the node asks about it (``topic_name``,
    ``get_publisher_count``).
    """

    def __init__(self, make: Callable[[], Subscription],
                 destroy: Callable[[Subscription], object]) -> None:
        self._make, self._destroy = make, destroy
        self.subscription = make()

    @property
    def topic_name(self) -> str:
        return str(self.subscription.topic_name)

    def get_publisher_count(self) -> int:
        return self.subscription.get_publisher_count()

    def renew(self) -> None:
        """Destroy the reader and make a new one, with the same arguments."""
        self._destroy(self.subscription)
        self.subscription = self._make()


class Inputs:
    """The ``Input`` subscriptions of one node, and the watch that renews them after a freeze."""

    def __init__(self, destroy: Callable[[Subscription], object]) -> None:
        self._destroy = destroy
        self._all: list[Input] = []
        self._renewed: list[Callable[[], object]] = []
        self._last_watch: float | None = None
        self.renewals = 0
        """Times every input was made again (a freeze each)."""

    def add(self, make: Callable[[], Subscription]) -> Input:
        """Subscribe with ``make`` (a node's ``create_subscription`` call), renewably."""
        made = Input(make, self._destroy)
        self._all.append(made)
        return made

    def watch(self, now: float) -> float | None:
        """
        Run from a steady timer every ``WATCH_PERIOD``; after a freeze, renew every input.

        Return how long the node was frozen when it renewed, else None.
        """
        last, self._last_watch = self._last_watch, now
        if last is None or now - last < FROZEN_AFTER:
            return None
        self.renew()
        return now - last

    def on_renewal(self, callback: Callable[[], object]) -> None:
        """Have ``callback`` run after each renewal, before any event of the new readers."""
        self._renewed.append(callback)

    def renew(self) -> None:
        """Make every input again (``Input.renew``), then tell ``on_renewal``'s callbacks."""
        for made in self._all:
            made.renew()
        self.renewals += 1
        for callback in self._renewed:
            callback()
