# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Join several stamped streams into one sample per stamp (no ROS, no threads)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

_MISSING = object()


class StampJoin:
    """
    Collects the messages of several streams by stamp; a stamp is complete when all have it.

    ``put`` returns the values (in ``names`` order) when its message completes a stamp, else
    None. Messages may arrive in any order and in per-stream batches (an executor may hand over
    several samples of one topic before the other): partial stamps wait in a buffer. When a stamp
    completes, older partial ones can no longer complete in order and are dropped; ``dropped``
    counts them. A sample published again in full completes again, so a publisher's resend is
    answered once per resend.
    """

    def __init__(self, names: Sequence[str], max_pending: int = 4096) -> None:
        self._index = {name: i for i, name in enumerate(names)}
        self._size = len(names)
        self._pending: dict[int, list[object]] = {}
        self._max_pending = max_pending
        self.dropped = 0

    def put(self, name: str, stamp: int, value: object) -> tuple[Any, ...] | None:
        entry = self._pending.get(stamp)
        if entry is None:
            if len(self._pending) >= self._max_pending:
                del self._pending[min(self._pending)]
                self.dropped += 1
            entry = self._pending[stamp] = [_MISSING] * self._size
        entry[self._index[name]] = value
        for item in entry:
            if item is _MISSING:
                return None
        del self._pending[stamp]
        older = [s for s in self._pending if s < stamp]
        for s in older:
            del self._pending[s]
        self.dropped += len(older)
        return tuple(entry)

    def discard_after(self, stamp: int) -> None:
        """
        Forget every partial stamp newer than ``stamp``.

        Its source started again from there: what is pending beyond it belongs to the old run.
        Not counted as dropped.
        """
        for s in [s for s in self._pending if s > stamp]:
            del self._pending[s]
