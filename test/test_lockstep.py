# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The lockstep handshake the plant and the trial player share (``ros.lockstep``)."""

from exosuit_control.ros.lockstep import Handshake, MISSED, RESEND


def test_resends_until_the_timeout_then_gives_up():
    h = Handshake(resend_period=0.05, timeout=0.2)
    h.sent(0.0)
    assert [h.due(t) for t in (0.01, 0.06)] == [None, RESEND]
    h.resent(0.06)
    assert h.due(0.07) is None and h.due(0.2) == MISSED


def test_a_player_waits_for_its_first_answer_however_long():
    h = Handshake(resend_period=0.05, timeout=0.2, first_waits=True)
    h.sent(0.0)
    assert h.due(100.0) == RESEND  # never missed: the answer is only undiscovered
    h.sent(100.0)
    assert h.due(100.3) == MISSED


def test_it_looks_twice_per_shorter_time():
    assert Handshake(resend_period=0.05, timeout=1.0).watch_period() == 0.025
