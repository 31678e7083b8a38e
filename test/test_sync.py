# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""StampJoin: one joined sample per publication, whatever the arrival order."""

from exosuit_control.control.sync import StampJoin


def test_completes_when_all_streams_share_a_stamp():
    join = StampJoin(('a', 'b'))
    assert join.put('a', 1, 'a1') is None
    assert join.put('b', 1, 'b1') == ('a1', 'b1')


def test_per_stream_batches_are_joined_sample_by_sample():
    join = StampJoin(('joint', 'human'))
    assert [join.put('joint', k, f'j{k}') for k in (1, 2, 3)] == [None] * 3
    assert [join.put('human', k, f'h{k}') for k in (1, 2, 3)] == [
        ('j1', 'h1'), ('j2', 'h2'), ('j3', 'h3')]
    assert join.dropped == 0


def test_a_lost_message_costs_one_sample_and_is_counted():
    join = StampJoin(('a', 'b'))
    join.put('a', 1, 'a1')  # b of stamp 1 never comes
    join.put('a', 2, 'a2')
    assert join.put('b', 2, 'b2') == ('a2', 'b2')
    assert join.dropped == 1


def test_a_sample_published_again_completes_again():
    join = StampJoin(('joint', 'accel', 'human'))
    for _ in range(2):
        assert [join.put(n, 5, n) for n in ('human', 'accel', 'joint')] == [
            None, None, ('joint', 'accel', 'human')]


def test_the_buffer_is_bounded():
    join = StampJoin(('a', 'b'), max_pending=3)
    for k in range(10):
        join.put('a', k, k)
    assert join.dropped == 7
    assert join.put('b', 9, 'x') == (9, 'x')
