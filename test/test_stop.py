# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
STOP's two paths without ROS: the motor stage's latch, the door, and the console's STOP logic.

The motor stage's latch (``motor.StopLatch`` in ``MotorGuard``) holds zero whatever it is sent;
the parameter door lets a STOP through a flood; ``console.stop.StopPaths`` answers 200 only
when both paths confirmed, 503 naming the one that did not, retries it until it confirms or is
cancelled, and never leaves a release half done. The nodes here are fakes that answer, stall
(a SIGSTOPped process: what was sent to it is served when it runs again) or refuse; the live
graph's version is ``test_stop_live.py``.
"""

from __future__ import annotations

import asyncio
from typing import Any

from exosuit_control.console.stop import (
    LATCHED,
    NOT_REACHED,
    RELEASED,
    STOP_PATHS,
    StopPath,
    StopPaths,
)
from exosuit_control.control.admission import ParameterAdmission, RateSettings, Requested
from exosuit_control.control.motor import MotorGuard, MotorLimits
import pytest

DEADLINE = 0.2
"""s: the fakes' deadline, short (their answers come at once or never)."""


def test_the_motor_stage_latch_holds_zero_whatever_it_is_sent_until_released():
    guard = MotorGuard(MotorLimits(max_torque=2.0, max_torque_rate=1000.0))
    guard.reset(0.0)
    assert guard.source(1, 1, True, 0.0) is None
    assert guard.apply(1.5, 0.01) == 1.5  # followed (a rise of 1.5 within 10 N·m)
    assert guard.stop.set_latched(True, at=10_000_000)
    assert guard.stop.after == 10_000_000 and guard.stop.latches == 1
    applied = [guard.apply(command, 0.01 + 0.001 * k)
               for k, command in enumerate((1.5, 2.0, 1e9, float('inf'), 0.5) * 20, 1)]
    assert applied == [0.0] * 100 and guard.counts['stopped'] == 100
    assert not guard.stop.set_latched(True, at=99)  # a second STOP: no new latch, nor stamp
    assert guard.stop.after == 10_000_000 and guard.stop.latches == 1
    assert guard.stop.set_latched(False)
    assert guard.stop.after is None
    # Released: torque rises from zero within the rate limit (1 N·m in 1 ms), not at once.
    assert guard.apply(2.0, 0.111) == pytest.approx(1.0)
    assert guard.apply(2.0, 0.112) == pytest.approx(2.0)


def test_a_stop_passes_the_parameter_door_through_a_flood():
    door = ParameterAdmission(RateSettings(rate=50.0, burst=100.0))
    other = [Requested('slack_tolerance', True)]
    stop = [Requested('estop', True, stops=True)]
    admitted = sum(door.check(0.001 * k, other).admitted for k in range(1000))
    assert admitted < 200  # the flood is held back ...
    assert door.check(1.0, stop).admitted  # ... a STOP is not
    assert not door.check(1.0, other).admitted
    # A request that also changes something else is not a STOP: it waits its turn.
    assert not door.check(1.0, [*stop, *other]).admitted


class FakeNode:
    """
    One node's parameter service: answers at once, stalls, or is not there.

    Stalled (SIGSTOP), what is sent to it waits and is served in order when it runs again;
    absent (killed), nothing is sent.
    """

    def __init__(self) -> None:
        self.latched = False
        self.stalled = False
        self.absent = False
        self.queue: list[tuple[bool, asyncio.Future[None]]] = []
        self.served: list[bool] = []

    def resume(self) -> None:
        self.stalled = False
        for value, answered in self.queue:
            self.latched = value
            self.served.append(value)
            if not answered.done():
                answered.set_result(None)
        self.queue.clear()

    async def serve(self, value: bool, timeout: float) -> tuple[bool, str]:
        if self.absent:
            await asyncio.sleep(timeout / 4)
            return False, 'set_parameters is not available (is the node running?)'
        answered: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self.queue.append((value, answered))  # sent: served now, or when it runs again
        if not self.stalled:
            self.resume()
        try:
            await asyncio.wait_for(asyncio.shield(answered), timeout)
        except TimeoutError:
            return False, f'set_parameters: no answer within {timeout:g} s'
        return True, ''


class Graph:
    """The two STOP paths' nodes, and the console's STOP logic over them; its log kept."""

    def __init__(self) -> None:
        self.nodes = {path.node: FakeNode() for path in STOP_PATHS}
        self.lines: list[str] = []
        self.stops = StopPaths(self._set, DEADLINE, self.lines.append, self.lines.append,
                               retry_interval=0.02)

    async def _set(self, path: StopPath, value: bool, timeout: float) -> tuple[bool, str]:
        return await self.nodes[path.node].serve(value, timeout)

    @property
    def cable(self) -> FakeNode:
        return self.nodes['cable_transmission']

    @property
    def plant(self) -> FakeNode:
        return self.nodes['arm_plant']

    def states(self) -> dict[str, Any]:
        return {node: path['state'] for node, path in self.stops.view().items()}


