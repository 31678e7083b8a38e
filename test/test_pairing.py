# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The command hops' pairing without ROS (``control.pairing``), with explicit time.

The key file, the verifier's nonce bookkeeping and pin decisions, the prover's answers.

The nodes' wiring is checked in ``test_attacks.py`` (impostors, restarts, stalls).
"""

from __future__ import annotations

import hashlib
import hmac
import os
from pathlib import Path
import random
import stat

from exosuit_control.control.pairing import (
    Challenge,
    create_key,
    key_path,
    KeyFileError,
    load_key,
    PairingSettings,
    parse_challenge,
    parse_proof,
    Proof,
    Prover,
    Verifier,
)
import pytest

KEY = b'0123456789abcdef0123456789abcdef'
TOPIC = '/motor_torque_cmd'
GID = bytes(range(16))
OTHER = bytes(range(16, 32))


def counter_nonces():
    """Nonces 0, 1, 2 … (16 bytes each): a verifier whose questions a test can name."""
    state = iter(range(1 << 30))
    return lambda n: next(state).to_bytes(n, 'big')


def expected_mac(key, topic, nonce, gid):
    """HMAC-SHA256 over the documented message, written out independently of the module."""
    message = b'exosuit-pair-v1' + b'\0' + topic.encode() + b'\0' + nonce + b'\0' + gid
    return hmac.new(key, message, hashlib.sha256).digest()


def prover_for(key=KEY, own=(GID,), **kwargs):
    prover = Prover(key, TOPIC, **kwargs)
    prover.own = frozenset(own)
    return prover


# -- the key file ---------------------------------------------------------------------------------
def test_a_new_key_is_made_0600_and_then_read_back_the_same(tmp_path):
    path = tmp_path / 'ros' / 'exosuit_control' / 'deployment.key'
    key = load_key(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700
    assert len(bytes.fromhex(key.decode())) == 32
    assert load_key(path) == key
    assert not create_key(path)  # a second maker keeps the first key
    assert load_key(path) == key
    assert [p.name for p in path.parent.iterdir()] == ['deployment.key']  # no temporary left


def test_two_keys_made_apart_differ(tmp_path):
    assert load_key(tmp_path / 'a') != load_key(tmp_path / 'b')


@pytest.mark.parametrize('mode', [0o640, 0o604, 0o620, 0o644])
def test_a_key_open_to_group_or_others_is_refused_with_the_fix(tmp_path, mode):
    path = tmp_path / 'deployment.key'
    load_key(path)
    os.chmod(path, mode)
    with pytest.raises(KeyFileError) as info:
        load_key(path)
    message = str(info.value)
    assert '\n' not in message
    assert f'mode {mode:04o}' in message and f'chmod 600 {path}' in message


def test_a_key_that_cannot_be_read_is_refused(tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    with pytest.raises(KeyFileError, match='cannot read the key file'):
        load_key(blocker / 'deployment.key', create=False)
    link = tmp_path / 'link.key'
    link.symlink_to(tmp_path / 'nowhere')
    with pytest.raises(KeyFileError, match='cannot read the key file'):
        load_key(link, create=False)  # never followed: a link could point anywhere
    with pytest.raises(KeyFileError, match='not a regular file'):
        load_key(tmp_path, create=False)


def test_a_key_too_short_is_refused(tmp_path):
    path = tmp_path / 'deployment.key'
    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o600)
    os.write(fd, b'short\n')
    os.close(fd)
    with pytest.raises(KeyFileError, match='holds 5 bytes; at least 16'):
        load_key(path)


def test_the_key_path_comes_from_the_parameter_then_the_environment_then_ros_home():
    env = {'EXOSUIT_KEY_FILE': '/env/key', 'ROS_HOME': '/rh'}
    assert key_path('/param/key', env) == Path('/param/key')
    assert key_path('', env) == Path('/env/key')
    assert key_path('', {'ROS_HOME': '/rh'}) == Path('/rh/exosuit_control/deployment.key')
    assert key_path('', {}) == Path('~/.ros/exosuit_control/deployment.key').expanduser()


# -- the text formats ---------------------------------------------------------------------------
def test_challenges_and_proofs_round_trip_and_anything_else_is_refused():
    challenge = Challenge(bytes(16), GID)
    assert parse_challenge(challenge.encode()) == challenge
    proof = Proof(bytes(16), GID, bytes(32))
    assert parse_proof(proof.encode()) == proof
    for text in ('', 'x' * 65, challenge.encode() + ' ', challenge.encode().upper()[:-1] + 'g',
                 challenge.encode().replace(' ', '  ')[:65], 'a' * 10_000_000):
        assert parse_challenge(text) is None
    assert parse_proof(challenge.encode()) is None
    assert parse_challenge(proof.encode()) is None


# -- the verifier and the prover ----------------------------------------------------------------
def ask(verifier, gids, matches, now):
    """Return the one challenge the verifier sends now."""
    (challenge,) = verifier.on_graph(gids, matches, now)
    return challenge


def answer_all(verifier, prover, gids, matches, now):
    """One round: the verifier asks, the prover answers what is its own, the verifier decides."""
    for challenge in verifier.on_graph(gids, matches, now):
        proof = prover.answer(challenge, now)
        if proof is not None:
            assert verifier.on_proof(proof, now) is None
    verifier.on_graph(gids, matches, now)


def test_a_keyed_prover_is_paired_for_the_epoch_it_was_asked_in():
    verifier = Verifier(KEY, TOPIC, token=counter_nonces())
    assert not verifier.trusted(1, 3)
    challenge = ask(verifier, [GID], 3, now=10.0)
    assert challenge == Challenge(bytes(16), GID)
    proof = prover_for().answer(challenge, now=10.0)
    assert proof.mac == expected_mac(KEY, TOPIC, challenge.nonce, GID)
    assert verifier.on_proof(proof, now=10.001) is None
    assert verifier.on_graph([GID], 3, now=10.001) == []  # proved: nothing to ask
    assert verifier.pinned == GID and verifier.epoch == 3
    assert verifier.trusted(1, 3)
    assert not verifier.trusted(2, 3)  # a rival beside it
    assert not verifier.trusted(0, 3)
    assert not verifier.trusted(1, 4)  # a publisher changed, or was rediscovered: ask again
    assert verifier.effective(2) == 2


def test_a_new_epoch_needs_a_new_proof_even_from_the_same_writer():
    verifier = Verifier(KEY, TOPIC, token=counter_nonces())
    prover = prover_for()
    answer_all(verifier, prover, [GID], 1, 0.0)
    assert verifier.trusted(1, 1)
    again = ask(verifier, [GID], 2, now=5.0)  # a stall past the lease: rediscovered
    assert not verifier.trusted(1, 2)
    assert verifier.on_proof(prover.answer(again, 5.0), 5.0) is None
    verifier.on_graph([GID], 2, 5.0)
    assert verifier.trusted(1, 2) and verifier.counts['pairings'] == 2


def test_a_writer_the_graph_lists_twice_is_one_writer_and_is_paired():
    # Rediscovered after a stall past its lease, a participant's endpoint can be listed twice
    # for a while (under its node's name and without it): it is still the one writer.
    verifier = Verifier(KEY, TOPIC, token=counter_nonces())
    prover = prover_for()
    challenges = verifier.on_graph([GID, GID], 2, now=5.0)
    assert challenges == [Challenge(bytes(16), GID)]  # asked once, not once per listing
    assert verifier.on_proof(prover.answer(challenges[0], 5.0), 5.0) is None
    verifier.on_graph([GID, GID], 2, 5.001)
    assert verifier.pinned == GID and verifier.trusted(1, 2)


def test_a_restarted_prover_with_a_new_writer_is_paired_and_the_old_pin_dropped():
    verifier = Verifier(KEY, TOPIC, token=counter_nonces())
    answer_all(verifier, prover_for(), [GID], 1, 0.0)
    answer_all(verifier, prover_for(own=(OTHER,)), [OTHER], 2, 1.0)
    assert verifier.pinned == OTHER and verifier.trusted(1, 2)


def rounds(verifier, provers, gids, matches, start, end, step=0.05):
    """Run rounds from ``start`` to ``end``: the verifier asks, each prover answers its own."""
    for k in range(round((end - start) / step) + 1):
        now = start + k * step
        for challenge in verifier.on_graph(gids, matches, now):
            for prover in provers:
                proof = prover.answer(challenge, now)
                if proof is not None:
                    assert verifier.on_proof(proof, now) is None
        verifier.on_graph(gids, matches, now)


def test_the_ghost_of_a_killed_keyed_writer_stops_counting_once_it_leaves_a_question_open():
    """SIGKILL and restart: the dead writer stays in the graph until its lease runs out."""
    settings = PairingSettings(ghost_after=0.25, retry=0.045)
    verifier = Verifier(KEY, TOPIC, settings, token=counter_nonces())
    answer_all(verifier, prover_for(), [GID], 1, 0.0)
    restarted = prover_for(own=(OTHER,))
    rounds(verifier, [restarted], [GID, OTHER], 2, 10.0, 10.2)  # the dead one cannot answer
    assert not verifier.trusted(2, 2)  # not yet: it may only be slow
    rounds(verifier, [restarted], [GID, OTHER], 2, 10.25, 10.25)
    assert verifier.pinned == OTHER and verifier.ghosts == {GID}
    assert verifier.trusted(2, 2) and verifier.trusted(1, 2) and verifier.effective(2) == 1
    assert not verifier.trusted(3, 2)  # anyone else is a rival
    rounds(verifier, [restarted], [GID, OTHER], 2, 10.3, 12.0)  # the new one keeps answering
    assert verifier.trusted(2, 2)
    rounds(verifier, [restarted], [OTHER], 2, 15.0, 15.0)  # the lease ran out
    assert verifier.ghosts == frozenset() and verifier.trusted(1, 2)


def test_a_standby_keyed_writer_takes_over_once_the_live_one_stops_answering():
    """Two live keyed writers are refused; once one is killed, its silence makes it a ghost."""
    settings = PairingSettings(ghost_after=0.25, retry=0.045)
    verifier = Verifier(KEY, TOPIC, settings, token=counter_nonces())
    old, new = prover_for(), prover_for(own=(OTHER,))
    answer_all(verifier, old, [GID], 1, 0.0)
    rounds(verifier, [old, new], [GID, OTHER], 2, 1.0, 3.0)
    assert not verifier.trusted(2, 2) and verifier.pinned is None  # two live: rivals
    # The old one killed just after 3.0: asked at 3.05, silent for ghost_after from then.
    rounds(verifier, [new], [GID, OTHER], 2, 3.05, 3.25)
    assert not verifier.trusted(2, 2)
    rounds(verifier, [new], [GID, OTHER], 2, 3.3, 3.3)
    assert verifier.pinned == OTHER and verifier.trusted(2, 2)


def test_a_ghost_that_answers_is_alive_and_two_live_writers_are_refused():
    settings = PairingSettings(ghost_after=0.25, retry=0.045)
    verifier = Verifier(KEY, TOPIC, settings, token=counter_nonces())
    old, new = prover_for(), prover_for(own=(OTHER,))
    answer_all(verifier, old, [GID], 1, 0.0)
    rounds(verifier, [new], [GID, OTHER], 2, 1.0, 1.5)
    assert verifier.trusted(2, 2) and verifier.ghosts == {GID}
    rounds(verifier, [new, old], [GID, OTHER], 2, 1.55, 1.55)  # stalled, not dead: it answers
    assert not verifier.trusted(2, 2) and verifier.pinned is None
    rounds(verifier, [new, old], [GID, OTHER], 2, 1.6, 2.0)
    assert not verifier.trusted(2, 2) and verifier.pinned is None


def test_the_live_writer_that_stops_answering_beside_a_ghost_is_not_followed():
    settings = PairingSettings(ghost_after=0.25, retry=0.045)
    verifier = Verifier(KEY, TOPIC, settings, token=counter_nonces())
    old, new = prover_for(), prover_for(own=(OTHER,))
    answer_all(verifier, old, [GID], 1, 0.0)
    rounds(verifier, [new], [GID, OTHER], 2, 1.0, 1.5)
    assert verifier.trusted(2, 2)
    rounds(verifier, [], [GID, OTHER], 2, 1.55, 1.85)  # both silent: nobody lives
    assert not verifier.trusted(2, 2) and not verifier.trusted(1, 2)


def test_a_silent_writer_that_never_proved_the_key_is_never_a_ghost():
    """A keyless process that never answers still counts: it could publish at any moment."""
    verifier = Verifier(KEY, TOPIC, PairingSettings(ghost_after=0.25), token=counter_nonces())
    keyed = prover_for()
    answer_all(verifier, keyed, [GID], 1, 0.0)
    for k in range(100):
        answer_all(verifier, keyed, [GID, OTHER], 2, 1.0 + k * 0.1)
        assert not verifier.trusted(2, 2) and not verifier.trusted(1, 2)
    assert OTHER not in verifier.ghosts and verifier.effective(2) == 2


def test_a_wrong_key_never_pairs_and_leaves_the_question_open():
    verifier = Verifier(KEY, TOPIC, token=counter_nonces())
    challenge = ask(verifier, [GID], 1, now=0.0)
    forged = prover_for(key=b'another key, 32 bytes long......').answer(challenge, 0.0)
    assert verifier.on_proof(forged, 0.0) == 'wrong proof'
    verifier.on_graph([GID], 1, 0.0)
    assert not verifier.trusted(1, 1) and verifier.pinned is None
    # The forger did not use up the real prover's question.
    assert verifier.on_proof(prover_for().answer(challenge, 0.0), 0.01) is None
    verifier.on_graph([GID], 1, 0.01)
    assert verifier.trusted(1, 1)


def test_a_proof_is_good_once_a_replay_is_refused():
    verifier = Verifier(KEY, TOPIC, token=counter_nonces())
    challenge = ask(verifier, [GID], 1, now=0.0)
    proof = prover_for().answer(challenge, 0.0)
    assert verifier.on_proof(proof, 0.0) is None
    verifier.on_graph([OTHER], 2, now=1.0)  # the keyed writer went; a keyless one is there
    assert verifier.on_proof(proof, 1.0) == 'unknown or used nonce'
    verifier.on_graph([OTHER], 2, now=1.0)
    assert not verifier.trusted(1, 2)


def test_a_proof_for_another_writer_than_the_one_asked_about_is_refused():
    """A relay: the prover's proof names its own writer, never the impostor's asked about."""
    verifier = Verifier(KEY, TOPIC, token=counter_nonces())
    challenge = ask(verifier, [OTHER], 1, now=0.0)  # the impostor's writer
    assert prover_for().answer(challenge, 0.0) is None  # not the prover's: no answer at all
    relayed = prover_for().answer(Challenge(challenge.nonce, GID), 0.0)  # asked for its own
    assert verifier.on_proof(relayed, 0.0) == 'wrong proof'
    verifier.on_graph([OTHER], 1, 0.0)
    assert verifier.pinned is None


def test_a_proof_from_an_earlier_epoch_pairs_nobody_now():
    verifier = Verifier(KEY, TOPIC, token=counter_nonces())
    challenge = ask(verifier, [GID], 1, now=0.0)
    verifier.on_graph([GID], 2, now=0.01)  # a publisher came and went meanwhile
    assert verifier.on_proof(prover_for().answer(challenge, 0.0), 0.02) is None
    verifier.on_graph([GID], 2, now=0.02)
    assert not verifier.trusted(1, 2) and not verifier.trusted(1, 1)


def test_an_expired_challenge_pairs_nobody():
    verifier = Verifier(KEY, TOPIC, PairingSettings(lifetime=1.0), token=counter_nonces())
    challenge = ask(verifier, [GID], 1, now=0.0)
    assert verifier.on_proof(prover_for().answer(challenge, 0.0), 1.5) == 'expired challenge'
    verifier.on_graph([GID], 1, now=1.5)
    assert not verifier.trusted(1, 1)


def test_challenges_are_repeated_at_the_retry_period_and_bounded_in_number():
    settings = PairingSettings(retry=0.045, lifetime=10.0, outstanding=4)
    verifier = Verifier(KEY, TOPIC, settings, token=counter_nonces())
    asked = [verifier.on_graph([GID], 1, now=k / 100) for k in range(100)]
    assert [k for k, c in enumerate(asked) if c] == list(range(0, 100, 5))
    old = next(c for c in asked if c)[0]
    assert verifier.on_proof(prover_for().answer(old, 1.0), 1.0) == 'unknown or used nonce'
    newest = [c for c in asked if c][-1][0]
    assert verifier.on_proof(prover_for().answer(newest, 1.0), 1.0) is None


def test_nobody_is_asked_while_too_many_or_no_publishers_are_there():
    verifier = Verifier(KEY, TOPIC, PairingSettings(most_writers=4), token=counter_nonces())
    assert verifier.on_graph([], 0, 0.0) == []
    assert verifier.on_graph([bytes([k]) * 16 for k in range(5)], 5, 0.0) == []
    assert verifier.counts['challenges'] == 0
    assert len(verifier.on_graph([GID, OTHER], 6, 0.0)) == 2


def test_the_prover_answers_at_most_its_rate_and_ignores_other_writers():
    prover = prover_for(rate=100.0, burst=5)
    theirs = [prover.answer(Challenge(bytes(16), OTHER), 0.0) for _ in range(1000)]
    assert theirs == [None] * 1000 and prover.counts['not_ours'] == 1000
    burst = [prover.answer(Challenge(k.to_bytes(16, 'big'), GID), 0.0) for k in range(20)]
    assert sum(p is not None for p in burst) == 5
    assert prover.answer(Challenge(bytes(16), GID), 0.005) is None  # half a token back
    assert prover.answer(Challenge(bytes(16), GID), 0.011) is not None


def test_random_keyless_proofs_never_pair():
    rng = random.Random(17)
    verifier = Verifier(KEY, TOPIC, PairingSettings(retry=0.0), token=counter_nonces())
    challenges = [c for k in range(8) for c in verifier.on_graph([GID], 1, now=k * 0.1)]
    for k in range(20_000):
        nonce = rng.choice(challenges).nonce if k % 2 else rng.randbytes(16)
        assert verifier.on_proof(Proof(nonce, GID, rng.randbytes(32)), 0.5) is not None
    verifier.on_graph([GID], 1, now=0.8)
    assert verifier.pinned is None and not verifier.trusted(1, 1)
