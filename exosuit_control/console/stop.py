# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
STOP through two independent paths, confirmed or said not to be (no ROS: the setter is passed in).

STOP latches zero motor torque at two places, each through the node's own parameter service,
so that either alone holds the motor at zero (docs/safety.md):

* ``cable_transmission`` ``estop``: the transmission answers every sample with zero;
* ``arm_plant`` ``motor.stop``: the motor stage (the driver) applies zero whatever it is sent.

``StopPaths.stop()`` sets both and waits at most ``deadline`` seconds for their answers: every
path confirmed, HTTP 200; a path that did not confirm in time (its node stopped, killed,
flooded, its service blocked), 503 naming it and why, the others latched all the same. An
unconfirmed STOP path is tried again, each attempt logged, until it confirms or the operator
cancels (``cancel()``): a transmission that was SIGSTOPped latches as soon as it runs again, a
restarted one (which starts with ``estop`` false) as soon as it is discovered.

``release()`` clears both, on purpose (the console's token): 200 only when both confirmed. When
a path does not confirm the release in time, STOP is set again on every path and the
unconfirmed one retried, and the answer is 503: a release never half-happens. (A release sent
to a node that is stopped, not dead, is served when it runs again; the STOP sent after it on the
same client is served after it, so the node ends latched, not released behind the operator's
back.) A release is never retried: torque must not come back later than the operator asked.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from dataclasses import dataclass

LATCHED, RELEASED, NOT_REACHED = 'latched', 'released', 'not reached'
"""What the page shows of a path: its latch confirmed set, confirmed clear, or not confirmed."""


@dataclass(frozen=True)
class StopPath:
    """One of STOP's paths: a node's bool parameter (true: latched)."""

    node: str
    parameter: str
    what: str
    """What it stops, for people: 'the cable transmission', 'the motor stage'."""

    @property
    def name(self) -> str:
        return f'{self.node} {self.parameter}'


STOP_PATHS = (
    StopPath('cable_transmission', 'estop', 'the cable transmission'),
    StopPath('arm_plant', 'motor.stop', 'the motor stage'),
)
"""STOP's paths, each alone enough to hold the motor at zero."""

RETRY_INTERVAL = 0.5
"""s between a failed STOP attempt and the next (an attempt itself lasts up to the deadline)."""

Setter = Callable[[StopPath, bool, float], Awaitable[tuple[bool, str]]]
"""Set a path's latch to a value within a timeout (s): (confirmed, the node's reason or why
not). May raise nothing; cancelling it withdraws the request (no more copies are sent)."""


@dataclass
class PathState:
    """What the console knows of one path."""

    wanted: bool | None = None
    """What the console last asked of it (True: latched; None: nothing yet)."""
    confirmed: bool = False
    """The node confirmed ``wanted``."""
    reason: str = ''
    """Why the last attempt did not confirm ('' : it did, or none finished yet)."""
    attempts: int = 0
    """Attempts for ``wanted`` so far."""
    retrying: bool = False


class StopPaths:
    """STOP and release over ``STOP_PATHS`` (see the module)."""

    def __init__(self, setter: Setter, deadline: float = 3.0,
                 log: Callable[[str], None] = print, warn: Callable[[str], None] = print,
                 paths: tuple[StopPath, ...] = STOP_PATHS,
                 retry_interval: float = RETRY_INTERVAL) -> None:
        self.setter, self.deadline = setter, deadline
        self.log, self.warn = log, warn
        self.paths = paths
        self.retry_interval = retry_interval
        self.states = {path.node: PathState() for path in paths}
        self._tasks: dict[str, asyncio.Task[None]] = {}
        self._settled: dict[str, asyncio.Event] = {}
        self._generation = 0
        """Counts the operator's STOP and release requests: the newest decides."""

    # -- the operator's requests ----------------------------------------------------------------
    async def stop(self) -> tuple[int, dict[str, object]]:
        """Latch every path; (HTTP status, answer): 200 every path confirmed, else 503."""
        if not await self._ask(True, retry=True):
            return 409, self._answer(False, 'STOP superseded by a later request while its '
                                     'answers were awaited (the page shows where it stands)')
        missing = self._unconfirmed()
        if not missing:
            return 200, self._answer(True, 'STOP latched on every path ('
                                     f'{", ".join(p.name for p in self.paths)}): zero motor '
                                     'torque until released')
        latched = [p for p in self.paths if p not in missing]
        return 503, self._answer(False, (
            f'STOP not confirmed by {self._why(missing)}; '
            + (f'latched: {", ".join(p.name for p in latched)} ({self._alone(latched)} the '
               'motor at zero); ' if latched else 'no path confirmed it; ')
            + f'retrying {", ".join(p.node for p in missing)} until it confirms or STOP is '
            'cancelled (POST /api/stop/cancel)'))

    async def release(self) -> tuple[int, dict[str, object]]:
        """Release every path; 200 when all confirmed, else STOP set again on all and 503."""
        if not await self._ask(False, retry=False):
            return 409, self._answer(False, 'release superseded by a STOP while its answers '
                                     'were awaited: STOP stands')
        missing = self._unconfirmed()
        if not missing:
            return 200, self._answer(True, 'STOP released on every path: torque resumes after '
                                     "the watchdog's recovery, ramping up")
        why = self._why(missing)
        self.warn(f'release not confirmed by {why}: setting STOP again on every path')
        current = await self._ask(True, retry=True)
        still = self._unconfirmed() if current else []
        latched = [p for p in self.paths if p not in still]
        return 503, self._answer(False, (
            f'release not confirmed by {why}; so STOP is set again on every path (a release '
            'never half-happens): '
            + (f'latched: {", ".join(p.name for p in latched)}' if latched else 'none latched')
            + (f'; retrying {", ".join(p.node for p in still)}' if still else '')))

    def cancel(self) -> dict[str, object]:
        """Stop retrying unconfirmed STOP paths (they stay as they are: not reached)."""
        cancelled = [node for node, task in self._tasks.items() if not task.done()]
        for node in cancelled:
            self._tasks[node].cancel()
            self.states[node].retrying = False
        self.warn(f'STOP retries cancelled by the operator: {", ".join(cancelled) or "none"}')
        return {'ok': True, 'paths': self.view(),
                'reason': (f'stopped retrying {", ".join(cancelled)}: not confirmed'
                           if cancelled else 'no STOP path was being retried')}

    async def close(self) -> None:
        for task in self._tasks.values():
            task.cancel()
        await asyncio.gather(*self._tasks.values(), return_exceptions=True)

    def view(self) -> dict[str, dict[str, object]]:
        """Each path as the console knows it: wanted, confirmed, reason, attempts, retrying."""
        return {p.node: {'parameter': p.parameter, 'what': p.what,
                         'wanted': None if s.wanted is None else (LATCHED if s.wanted
                                                                  else RELEASED),
                         'state': self.state(p.node), 'confirmed': s.confirmed,
                         'reason': s.reason, 'attempts': s.attempts, 'retrying': s.retrying}
                for p in self.paths for s in (self.states[p.node],)}

    def state(self, node: str) -> str | None:
        """LATCHED, RELEASED or NOT_REACHED as the console last asked; None: never asked."""
        s = self.states[node]
        if s.wanted is None:
            return None
        if not s.confirmed:
            return NOT_REACHED
        return LATCHED if s.wanted else RELEASED

    # -- doing it -------------------------------------------------------------------------------
    async def _ask(self, latched: bool, retry: bool) -> bool:
        """
        Ask every path for ``latched``; return once all confirmed or the deadline passed.

        Whatever was being asked of a path before is withdrawn first, at once (a cancelled
        request sends no more copies before the new one goes). False: a later request took over
        meanwhile (this one's outcome is that one's to tell).
        """
        self._generation += 1
        mine = self._generation
        for path in self.paths:
            task = self._tasks.pop(path.node, None)
            if task is not None:
                task.cancel()
            self.states[path.node] = PathState(wanted=latched, retrying=retry)
            self._settled[path.node] = asyncio.Event()
            self._tasks[path.node] = asyncio.create_task(self._drive(path, latched, retry))
        # STOP: until each confirmed (it is retried meanwhile); release: until each answered.
        waits = ([asyncio.create_task(self._settled[p.node].wait()) for p in self.paths]
                 if retry else [self._tasks[p.node] for p in self.paths])
        _, pending = await asyncio.wait(waits, timeout=self.deadline)
        if mine != self._generation:
            return False
        for path, wait in zip(self.paths, waits):
            if retry:
                wait.cancel()
            elif wait in pending:  # a release is never sent late
                self._tasks[path.node].cancel()
            s = self.states[path.node]
            if not s.confirmed and not s.reason:
                s.reason = f'no answer within {self.deadline:g} s'
        return True

    async def _drive(self, path: StopPath, latched: bool, retry: bool) -> None:
        """Attempt ``latched`` on ``path`` until it confirms (or once, without ``retry``)."""
        s, settled = self.states[path.node], self._settled[path.node]
        word = 'STOP' if latched else 'release'
        try:
            while True:
                s.attempts += 1
                ok, reason = await self.setter(path, latched, self.deadline)
                if ok:
                    s.confirmed, s.reason, s.retrying = True, '', False
                    self.log(f'{word} confirmed by {path.name} (attempt {s.attempts})')
                    settled.set()
                    return
                s.reason = reason or 'refused without a reason'
                self.warn(f'{word} attempt {s.attempts} on {path.name} not confirmed: '
                          f'{s.reason}' + ('; trying again' if retry else ''))
                if not retry:
                    return
                await asyncio.sleep(self.retry_interval)
        finally:
            if not s.confirmed:
                s.retrying = False

    def _unconfirmed(self) -> list[StopPath]:
        return [p for p in self.paths if not self.states[p.node].confirmed]

    def _why(self, paths: list[StopPath]) -> str:
        return '; '.join(f'{p.name} ({p.what}): {self.states[p.node].reason}' for p in paths)

    @staticmethod
    def _alone(latched: list[StopPath]) -> str:
        return 'it alone holds' if len(latched) == 1 else 'they hold'

    def _answer(self, ok: bool, reason: str) -> dict[str, object]:
        return {'ok': ok, 'reason': reason, 'paths': self.view()}