async def until(condition: Any, what: str, timeout: float = 5.0) -> None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while not condition():
        assert loop.time() < deadline, f'timed out waiting for {what}'
        await asyncio.sleep(0.01)


def test_stop_and_release_with_both_paths_there_answer_200():
    async def run() -> None:
        g = Graph()
        status, answer = await g.stops.stop()
        assert status == 200 and answer['ok'], answer
        assert g.cable.latched and g.plant.latched
        assert g.states() == {'cable_transmission': LATCHED, 'arm_plant': LATCHED}
        status, answer = await g.stops.release()
        assert status == 200 and answer['ok'], answer
        assert not g.cable.latched and not g.plant.latched
        assert g.states() == {'cable_transmission': RELEASED, 'arm_plant': RELEASED}
        await g.stops.close()
    asyncio.run(run())


def test_a_stalled_cable_gets_503_naming_it_and_is_latched_by_the_retry_when_it_runs_again():
    async def run() -> None:
        g = Graph()
        g.cable.stalled = True
        status, answer = await g.stops.stop()
        assert status == 503 and not answer['ok']
        assert 'cable_transmission estop' in answer['reason'] and 'no answer' in answer['reason']
        assert 'latched: arm_plant motor.stop' in answer['reason'], answer['reason']
        assert g.plant.latched and not g.cable.latched  # the motor stage holds it alone
        assert g.states() == {'cable_transmission': NOT_REACHED, 'arm_plant': LATCHED}
        await until(lambda: g.stops.states['cable_transmission'].attempts >= 3,
                    'the console to try again')
        assert g.stops.view()['cable_transmission']['retrying']
        g.cable.resume()  # SIGCONT
        await until(lambda: g.states()['cable_transmission'] == LATCHED, 'the retry to latch')
        assert g.cable.latched and g.cable.served and all(g.cable.served)
        assert any('STOP attempt 1 on cable_transmission estop not confirmed' in line
                   for line in g.lines), g.lines
        assert any(line.startswith('STOP confirmed by cable_transmission estop (attempt')
                   for line in g.lines), g.lines
        await g.stops.close()
    asyncio.run(run())


def test_retries_of_an_absent_path_go_on_until_the_operator_cancels_them():
    async def run() -> None:
        g = Graph()
        g.cable.absent = True
        status, answer = await g.stops.stop()
        assert status == 503 and 'not available' in answer['reason'], answer
        await until(lambda: g.stops.states['cable_transmission'].attempts >= 3, 'retries')
        answer = g.stops.cancel()
        assert answer['ok'] and 'cable_transmission' in answer['reason']
        attempts = g.stops.states['cable_transmission'].attempts
        await asyncio.sleep(5 * DEADLINE)
        assert g.stops.states['cable_transmission'].attempts == attempts  # no more
        view = g.stops.view()['cable_transmission']
        assert view['state'] == NOT_REACHED and not view['retrying']
        assert g.plant.latched
        await g.stops.close()
    asyncio.run(run())


def test_a_release_with_one_path_stalled_is_503_and_leaves_every_path_latched():
    async def run() -> None:
        g = Graph()
        assert (await g.stops.stop())[0] == 200
        g.cable.stalled = True
        status, answer = await g.stops.release()
        assert status == 503 and not answer['ok']
        assert 'release not confirmed by cable_transmission estop' in answer['reason']
        assert 'STOP is set again on every path' in answer['reason'], answer['reason']
        assert g.plant.latched  # released, then latched again: never half released
        assert g.plant.served == [True, False, True]
        g.cable.resume()  # the release it was sent is served, then the STOP sent after it
        await until(lambda: g.states()['cable_transmission'] == LATCHED, 'the retry to latch')
        assert g.cable.latched and g.cable.served[-1] is True
        assert False in g.cable.served
        # Now both answer: released on purpose, 200.
        assert (await g.stops.release())[0] == 200
        assert not g.cable.latched and not g.plant.latched
        await g.stops.close()
    asyncio.run(run())


def test_a_stop_pressed_during_a_release_stands():
    async def run() -> None:
        g = Graph()
        assert (await g.stops.stop())[0] == 200
        g.cable.stalled = True
        release = asyncio.create_task(g.stops.release())
        await asyncio.sleep(DEADLINE / 4)
        stop = asyncio.create_task(g.stops.stop())
        g.cable.resume()
        (released, _), (stopped, _) = await release, await stop
        assert released == 409 and stopped == 200
        assert g.cable.latched and g.plant.latched
        await g.stops.close()
    asyncio.run(run())
