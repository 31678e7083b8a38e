# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Which of the paper's figures a sweep draws, and where: here, or in helper processes.

A sweep draws Figs. 6 (one a payload), 7, 8 and 9 (``plots``). It starts ``FIGURE_HELPERS``
child processes (``FigureHelper``) with its first trial; they import matplotlib on the core the
trials leave idle, draw each payload's Fig. 6 once its trials are in
(``results.EarlyFigures``) and share the rest at the end. This module imports no matplotlib:
the sweep's own process never does unless a helper fails (the figure is then drawn here).
The files are the same bytes wherever they are drawn (``test_summary``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import contextlib
import functools
import json
import math
import os
from pathlib import Path
import queue
import signal
import sys
import threading
from typing import cast, NamedTuple, TYPE_CHECKING

from exosuit_control.data.framing import Child, child_answers, receive, send

if TYPE_CHECKING:
    from exosuit_control.trials.plots import Trials

FIGURE_HELPERS = 2
"""Helpers a sweep starts: at its end the last Fig. 6 and Figs. 7-9 (~1.7 s of drawing) go
to both cores of a two-core machine, and the sweep's process imports no matplotlib (0.7 s
before its first trial)."""

HELPER_NICE = 10
"""How much nicer a figure helper runs than the sweep that started it."""


class Job(NamedTuple):
    """A figure to draw: the ``plots`` function's name, its arguments (the file last)."""

    figure: str
    args: tuple[object, ...]
    of: tuple[str, ...] = ()
    """The configs (JSON) of the trials it is drawn from, when those alone make it (a payload's
    Fig. 6): the same trials, the same file, so one drawn early (``results.EarlyFigures``)
    stands for it."""
    weight: float = 1.0
    """What it takes to draw, against a payload's Fig. 6 (a default sweep's: Fig. 6 0.65-0.7 s,
    Fig. 7 0.58 s, Fig. 8 0.10 s, Fig. 9 0.37 s): how ``Helpers`` shares them out."""

    @property
    def path(self) -> Path:
        return cast(Path, self.args[-1])

    def draw_here(self) -> Path:
        from exosuit_control.trials import plots

        return cast(Path, getattr(plots, self.figure)(*self.args))


def figure_6_job(out: Path, payload: float, trials: Trials) -> Job:
    """Return Fig. 6 of ``payload`` into ``out``, of ``trials`` (that payload's, in order)."""
    return Job('figure_6', (payload, list(trials), out / f'fig6_{payload:g}kg.png'),
               tuple(json.dumps(c.to_json(), sort_keys=True) for c, _ in trials))


Drawn = dict[tuple[Path, tuple[str, ...]], Callable[[], Path]]
"""Figures given to the helpers before ``Figures``: what waits for each one's path, by its
file and the trials it is of (``Job.path``, ``Job.of``)."""


class HelperError(RuntimeError):
    """A figure helper could not draw a figure, or is gone."""


class FigureHelper(Child):
    """
    A child process that draws figures for ``Figures``, started now, ended on ``close``.

    A sweep starts it before its first trial: by the last, the child has imported matplotlib
    and waits. Orders and answers go through its standard input and a pipe of its own
    (``data.framing``), in order; the child ignores SIGINT (the sweep decides what a Ctrl-C
    means) and ends at the end of its orders, so with its parent, whatever ends that. One that
    owes an answer and gives none for ``patience`` s (hung, stopped) is killed: gone, like one
    that died, its figures are drawn by the sweep itself.
    """

    PATIENCE = 60.0
    """s a helper may owe an answer without giving one (a figure takes ~1 s; its first one
    may wait for matplotlib's import, which builds the font cache on a new machine)."""

    def __init__(self, patience: float = PATIENCE) -> None:
        super().__init__(__name__)
        self._patience = patience
        self._sent = self._read = 0
        self._given: dict[int, float] = {}
        """The weight of each figure given and not yet answered, by its number."""
        self._results: dict[int, Path | str] = {}
        self._gone = False
        # A figure's data (MBs) fills the pipe while the child draws the last one: sent from a
        # thread (the write waits without the GIL), so this process goes on meanwhile.
        self._queue: queue.SimpleQueue[tuple[object, ...] | None] = queue.SimpleQueue()
        self._sender = threading.Thread(target=self._send, name='figure-helper', daemon=True)
        self._sender.start()
        # Answers are read by a thread of their own too: waited for with a deadline, looked at
        # without waiting (``load``); None once the pipe ends.
        self._answered: queue.SimpleQueue[tuple[object, ...] | None] = queue.SimpleQueue()
        self._reader = threading.Thread(target=self._receive, name='figure-answers',
                                        daemon=True)
        self._reader.start()

    def _send(self) -> None:
        while (order := self._queue.get()) is not None:
            try:
                send(self._orders, order)
            except (BrokenPipeError, ValueError):  # gone: its answers say so
                return

    def _receive(self) -> None:
        try:
            while (answer := receive(self._answers)) is not None:
                self._answered.put(answer)
        except (OSError, ValueError):  # closed under it: the end
            pass
        self._answered.put(None)

    def draw(self, job: Job) -> Callable[[], Path]:
        """Have the child draw ``job``; return what waits for its path (``HelperError``)."""
        self._queue.put(('draw', job.figure, job.args))
        number, self._sent = self._sent, self._sent + 1
        self._given[number] = job.weight
        return functools.partial(self._result, number)

    def load(self) -> float:
        """Return the weight of the figures it has still to draw (inf once it is gone)."""
        while self._given and not self._gone and self._take_answer(wait=False):
            pass
        if self._gone or (self._child.poll() is not None and not self._given):
            return math.inf
        return math.fsum(self._given.values())

    def _take_answer(self, wait: bool) -> bool:
        """
        Take the next answer if there is one, or with ``wait`` once it comes; True if taken.

        Waited for no longer than its patience: a helper that owes it that long is killed.
        """
        try:
            answer = self._answered.get(block=wait, timeout=self._patience if wait else None)
        except queue.Empty:
            if wait:  # hung, stopped
                self._child.kill()
                self._gone = True
            return False
        if answer is None:
            self._gone = True
            return False
        self._results[self._read] = cast('Path | str', answer[1])
        self._given.pop(self._read, None)
        self._read += 1
        return True

    def _result(self, number: int) -> Path:
        while number >= self._read:
            if self._gone:
                code = self._child.wait()
                raise HelperError(f'it exited with status {code}' if code >= 0 else
                                  f'it ended by signal {-code}')
            self._take_answer(wait=True)
        result = self._results.pop(number)
        if isinstance(result, str):
            raise HelperError(result)
        return result

    def close(self, timeout: float = 30.0) -> None:
        self._queue.put(None)
        self._sender.join(timeout=timeout)
        super().close(timeout)
        self._reader.join(timeout=timeout)


class Helpers:
    """Figure helpers, each figure given to the one with the least still to draw."""

    def __init__(self, helpers: Sequence[FigureHelper] = ()) -> None:
        self._helpers = list(helpers)

    def __bool__(self) -> bool:
        return bool(self._helpers)

    def draw(self, job: Job) -> Callable[[], Path]:
        """Give ``job`` to the helper with the least weight still to draw; return its wait."""
        loads = [h.load() for h in self._helpers]
        return self._helpers[loads.index(min(loads))].draw(job)


class Figures:
    """
    Figs. 6 (one a payload), 7, 8 and 9 into ``out``, each given out as soon as its data is.

    Made of the trials' series: the figures of those alone go to the helpers at once (the
    heaviest first, each to the one with the least still to draw), while this process makes
    the sweep's table; ``finish`` takes that table for Fig. 8 and returns the paths in order.
    Without helpers, or where one fails, a figure is drawn here: the same files. ``drawn``:
    figures the helpers have been drawing since their trials came in, taken for those of the
    same file and trials.
    """

    def __init__(self, out: Path, trials: Trials, helpers: Helpers | None = None,
                 drawn: Drawn | None = None) -> None:
        self._out, self._helpers = out, helpers
        payloads = sorted({c.payload_kg for c, _ in trials})
        self._jobs = {k: figure_6_job(out, payload, [(c, s) for c, s in trials
                                                     if c.payload_kg == payload])
                      for k, payload in enumerate(payloads)}
        self._fig8 = len(payloads) + 1  # Figs. 7, 8 and 9 after them, in that order
        self._jobs[self._fig8 - 1] = Job('figure_7', (trials, out / 'fig7_parameter_error.png'),
                                         weight=0.9)
        self._jobs[self._fig8 + 1] = Job('figure_9', (trials, out / 'fig9_metabolic_cost.png'),
                                         weight=0.6)
        early = dict(drawn or {})
        self._there = {k: early.pop((job.path, job.of)) for k, job in self._jobs.items()
                       if job.of and (job.path, job.of) in early}
        for other in early.values():  # of other trials: its file is drawn again, once saved
            with contextlib.suppress(HelperError):
                other()
        self._give([k for k in self._jobs if k not in self._there])

    def _give(self, numbers: Sequence[int]) -> None:
        if self._helpers:
            for k in sorted(numbers, key=lambda k: -self._jobs[k].weight):
                self._there[k] = self._helpers.draw(self._jobs[k])

    def finish(self, table: Sequence[dict[str, object]]) -> list[Path]:
        """Draw Fig. 8 of ``table`` too; return every figure's path once all are drawn."""
        self._jobs[self._fig8] = Job('figure_8', (table, self._out /
                                                  'fig8_metabolic_reduction.png'), weight=0.15)
        self._give([self._fig8])
        paths = {k: job.draw_here() for k, job in self._jobs.items() if k not in self._there}
        for k, pending in self._there.items():
            try:
                paths[k] = pending()
            except HelperError as failed:
                print(f'figure helper: {failed}; drawn here', file=sys.stderr)
                paths[k] = self._jobs[k].draw_here()
        return [paths[k] for k in sorted(paths)]


def _help() -> None:
    """Draw what the parent asks for until it stops asking: the helper's loop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Its start (importing matplotlib, ~1 s) comes with a sweep's first trial: that goes first.
    os.nice(HELPER_NICE)
    from exosuit_control.trials import plots

    answers = child_answers()
    while (order := receive(sys.stdin.buffer)) is not None:
        _, figure, args = order
        try:
            answer: tuple[object, ...] = ('drawn', getattr(plots, cast(str, figure))(
                *cast('tuple[object, ...]', args)))
        except Exception as exc:  # noqa: BLE001 - the parent draws it itself
            answer = ('failed', f'{figure} failed: {type(exc).__name__}: {exc}')
        send(answers, answer)
    # Every order answered, every figure saved and closed: the interpreter's teardown
    # (~0.25 s with matplotlib loaded) would only keep the sweep waiting in ``close``.
    os._exit(0)


if __name__ == '__main__':
    _help()
