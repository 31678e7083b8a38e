# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The resend schedule of idempotent requests whose answers may be lost (``ros.requests``)."""

from exosuit_control.ros.requests import answered_any, Resends
import pytest


def test_first_resends_come_fast_then_back_off_to_once_a_second():
    schedule = Resends(0.0)
    sent = [0.0]
    for k in range(1, 50_001):  # 5 s, looked at every 0.1 ms
        now = k / 10_000
        if schedule.due(now):
            sent.append(now)
    gaps = [b - a for a, b in zip(sent, sent[1:])]
    # 0.05 s after the send, then 0.1, 0.2, 0.4, 0.8 after each resend, then every 1 s.
    assert gaps == pytest.approx([0.05, 0.1, 0.2, 0.4, 0.8, 1.0, 1.0, 1.0], abs=2e-4)
    assert schedule.count == 8


def test_a_request_answered_at_once_is_never_sent_again():
    schedule = Resends(10.0)
    assert not schedule.due(10.0) and not schedule.due(10.049)
    assert schedule.count == 0


def test_a_late_look_sends_once_not_a_burst():
    schedule = Resends(0.0)
    assert schedule.due(30.0)  # the waiter was busy for 30 s: one resend, not 30
    assert not schedule.due(30.0)
    assert schedule.count == 1


class _Done:
    def __init__(self, done: bool) -> None:
        self._done = done

    def done(self) -> bool:
        return self._done


def test_the_first_copy_answered_is_the_answer():
    first, second, third = _Done(False), _Done(True), _Done(True)
    assert answered_any([first, second, third]) is second
    assert answered_any([first]) is None
