# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
How a study runs: one trial to one row, the table that survives, serially or on Dask.

* ``run_row`` runs one ``StudyTrial`` in the calling process (``in-process``: private context,
  lockstep) and returns its row (``COLUMNS``) and its run facts (host, pid, wall time, which are
  not results and go to ``runs.jsonl``); a trial that fails returns a row with its error.
* ``StudyTable`` is ``DIR/table.csv``, one row appended (flushed and synced) as each trial
  finishes, named by the trial's key; a key already there is never written again, so a trial
  run twice (a worker lost after it finished) is counted once, and ``--resume`` runs only the
  keys missing. ``rows`` reads it back in the study's order; ``write_parquet`` writes
  ``DIR/table.parquet`` from it.
* ``run_serial`` runs the trials one after another here (``study_dask.run_dask``: on Dask).
"""

from __future__ import annotations

import atexit
from collections.abc import Callable, Iterable, Iterator
import contextlib
import csv
from dataclasses import dataclass
import io
import json
import math
import os
from pathlib import Path
import socket
import sys
import time
from typing import IO, TYPE_CHECKING

from exosuit_control.trials.study_spec import ARM_FIELDS, StudyTrial
from exosuit_control.trials.summary import TrialSummary
from exosuit_sim.plant_backend import PlantBackendError, true_arm

if TYPE_CHECKING:  # live imports rclpy, which the report, importing this module, must not
    from exosuit_control.trials.live import WarmGraphs

COLUMNS: tuple[tuple[str, type], ...] = (
    ('key', str), ('index', int), ('wearer', int), ('sex', str), ('stature_m', float),
    ('body_mass_kg', float), *((name, float) for name in ARM_FIELDS),
    ('sigma_distance', float),
    ('controller', str), ('estimator', str), ('payload_kg', float), ('sensors', str),
    ('seed', int), ('gc_error', float), ('reference', str), ('duration_s', float),
    ('rate_hz', float), ('plant_model', str),
    ('status', str), ('error', str),
    ('rms_human_torque_nm', float), ('peak_human_torque_nm', float),
    ('rms_tracking_error_rad', float), ('max_tracking_error_rad', float),
    ('sigma_true', float), ('sigma_hat_final', float), ('sigma_error_final', float),
    ('sigma_error_at_1s', float), ('sigma_convergence_time_s', float),
    ('metabolic_energy_j', float), ('probe_metabolic_energy_j', float),
    ('missed_commands', int), ('refused_samples', int),
    ('unestimated_samples', int), ('peak_velocity_rad_s', float),
    ('bag', str),
)
"""
The table's columns and their types: what a trial is and what it measured.

Nothing that depends on the wall clock: the plant's ``stale_commands`` and ``resends`` (a
command or request that came late, twice, with no effect on the trial) go to ``runs.jsonl``.
"""
NAMES = tuple(name for name, _ in COLUMNS)
TYPES = dict(COLUMNS)
Cell = float | int | str
"""A cell of the table: of its column's type (``COLUMNS``)."""
Row = dict[str, Cell]
"""A row of the table, by column name."""
Facts = dict[str, object]
"""How a trial ran (a line of ``runs.jsonl``): host, pid, domain, wall time, counts."""
Add = Callable[[Row, Facts], bool]
"""Append a trial's row and facts to the study (False: its key was there already)."""
FIGURES = ('rms_human_torque_nm', 'peak_human_torque_nm', 'rms_tracking_error_rad',
           'max_tracking_error_rad', 'sigma_true', 'sigma_hat_final', 'sigma_error_final',
           'sigma_error_at_1s', 'sigma_convergence_time_s', 'metabolic_energy_j',
           'probe_metabolic_energy_j', 'missed_commands', 'refused_samples', 'unestimated_samples',
           'peak_velocity_rad_s')
