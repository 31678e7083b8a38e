# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Ctrl-C and SIGTERM in the command-line tools: KeyboardInterrupt, but never mid-spin."""

from __future__ import annotations

import os
import signal

from exosuit_control.ros import interrupts
import pytest


@pytest.fixture
def installed():
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    interrupts.install()
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_outside_a_deferred_block_interrupts_at_once(installed, sig):
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), sig)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_a_deferred_block_interrupts_when_it_ends(installed, sig):
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts.deferred():
            with interrupts.deferred():  # nested: only the outermost block raises
                os.kill(os.getpid(), sig)
                reached.append('inner')
            reached.append('outer')  # the handler has run by now, and raised nothing
        reached.append('after')
    assert reached == ['inner', 'outer']
    with interrupts.deferred():  # handled once: the next block is not interrupted
        reached.append('next')
    assert reached[-1] == 'next'
