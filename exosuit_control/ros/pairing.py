# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The command hops' pairing wired to ROS (the decisions: ``control.pairing``).

For a command topic ``T`` (e.g. ``/motor_torque_cmd``) the verifier publishes challenges on
``T/challenge`` and reads proofs on ``T/proof``, both std_msgs/String (``qos.PAIRING``); the
prover does the opposite. The text formats are ``Challenge.encode`` / ``Proof.encode`` (hex
fields), parsed with bounded lengths before anything else.

Which writers are the prover's own: the GIDs, on ``T``, that share its participant's prefix
(the first 12 bytes of every GID of one DDS participant, i.e. one process's rclpy context). The
prefix is read once from a subscription on a topic with a random name nobody else can know in
advance (rclpy 7.1.x has no accessor for an endpoint's own GID).
"""

from __future__ import annotations

from collections.abc import Callable
import secrets
import time
from typing import Protocol

from exosuit_control.control.pairing import (
    Challenge,
    GID_BYTES,
    key_path,
    KeyFileError,
    load_key,
    parse_challenge,
    parse_proof,
    PREFIX_BYTES,
    Prover,
    Verifier,
)
from exosuit_control.ros import qos
from exosuit_control.ros.params import ParameterError
from rclpy.node import Node
from rclpy.publisher import Publisher
from std_msgs.msg import String


class Subscribed(Protocol):
    """What the pairing asks of the command topic's reader (a subscription or a renewable one)."""

    @property
    def topic_name(self) -> str: ...

    def get_publisher_count(self) -> int: ...


Subscribe = Callable[..., object]
"""How the pairing subscribes to its own topics: ``Node.create_subscription``'s signature (a
node's ``create_input`` makes them renewable after a freeze, ``ros.inputs``)."""


CHALLENGED_WITHIN = 1.0
"""s: a prover challenged this recently is not paired with its reader (``unrecovered``); a
paired reader challenges only when its publisher changes."""


def node_key(node: Node, parameter: str) -> bytes:
    """Return the key named by ``parameter`` (``auth.key_file``); refuse to start without one."""
    path = key_path(parameter)
    try:
        return load_key(path)
    except KeyFileError as exc:
        raise ParameterError(f'{node.get_name()}: {exc}') from exc


def gid_text(gid: bytes) -> str:
    return bytes(gid).hex()


def own_prefix(node: Node) -> bytes:
    """Return the GID prefix of ``node``'s participant (see module)."""
    topic = f'/_exosuit_probe/n{secrets.token_hex(8)}'
    probe = node.create_subscription(String, topic, lambda msg: None, 1)
    try:
        infos = node.get_subscriptions_info_by_topic(topic)
    finally:
        node.destroy_subscription(probe)
    if len(infos) != 1:
        raise RuntimeError(f'cannot find this participant in the graph ({len(infos)} probes)')
    return bytes(infos[0].endpoint_gid)[:PREFIX_BYTES]


class CommandVerifier:
    """
    The reader of command topic ``sub`` follows only a writer paired by the key.

    ``trusted()`` is the per-message check (two integer comparisons); ``check()`` reads the
    graph and sends a challenge when one is due (on a change of match, and from a timer while
    unpaired); ``who`` describes the publisher for a refusal message.
    """

    def __init__(self, node: Node, sub: Subscribed, matches: dict[str, int], match_key: str,
                 key: bytes, on_paired: Callable[[], None] | None = None,
                 subscribe: Subscribe | None = None) -> None:
        self._node, self._sub, self._matches, self._match_key = node, sub, matches, match_key
        self.topic = sub.topic_name
        self.verifier = Verifier(key, self.topic)
        self.who = 'a publisher that has not proved the deployment key'
        self._on_paired = on_paired
        self._pub = node.create_publisher(String, f'{self.topic}/challenge', qos.PAIRING)
        self._msg = String()
        (subscribe or node.create_subscription)(String, f'{self.topic}/proof', self._on_proof,
                                                qos.PAIRING)
        self.refusals: dict[str, int] = {}

    def matches(self) -> tuple[int, int]:
        return self._sub.get_publisher_count(), self._matches.get(self._match_key, 0)

    def trusted(self, publishers: int | None = None, matches: int | None = None) -> bool:
        if publishers is None or matches is None:
            publishers, matches = self.matches()
        return self.verifier.trusted(publishers, matches)

    def effective(self, publishers: int) -> int:
        """Return the publishers that count (the ghosts of killed keyed writers do not)."""
        return self.verifier.effective(publishers)

    def watching(self) -> bool:
        """Whether ``check`` must run from a timer: unpaired, or ghosts to ask again."""
        return bool(self.verifier.ghosts) or not self.trusted()

    def check(self) -> bool:
        """Look at the graph; challenge the writers due; return ``trusted()``."""
        publishers, matches = self.matches()
        verifier = self.verifier
        if verifier.trusted(publishers, matches) and not verifier.ghosts:
            return True
        infos = self._node.get_publishers_info_by_topic(self.topic)
        gids = [bytes(i.endpoint_gid)[:GID_BYTES] for i in infos]
        before = (verifier.pinned, verifier.epoch, verifier.ghosts)
        for challenge in verifier.on_graph(gids, matches, time.monotonic()):
            self._msg.data = challenge.encode()
            self._pub.publish(self._msg)
        unproved = [i for i, gid in zip(infos, gids) if gid != verifier.pinned
                    and gid not in verifier.ghosts]
        if len(unproved) == 1:
            info = unproved[0]
            self.who = (f'a publisher that has not proved the deployment key (node '
                        f'{info.node_namespace.rstrip("/")}/{info.node_name}, GID '
                        f'{gid_text(gids[infos.index(info)])})')
        elif unproved:
            self.who = f'{len(unproved)} publishers that have not proved the deployment key'
        if verifier.pinned is not None and (verifier.pinned, verifier.epoch,
                                            verifier.ghosts) != before:
            ghosts = ''.join(f'; {gid_text(g)} no longer answers (a ghost until its lease '
                             'runs out)' for g in sorted(verifier.ghosts))
            self._node.get_logger().info(
                f'{self.topic}: paired with the writer {gid_text(verifier.pinned)} (it proved '
                f'the deployment key){ghosts}')
            if self._on_paired is not None:
                self._on_paired()
        return verifier.trusted(publishers, matches)

    def unrecovered(self) -> str | None:
        """Why this hop is not back after a freeze (a recovery check): unpaired, else None."""
        if self.trusted():
            return None
        return f'{self.topic} not paired'

    def _on_proof(self, msg: String) -> None:
        proof = parse_proof(msg.data) if isinstance(msg.data, str) else None
        if proof is None:
            self._refused('malformed proof')
            return
        refused = self.verifier.on_proof(proof, time.monotonic())
        if refused is not None:
            self._refused(refused)
            return
        self.check()

    def _refused(self, reason: str) -> None:
        self.refusals[reason] = self.refusals.get(reason, 0) + 1
        self._node.get_logger().warning(f'{self.topic}: pairing proof refused: {reason}',
                                        throttle_duration_sec=1.0)


class CommandProver:
    """
    The writer ``pub`` answers its readers' challenges with the key.

    Only while ``ready()`` (the transmission proves its output only once its own input is
    paired: a motor stage then starts a trial with the whole chain paired).
    """

    def __init__(self, node: Node, pub: Publisher, key: bytes,
                 ready: Callable[[], bool] = lambda: True,
                 subscribe: Subscribe | None = None) -> None:
        self._node, self._pub, self._ready = node, pub, ready
        self.topic = pub.topic_name
        self.prover = Prover(key, self.topic)
        self._prefix = own_prefix(node)
        self._find_own()
        self._proof_pub = node.create_publisher(String, f'{self.topic}/proof', qos.PAIRING)
        self._msg = String()
        self.pending: Challenge | None = None
        """The newest challenge for one of ours that came while not ready."""
        self.last_challenged: float | None = None
        """Steady time of the newest challenge for one of ours (a reader not paired with it)."""
        (subscribe or node.create_subscription)(String, f'{self.topic}/challenge',
                                                self._on_challenge, qos.PAIRING)

    def _find_own(self) -> None:
        self.prover.own = frozenset(
            gid for gid in (bytes(i.endpoint_gid)[:GID_BYTES]
                            for i in self._node.get_publishers_info_by_topic(self.topic))
            if gid[:PREFIX_BYTES] == self._prefix)

    def _on_challenge(self, msg: String) -> None:
        challenge = parse_challenge(msg.data) if isinstance(msg.data, str) else None
        if challenge is None or challenge.gid[:PREFIX_BYTES] != self._prefix:
            return  # not for a writer of this process: nothing to do, nothing to log
        if challenge.gid not in self.prover.own:
            self._find_own()
        if challenge.gid in self.prover.own:
            self.last_challenged = time.monotonic()
        if not self._ready():
            self.pending = challenge if challenge.gid in self.prover.own else None
            return
        self._answer(challenge)

    def unrecovered(self) -> str | None:
        """
        Why this hop is not back after a freeze (a recovery check), else None.

        A reader of ours that still challenges us (within the last ``CHALLENGED_WITHIN``) is
        not paired with us: our proofs do not reach it, or we may not answer yet.
        """
        last = self.last_challenged
        if last is not None and time.monotonic() - last < CHALLENGED_WITHIN:
            return f'{self.topic} still challenged (its reader is not paired with us)'
        return None

    def _answer(self, challenge: Challenge) -> None:
        proof = self.prover.answer(challenge, time.monotonic())
        if proof is not None:
            self._msg.data = proof.encode()
            self._proof_pub.publish(self._msg)

    def became_ready(self) -> None:
        """Answer the challenge that came while not ready (the verifier asks again anyway)."""
        pending, self.pending = self.pending, None
        if pending is not None:
            self._answer(pending)
