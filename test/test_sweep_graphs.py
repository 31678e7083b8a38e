# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A sweep run three other ways gives the same summary.csv and bags as the default way.

Fresh graphs, warm node processes, Dask workers.

The reference: the sweep's default, its trials in-process one after another on one warm graph.
Two trials (GC and AGC at 3 kg, 1 s each): the second is the one a warm graph could spoil.
Apart from test_bag_trials so that the test runner can put these beside its trials.
"""

from __future__ import annotations

import json
from pathlib import Path
import subprocess

from exosuit_control.data.bags import read_bag
from exosuit_control.ros.recording import RECORDER_METADATA_KEY, trial_metadata, TRIAL_TOPICS
from exosuit_control.trials.whatif import first_by_stamp
from installed import tool, tool_env
import pytest

SWEEP_NAMESPACE = '/left_arm'
GRID = ('--payloads', '3', '--duration', '1', '--controllers', 'gc', 'agc')
TRIALS = 2
WALL_CLOCK_TOPICS = ('/diagnostics', '/parameter_events')
"""Topics whose content depends on wall time (see docs/bags.md, Determinism)."""


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """Run the sweep the default way (in-process, one warm graph) under a namespace."""
    root = tmp_path_factory.mktemp('reference')
    run = subprocess.run([tool('exosuit-sweep'), *GRID, '--in-process', '--namespace',
                          SWEEP_NAMESPACE, '--out', str(root / 'sweep')], env=tool_env(),
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    return root, run.stdout


def test_a_warm_sweep_and_fresh_graphs_give_the_same_summary_and_bags(reference, tmp_path):
    """
    The sweep's trials on one warm graph (the default) against a fresh one each.

    ``--fresh-graphs`` starts every trial's domain, context and recorder anew: summary.csv is
    the same bytes, and every bag the same messages on every topic but the wall-clock ones. The
    same for a warm graph of node processes (``exosuit_suit --warm``, one a process of the
    deployment, each trial's nodes made afresh in them), whose bags differ from the in-process
    ones only in the deployment named in their metadata.
    """
    root, output = reference
    runs = {}
    for name, options in (('fresh', ['--in-process', '--fresh-graphs']),
                          ('processes', ['--deployment', 'separate'])):
        out = tmp_path / name
        run = subprocess.run([tool('exosuit-sweep'), *GRID,
                              '--namespace', SWEEP_NAMESPACE, *options, '--out', str(out)],
                             env=tool_env(), capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stdout + run.stderr
        runs[name] = run.stdout.splitlines()[-2]
        _same_sweep(root / 'sweep', out, deployment='in-process')
    print(output.splitlines()[-2], '(warm);', runs['fresh'], '(fresh graphs);',
          runs['processes'], '(warm node processes)')


def _same_sweep(first_dir: Path, second_dir: Path, deployment: str | None = None) -> list[str]:
    """
    Assert two sweeps' summary.csv are the same bytes and their bags the same messages.

    Every topic but the wall-clock ones, each stamp's first message (resends are wall-clock);
    the trials' metadata the same but for the second's deployment, taken as ``deployment`` if
    given. Return the bags' names.
    """
    assert (second_dir / 'summary.csv').read_bytes() == (first_dir / 'summary.csv').read_bytes()
    names = sorted(p.name for p in (first_dir / 'bags').iterdir())
    assert names == sorted(p.name for p in (second_dir / 'bags').iterdir())
    for name in names:
        first, second = read_bag(first_dir / 'bags' / name), read_bag(second_dir / 'bags' / name)
        assert trial_metadata(first) == {
            **trial_metadata(second), **({'deployment': deployment} if deployment else {})}
        compared = set(first.topics) - set(WALL_CLOCK_TOPICS)
        assert compared == set(second.topics) - set(WALL_CLOCK_TOPICS)
        assert compared >= {SWEEP_NAMESPACE + t for t in (*TRIAL_TOPICS, '/clock')}
        for topic in sorted(compared):
            assert first_by_stamp(first, topic) == first_by_stamp(second, topic), (name, topic)
        for bag in (first, second):
            assert json.loads(bag.custom_data[RECORDER_METADATA_KEY])['complete'], name
    return names


def test_a_sweep_on_two_workers_gives_the_serial_sweep_bit_for_bit(reference, tmp_path):
    """
    The sweep through the study engine on a local Dask cluster of two worker processes.

    Each trial on a fresh graph on a worker, its bag written there; summary.csv (made from
    the bags) the serial sweep's bytes, every bag the same messages, and the table the same
    rows (in the order they finished: compared by key), every trial once.
    """
    from exosuit_control.trials.study_engine import RUNS, StudyTable

    root, _ = reference
    out = tmp_path / 'workers'
    run = subprocess.run([tool('exosuit-sweep'), *GRID,
                          '--in-process', '--namespace', SWEEP_NAMESPACE, '--workers', '2',
                          '--out', str(out)], env=tool_env(), capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    serial = root / 'sweep'
    names = _same_sweep(serial, out)
    rows, again = StudyTable(serial).rows(), StudyTable(out).rows()
    assert [r['status'] for r in rows] == ['ok'] * TRIALS
    assert len({r['key'] for r in rows}) == TRIALS
    assert [{k: repr(v) for k, v in r.items()} for r in rows] == [  # repr: NaN is NaN
        {k: repr(v) for k, v in r.items()} for r in again]
    assert sorted(r['bag'] for r in rows) == sorted(f'bags/{n}' for n in names)
    runs = [json.loads(line) for line in (out / RUNS).read_text().splitlines()]
    assert len(runs) == TRIALS and all(r['counted'] for r in runs)
    print('two workers:', run.stdout.splitlines()[-2])
