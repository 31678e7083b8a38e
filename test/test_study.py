# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
exosuit-study on a real Dask cluster: the same table as the serial run, whatever happens.

A scheduler and two worker processes (``dask scheduler`` / ``dask worker``, no nanny) run on
127.0.0.1 as subprocesses, stopped at the end even when a test fails. One 12-trial study (two
wearers × two sensor presets × unassisted, GC and AGC; 1 s trials at 200 Hz, lockstep) is run
serially (``--workers 0``) once as the reference; then on the cluster, where its table must be
the serial one bit for bit; with one worker killed mid-study, where it still completes with
every trial exactly once; and interrupted (SIGINT to the client) and ``--resume``d, where the
resumed run runs only what was missing. Every wait is on a condition with a deadline.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from exosuit_control.trials.study_engine import NAMES, RUNS, StudyTable, TABLE
from installed import tool, tool_env
import pytest
import table2

STUDY = ['--wearers', '2', '--seed', '4', '--payloads', '2', '--controllers', 'none', 'gc', 'agc',
         '--sensors', 'ideal', 'realistic', '--duration', '1', '--rate', '200']
TRIALS = 12


_env, _tool = tool_env, tool


def _dask() -> str:
    return str(Path(sys.executable).with_name('dask'))


def _wait(condition: Callable[[], bool], what: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out waiting for {what}')
        time.sleep(0.05)


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


class Cluster:
    """A scheduler and its worker processes on 127.0.0.1, each in a process group of its own."""

    def __init__(self, workdir: Path) -> None:
        self.workdir = workdir
        self.file = workdir / 'scheduler.json'
        self.scheduler = self._start('scheduler', [
            _dask(), 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
            '--scheduler-file', str(self.file)])
        _wait(lambda: self.file.is_file() and self.file.stat().st_size > 0, 'the scheduler')
        self.address = json.loads(self.file.read_text())['address']
        self.workers: list[subprocess.Popen[bytes]] = []
        self.count = 0

    def _start(self, name: str, cmd: list[str]) -> subprocess.Popen[bytes]:
        log = (self.workdir / f'{name}.log').open('wb')
        return subprocess.Popen(cmd, env=_env(), stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)

    def alive(self) -> list[subprocess.Popen[bytes]]:
        return [w for w in self.workers if w.poll() is None]

    def keep(self, n: int) -> None:
        """Start workers until ``n`` are alive, and wait until the scheduler has them."""
        while len(self.alive()) < n:
            self.count += 1
            self.workers.append(self._start(f'worker{self.count}', [
                _dask(), 'worker', '--scheduler-file', str(self.file), '--nthreads', '1',
                '--no-nanny', '--host', '127.0.0.1', '--name', f'w{self.count}']))
        _wait(lambda: self.registered() >= n, f'{n} workers to register')

    def registered(self) -> int:
        from distributed import Client

        with Client(self.address, timeout='10s') as client:
            return len(client.scheduler_info()['workers'])

    def close(self) -> None:
        for proc in (*self.workers, self.scheduler):
            _stop(proc)


@pytest.fixture(scope='module')
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    running = Cluster(tmp_path_factory.mktemp('dask'))
    try:
        yield running
    finally:
        running.close()


def _study(out: Path, *extra: str) -> subprocess.Popen[bytes]:
    log = out.with_name(out.name + '.log').open('ab')
    return subprocess.Popen([_tool('exosuit-study'), *STUDY, '--out', str(out), *extra],
                            env=_env(), stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _finish(proc: subprocess.Popen[bytes], out: Path, timeout: float = 300.0) -> int:
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        _stop(proc)
        raise AssertionError(out.with_name(out.name + '.log').read_text()) from None


def _rows(out: Path) -> list[tuple[object, ...]]:
    """Return the rows in the study's order, every column as text (NaN too: comparable)."""
    return [tuple(repr(r[name]) for name in NAMES) for r in StudyTable(out).rows()]


def _same(got: list[tuple[object, ...]], serial: list[tuple[object, ...]]) -> None:
    """Assert the tables are equal; name every cell that differs when they are not."""
    cells = [(k, name, mine, theirs) for k, (a, b) in enumerate(zip(serial, got))
             for name, mine, theirs in zip(NAMES, a, b) if mine != theirs]
    assert len(got) == len(serial) and not cells, cells[:20]


def _raw_keys(out: Path) -> list[str]:
    return [line.split(',', 1)[0] for line in (out / TABLE).read_text().splitlines()[1:]]


def _runs(out: Path) -> list[dict[str, object]]:
    return [json.loads(line) for line in (out / RUNS).read_text().splitlines()]


@pytest.fixture(scope='module')
def serial(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[object, ...]]:
    out = tmp_path_factory.mktemp('serial') / 'study'
    proc = _study(out, '--workers', '0')
    assert _finish(proc, out) == 0, out.with_name('study.log').read_text()
    rows = _rows(out)
    assert len(rows) == TRIALS
    assert {r[NAMES.index('status')] for r in rows} == {"'ok'"}
    assert (out / 'table.parquet').is_file() and (out / 'study_agc_minus_gc.png').is_file()
    return rows


def test_two_workers_give_the_serial_table_bit_for_bit(cluster, serial, tmp_path):
    cluster.keep(2)
    out = tmp_path / 'study'
    assert _finish(_study(out, '--scheduler', cluster.address), out) == 0
    _same(_rows(out), serial)
    domains = {run['pid']: run['domain'] for run in _runs(out)}
    assert len(domains) == 2  # both workers ran trials, each on a ROS domain of its own
    assert len(set(domains.values())) == 2 and -1 not in domains.values()
    assert sorted(_raw_keys(out)) == sorted(set(_raw_keys(out)))


def test_a_worker_killed_mid_study_still_completes_it_with_every_trial_once(
        cluster, serial, tmp_path):
    cluster.keep(2)
    out = tmp_path / 'study'
    proc = _study(out, '--scheduler', cluster.address)
    try:
        # Kill a worker while it holds a trial: after the first rows, mid-way.
        _wait(lambda: (out / TABLE).is_file() and len(_raw_keys(out)) >= 2, 'two rows')
        victim = cluster.alive()[0]
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=10)
        assert _finish(proc, out) == 0
    finally:
        _stop(proc)
    assert len(_raw_keys(out)) == TRIALS == len(set(_raw_keys(out)))
    _same(_rows(out), serial)
    assert sum(bool(run['counted']) for run in _runs(out)) == TRIALS


def test_an_interrupted_study_resumes_and_runs_only_what_is_missing(cluster, serial, tmp_path):
    cluster.keep(2)
    out = tmp_path / 'study'
    proc = _study(out, '--scheduler', cluster.address)
    try:
        _wait(lambda: (out / TABLE).is_file() and len(_raw_keys(out)) >= 3, 'three rows')
        proc.send_signal(signal.SIGINT)
        assert _finish(proc, out) == 130
    finally:
        _stop(proc)
    before = set(_raw_keys(out))
    assert 3 <= len(before) < TRIALS, 'the study finished before it was interrupted'
    first_runs = len(_runs(out))
    resumed = _study(out, '--scheduler', cluster.address, '--resume')
    assert _finish(resumed, out) == 0
    runs = _runs(out)[first_runs:]
    assert {run['key'] for run in runs if run['counted']} == (
        {r[0].strip("'") for r in serial} - before)
    assert all(run['key'] not in before for run in runs)  # nothing done before ran again
    assert len(_raw_keys(out)) == TRIALS == len(set(_raw_keys(out)))
    _same(_rows(out), serial)


def test_a_failing_trial_records_its_error_and_the_study_goes_on_with_bags(tmp_path):
    from dataclasses import replace

    from exosuit_control.data.bags import read_bag
    from exosuit_control.trials.study_engine import Progress, run_serial
    from exosuit_control.trials.study_spec import StudySpec, trials

    good, other = trials(StudySpec(wearers=1, controllers=('gc', 'agc'), duration=0.5,
                                   rate=200.0))
    bad = replace(other, config=replace(other.config, plant={
        **other.config.plant, 'forearm_mass': 50.0}))
    good = replace(good, bag=str(tmp_path / 'bags' / good.key))
    table = StudyTable(tmp_path)
    with table.appending() as add:
        run_serial([bad, good], add, Progress(total=2, stream=open(os.devnull, 'w')))
    first, second = table.rows()  # in the study's order: good (index 0), bad (index 1)
    assert first['status'] == 'ok' and first['error'] == '' and first['bag'] == good.bag
    assert read_bag(Path(good.bag)).complete
    assert second['status'] == 'failed' and second['bag'] == ''
    # Refused as a node process refuses it (it says why and exits with 2): a TrialError.
    assert second['error'] == ('TrialError: arm_plant: forearm_mass must be within '
                               '[0.1, 10] kg, got 50.0')


def test_a_study_on_both_plant_back_ends_says_which_and_what_the_muscles_spent(tmp_path):
    from exosuit_control.trials.study_engine import Progress, run_serial
    from exosuit_control.trials.study_spec import StudySpec, trials
    from exosuit_sim.plant_backend import true_arm

    study = trials(StudySpec(plants=('rigid_1dof', 'opensim_arm26'), payloads=(3.0,),
                             controllers=('agc',), duration=0.3))
    table = StudyTable(tmp_path)
    with table.appending() as add:
        run_serial(study, add, Progress(total=2, stream=open(os.devnull, 'w')))
    rigid, arm26 = table.rows()
    assert (rigid['plant_model'], arm26['plant_model']) == ('rigid_1dof', 'opensim_arm26')
    assert rigid['status'] == arm26['status'] == 'ok', (rigid['error'], arm26['error'])
    # Each row's arm is the back end's own: arm26's forearm is not Table 2's (its inertia about
    # the elbow axis ≈ 0.0705 kg·m², 3.5 × I_e: the parallel-axis term).
    assert rigid['inertia'] == table2.INERTIA_KG_M2
    assert rigid['sigma_true'] == pytest.approx(table2.sigma(3.0), rel=1e-12)
    forearm = true_arm('opensim_arm26', study[1].config.arm(0.0))
    assert arm26['inertia'] == forearm.inertia == pytest.approx(0.0705, abs=0.001)
    assert arm26['sigma_true'] == true_arm('opensim_arm26', study[1].config.arm()).sigma
    # The muscles' own energy: OpenSim's probe on arm26, none on the rigid arm.
    assert math.isnan(rigid['probe_metabolic_energy_j'])
    assert arm26['probe_metabolic_energy_j'] > 0.0
