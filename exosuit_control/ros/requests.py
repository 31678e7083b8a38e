# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
When to send an idempotent service request again whose answer may have been lost.

A service server can answer before its response writer has matched the client's reader
(``Client.service_is_ready`` sees only the request side): that answer is lost, and a client that
waits for it waits for ever. Discovery usually completes the match within tens of milliseconds,
so a request unanswered that long is sent again soon, then less and less often (a server that is
merely slow is not flooded): 0.05, 0.1, 0.2, 0.4, 0.8 s after the last send, then every 1 s. Only
requests that may safely be served twice are sent again (a parameter set names its values); every
copy in flight is kept, and the first answer to any of them is the answer.

The schedule is pure (time is passed in); ``answered_any`` is the waiting side's one check.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, TypeVar

FIRST_RESEND = 0.05
"""s: the first resend comes this long after the first send."""
MAX_RESEND_INTERVAL = 1.0
"""s: resends come at most this far apart (the interval doubles up to it)."""


class Resends:
    """The resend schedule of one request: ``due(now)`` says when to send it again."""

    def __init__(self, now: float, first: float = FIRST_RESEND,
                 longest: float = MAX_RESEND_INTERVAL) -> None:
        self._interval = first
        self._longest = longest
        self._next = now + first
        self.count = 0
        """Resends so far."""

    def due(self, now: float) -> bool:
        """Return whether to send the request again at ``now`` (then the next one is booked)."""
        if now < self._next:
            return False
        self.count += 1
        self._interval = min(2.0 * self._interval, self._longest)
        self._next = now + self._interval
        return True


class _Future(Protocol):
    def done(self) -> bool: ...


F = TypeVar('F', bound=_Future)


def answered_any(futures: Sequence[F]) -> F | None:
    """Return the first of the copies of a request that has been answered, or None."""
    return next((f for f in futures if f.done()), None)