"""The columns a trial measures (NaN or -1 in a failed trial's row)."""
TABLE = 'table.csv'
PARQUET = 'table.parquet'
RUNS = 'runs.jsonl'
SPEC = 'study.yaml'
SWEEP_SPEC = 'sweep.yaml'
"""An ``exosuit-sweep`` DIR's spec: its table is of the paper's grid, its report from its bags."""
NODE_LOGGERS = ('arm_plant', 'agc_controller', 'cable_transmission', 'metabolic_monitor',
                'trial_observer')


def row_key(row: Row) -> str:
    """Return the row's ``key`` (a str column)."""
    return str(row['key'])


def _blank(name: str) -> Cell:
    kind = TYPES[name]
    return math.nan if kind is float else -1 if kind is int else ''


def trial_columns(trial: StudyTrial) -> Row:
    """Return the columns that say what a trial is (known before it runs)."""
    c = trial.config
    try:  # the forearm alone (no payload), arm26's own on opensim_arm26
        arm = true_arm(c.plant_model, c.arm(0.0))
    except (PlantBackendError, LookupError):  # not here: the trial fails and its row says why
        arm = c.arm(0.0)
    return {'key': trial.key, 'index': trial.index, 'wearer': trial.wearer, 'sex': trial.sex,
            'stature_m': trial.stature_m, 'body_mass_kg': trial.body_mass_kg,
            **{name: float(getattr(arm, name)) for name in ARM_FIELDS},
            'sigma_distance': trial.sigma_distance,
            'controller': c.controller, 'estimator': c.estimator, 'payload_kg': c.payload_kg,
            'sensors': c.sensors, 'seed': c.seed, 'gc_error': c.gc_error,
            'reference': c.reference, 'duration_s': c.duration_s, 'rate_hz': c.rate_hz,
            'plant_model': c.plant_model}


def failed_row(trial: StudyTrial, error: str) -> Row:
    """Return the row of a trial that did not finish, with its error."""
    return {**{name: _blank(name) for name in NAMES}, **trial_columns(trial),
            'status': 'failed', 'error': error}


worker_domain: list[int] = []
"""The ROS domain this process holds for its trials (``study_dask.WorkerDomain``); empty: a
free one per trial."""


def _quiet_nodes() -> None:
    """Let the in-process nodes log warnings and errors only (a study runs thousands)."""
    from rclpy.impl.logging_severity import LoggingSeverity
    import rclpy.logging

    for name in NODE_LOGGERS:
        rclpy.logging.set_logger_level(name, LoggingSeverity.WARN)


RUN_COUNTS = ('stale_commands', 'resends')
"""The summary's counts that depend on the wall clock: run facts, not results."""


def row_of(trial: StudyTrial, summary: TrialSummary,
           bag: str | None) -> tuple[Row, Facts]:
    """Return (the row, the wall-clock counts) of a trial that finished with ``summary``."""
    return ({**{name: _blank(name) for name in NAMES}, **trial_columns(trial),
             'status': 'ok', **{name: getattr(summary, name) for name in FIGURES},
             'bag': bag or ''},
            {name: getattr(summary, name) for name in RUN_COUNTS})


def run_facts(trial: StudyTrial, row: Row, wall_s: float, counts: Facts) -> Facts:
    """Return a trial run's facts for ``runs.jsonl``: where and how long it ran, not results."""
    return {'key': trial.key, 'index': trial.index, 'status': row['status'],
            'host': socket.gethostname(), 'pid': os.getpid(),
            'domain': worker_domain[0] if worker_domain else -1, 'wall_s': wall_s, **counts}


_warm: list[WarmGraphs] = []
"""This process's ``live.WarmGraphs`` for its in-process trials without a bag (``close_warm``)."""


def close_warm() -> None:
    """Stop this process's warm graph, if it has one (at exit, and at a serial study's end)."""
    while _warm:
        with contextlib.suppress(Exception):  # at exit rclpy may have gone first
            _warm.pop().held.close()


atexit.register(close_warm)


