# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A bag written by a child process (``data.bag_process``) is the bag ``BagWriter`` writes.

And what a dead parent or a dead child leaves: an unfinished, readable bag, and an error that
says what happened, never a hang.
"""

from __future__ import annotations

import os
from pathlib import Path
import select
import signal
import subprocess
import sys
import textwrap

from exosuit_control.data.bag_process import BagProcess, BagProcessError, BATCH
from exosuit_control.data.bags import read_bag, read_metadata
from exosuit_control.data.storages import STORAGES
import pytest
from test_bags import MS_NS, TOPIC, wrench, write_sample_bag

COUNT = 3 * BATCH + 7
"""Messages a bag gets: several batches and a part of one."""


def _write_through(bags: BagProcess, path: Path, storage: str, count: int = COUNT) -> None:
    bag = bags.new_bag(path, storage, {'exosuit.note': 'test'})
    bag.add_topic(TOPIC)
    for k in range(count):
        bag.write(TOPIC.name, k * MS_NS, wrench(k * MS_NS, 0.5 * k))
        if k == BATCH // 2:
            bag.flush()
    assert bag.counts == {TOPIC.name: count}
    bag.close({'exosuit.closing': 'yes'})


@pytest.mark.parametrize('storage', STORAGES)
def test_the_child_writes_the_bag_bag_writer_writes(tmp_path, storage):
    write_sample_bag(tmp_path / 'here', storage, COUNT)
    with BagProcess() as bags:
        _write_through(bags, tmp_path / 'child', storage)
        _write_through(bags, tmp_path / 'next', storage, 3)  # one after the other, apart
    here, child = read_bag(tmp_path / 'here'), read_bag(tmp_path / 'child')
    assert child.complete and child.storage == storage
    assert child.topics == here.topics and child.custom_data == here.custom_data
    assert [(m.topic, m.timestamp, m.data) for m in child.messages] == [
        (m.topic, m.timestamp, m.data) for m in here.messages]
    assert read_metadata(tmp_path / 'child')['counts'] == {TOPIC.name: COUNT}
    assert read_bag(tmp_path / 'next').counts() == {TOPIC.name: 3}


def test_bad_orders_are_refused_before_the_child_sees_them(tmp_path):
    write_sample_bag(tmp_path / 'there', 'mcap', 1)
    with BagProcess() as bags:
        with pytest.raises(FileExistsError, match='never overwritten'):
            bags.new_bag(tmp_path / 'there')
        with pytest.raises(ValueError, match='storage must be one of'):
            bags.new_bag(tmp_path / 'other', 'parquet')
        first = bags.new_bag(tmp_path / 'first')
        with pytest.raises(BagProcessError, match='still open'):
            bags.new_bag(tmp_path / 'second')
        first.close()
        _write_through(bags, tmp_path / 'second', 'mcap', 2)
    assert read_bag(tmp_path / 'second').counts() == {TOPIC.name: 2}


def test_a_failure_in_the_child_is_said_at_close_and_the_next_bag_is_written(tmp_path):
    with BagProcess() as bags:
        bag = bags.new_bag(tmp_path / 'failed')
        bag.add_topic(TOPIC)
        bag.counts['/nobody'] = 0  # a topic the child was never told of
        bag.write('/nobody', 0, b'x')
        bag.write(TOPIC.name, 0, wrench(0, 1.0))
        with pytest.raises(BagProcessError, match='close .*failed.*write failed: KeyError'):
            bag.close()
        _write_through(bags, tmp_path / 'after', 'mcap', 5)
    assert read_bag(tmp_path / 'after').counts() == {TOPIC.name: 5}
    failed = read_bag(tmp_path / 'failed')  # as it was at the failure
    assert not failed.complete and failed.messages == []


def test_a_child_that_died_is_an_error_not_a_hang(tmp_path):
    with BagProcess() as bags:
        bag = bags.new_bag(tmp_path / 'bag')
        bag.add_topic(TOPIC)
        os.kill(bags.pid, signal.SIGKILL)
        with pytest.raises(BagProcessError, match='gone|exited'):
            for k in range(4 * BATCH):  # a batch's order finds the pipe closed
                bag.write(TOPIC.name, k, wrench(k, 0.0))
            bag.close()


def test_a_parent_killed_leaves_every_message_it_sent_in_an_unfinished_bag(tmp_path):
    """SIGKILL of the writing process: the child flushes what it got and exits."""
    path = tmp_path / 'killed'
    script = textwrap.dedent(f"""
        import os, signal, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from exosuit_control.data.bag_process import BagProcess
        from test_bags import MS_NS, TOPIC, wrench
        bags = BagProcess()
        print(bags.pid, flush=True)
        bag = bags.new_bag({str(path)!r})
        bag.add_topic(TOPIC)
        for k in range({COUNT}):
            bag.write(TOPIC.name, k * MS_NS, wrench(k * MS_NS, 0.5 * k))
        bag.flush()  # sent: the last part of a batch too
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    run = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == -signal.SIGKILL, run.stderr
    try:  # woken when the orphaned child exits (init reaps it), not polled
        exited = os.pidfd_open(int(run.stdout.split()[0]))
    except ProcessLookupError:
        pass  # gone already
    else:
        try:
            assert select.select([exited], [], [], 60)[0], 'the bag writer outlived its parent'
        finally:
            os.close(exited)
    bag = read_bag(path)
    assert not bag.complete and not (path / 'metadata.yaml').exists()
    assert [m.data for m in bag.messages] == [wrench(k * MS_NS, 0.5 * k) for k in range(COUNT)]