def _run(trial: StudyTrial, bag: str | None, storage: str,
         warm: bool = True) -> tuple[Row, Facts]:
    """
    Run ``trial``; return its row and counts.

    Without a bag (and ``warm``), on this process's warm graph (``live.WarmGraphs``: its domain,
    context and graph kept from one trial to the next, the same results bit for bit as on a
    fresh one), dropped after a trial that raised or tripped a fault. A trial with a bag runs
    on a fresh graph: a warm graph's recorder process would be tied to the thread that started
    it (``orphan_guard``), a Dask worker's task thread.
    """
    from exosuit_control.trials.live import record_trial, WarmGraphs

    domain = worker_domain[0] if worker_domain else None
    graphs = None
    if warm and bag is None:
        if not _warm:
            _warm.append(WarmGraphs(contextlib.ExitStack(), storage, domain))
        graphs = _warm[0]
    try:
        result = record_trial(trial.config, bag, storage, domain=domain,
                              announce=lambda _text: None,
                              warm=None if graphs is None else graphs.for_trial(trial.config))
    except BaseException:
        if graphs is not None:
            close_warm()
        raise
    if graphs is not None:
        graphs.after(result)
    return row_of(trial, result.summary, bag)


def run_row(trial: StudyTrial, storage: str = 'mcap') -> tuple[Row, Facts]:
    """
    Run ``trial`` here (lockstep, as its config deploys it) and return (its row, its run facts).

    A study's trials are in-process (private context); a sweep's may start node processes.
    A trial that raises gives a failed row with the error (and, with ``record_failed``, is
    run again with its bag recorded: a lockstep trial fails the same way twice). Only
    KeyboardInterrupt and SystemExit go through. ``storage``: the bag's storage plugin.
    """
    _quiet_nodes()
    began = time.perf_counter()
    bag = trial.bag if trial.bag and not trial.record_failed else None
    counts: Facts = {}
    try:
        row, counts = _run(trial, bag, storage)
    except Exception as exc:  # noqa: BLE001 - any failure is the trial's, recorded in its row
        row = failed_row(trial, f'{type(exc).__name__}: {exc}'.strip())
        if trial.bag and trial.record_failed:
            with contextlib.suppress(Exception):
                _run(trial, trial.bag, storage, warm=False)
            row['bag'] = trial.bag if Path(trial.bag).exists() else ''
    return row, run_facts(trial, row, time.perf_counter() - began, counts)


def _text(value: Cell) -> str:
    if isinstance(value, float):
        return repr(value)  # round-trips exactly: the table is the same bit for bit
    return str(value)


def _parse(name: str, text: str) -> Cell:
    kind = TYPES[name]
    return float(text) if kind is float else int(text) if kind is int else text


class StudyTable:
    """``DIR/table.csv``: rows appended as trials finish, one per key, synced to disk."""

    def __init__(self, directory: Path) -> None:
        self.path = directory / TABLE
        self.runs_path = directory / RUNS
        self.keys: set[str] = {row_key(row) for row in self.rows()}

    def rows(self) -> list[Row]:
        """Return the rows in the study's order, the first of each key, whole rows only."""
        if not self.path.is_file():
            return []
        with self.path.open(newline='') as handle:
            text = handle.read()
        if text and not text.endswith('\n'):  # a client killed mid-row: not a row
            text = text[:text.rfind('\n') + 1]
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header is None:
            return []
        if tuple(header) != NAMES:
            raise ValueError(f'{self.path} is not a study table of this version (its columns: '
                             f'{", ".join(header[:5])}, ...)')
        rows: dict[str, Row] = {}
        for values in reader:
            if len(values) != len(NAMES):
                continue
            try:
                row = {name: _parse(name, v) for name, v in zip(NAMES, values)}
            except ValueError:
                continue
            rows.setdefault(row_key(row), row)
        return sorted(rows.values(), key=lambda r: r['index'])

    def forget(self, keys: Iterable[str]) -> None:
        """
        Drop the rows of ``keys`` (a sweep runs them again): the file rewritten, then replaced.

        Only a sweep's trials are run again by key (its bag was incomplete); a study's
        ``--resume`` runs only keys missing from the table.
        """
        gone = set(keys) & self.keys
        if not gone:
            return
        kept = [row for row in self.rows() if row['key'] not in gone]
        fresh = self.path.with_name(self.path.name + '.new')
        with fresh.open('w', newline='') as handle:
            writer = csv.writer(handle, lineterminator='\n')
            writer.writerow(NAMES)
            writer.writerows([_text(row[name]) for name in NAMES] for row in kept)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(fresh, self.path)
        self.keys -= gone

    def _open_for_append(self) -> io.TextIOWrapper:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fresh = not self.path.is_file() or self.path.stat().st_size == 0
        if not fresh:  # cut a half-written last row off before appending after it
            with self.path.open('rb+') as raw:
                data = raw.read()
                if not data.endswith(b'\n'):
                    raw.truncate(data.rfind(b'\n') + 1)
        handle = self.path.open('a', newline='')
        if fresh:
            csv.writer(handle, lineterminator='\n').writerow(NAMES)
            handle.flush()
        return handle

    @contextlib.contextmanager
    def appending(self) -> Iterator[Add]:
        """Yield ``add(row, facts)``: append a row unless its key is there (False then)."""
        with self._open_for_append() as handle, self.runs_path.open('a') as runs:
            writer = csv.writer(handle, lineterminator='\n')

            def add(row: Row, facts: Facts) -> bool:
                runs.write(json.dumps({**facts, 'counted': row['key'] not in self.keys})
                           + '\n')
                runs.flush()
                if row['key'] in self.keys:
                    return False
                writer.writerow([_text(row[name]) for name in NAMES])
                handle.flush()
                os.fsync(handle.fileno())
                self.keys.add(row_key(row))
                return True

            yield add

    def write_parquet(self) -> Path:
        """Write ``DIR/table.parquet`` (the rows in the study's order); return its path."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        kinds = {float: pa.float64(), int: pa.int64(), str: pa.string()}
        rows = self.rows()
        schema = pa.schema([(name, kinds[kind]) for name, kind in COLUMNS])
        table = pa.table({name: [r[name] for r in rows] for name in NAMES}, schema=schema)
        path = self.path.with_name(PARQUET)
        pq.write_table(table, path)
        return path


@dataclass
class Progress:
    """Trials done and failed, rate and ETA: one line, redrawn in place on a terminal."""

    total: int
    already: int = 0
    """Done before this run (``--resume``)."""
    stream: IO[str] = sys.stdout
    done: int = 0
    failed: int = 0
    started: float = 0.0
    _last: float = 0.0

    def __post_init__(self) -> None:
        self.started = time.monotonic()
        self._tty = bool(getattr(self.stream, 'isatty', lambda: False)())

    def line(self) -> str:
        elapsed = time.monotonic() - self.started
        rate = self.done / elapsed * 60.0 if elapsed > 0 and self.done else 0.0
        left = self.total - self.already - self.done
        eta = f'{left / rate:.1f} min' if rate else '?'
        width = 24
        share = (self.already + self.done) / self.total if self.total else 1.0
        bar = '#' * round(width * share)
        return (f'[{bar:<{width}}] {self.already + self.done}/{self.total} trials, '
                f'{self.failed} failed, {rate:.1f}/min, ETA {eta}')

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += not ok
        now = time.monotonic()
        last = self.already + self.done == self.total
        if self._tty:
            self.stream.write('\r' + self.line() + ('\n' if last else ''))
            self.stream.flush()
        elif last or now - self._last >= 5.0 or self.done == 1:
            self._last = now
            print(self.line(), file=self.stream, flush=True)


def run_serial(trials: Iterable[StudyTrial], add: Add, progress: Progress) -> None:
    """Run each trial here, one after another, appending its row."""
    try:
        for trial in trials:
            row, facts = run_row(trial)
            add(row, facts)
            progress.update(row['status'] == 'ok')
    finally:
        close_warm()
