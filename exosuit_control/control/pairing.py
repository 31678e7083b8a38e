# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Who may command the motor: a deployment key, a challenge–response pairing, a pinned writer.

No ROS here: the nodes wire it (``exosuit_control.ros.pairing``).

A node name, a namespace or a QoS is not an identity: any process on the domain can claim them.
What a process cannot claim without the deployment's secret (the *key file*) is a proof over a
fresh nonce. Each command hop (controller → ``/assist_torque_cmd`` → transmission →
``/motor_torque_cmd`` → motor stage) is paired this way:

1. The *verifier* (the reader of the command topic) sees, in the ROS graph, exactly one
   publisher on the topic, with endpoint GID ``g``, that is not paired for the current
   *epoch* (the reader's DDS matched ``total_count``, which grows whenever a publisher appears,
   is replaced or is rediscovered). It sends a challenge: a fresh 16-byte nonce and ``g``.
2. The *prover* (the writer's process) answers only a challenge for one of its own writers:
   ``HMAC-SHA256(key, "exosuit-pair-v1" · topic · nonce · g)``.
3. The verifier checks the proof against its outstanding nonces (one use each, expiring) and
   pins ``g`` for that epoch. A command is then followed only while the reader is matched with
   exactly one publisher and its matched total is still the pinned epoch: two integer
   comparisons per message. Any change of the publisher (a restart, a rival, a rediscovery
   after a stall) starts a new epoch, which needs a new proof: a keyed peer is re-paired within a
   round trip, a process without the key never is.

Binding the GID into the proof is what stops a relay: a proof names the writer it vouches for,
so a keyless process that copies a proof off the wire cannot have its own writer pinned.

The key file: 32 random bytes, hex, created with mode 0600 on first use (``load_key``); a file
that the group or others may read, or that cannot be read, is refused with one line saying why.
Its path: the node parameter ``auth.key_file``; if empty, ``$EXOSUIT_KEY_FILE``; if unset,
``$ROS_HOME/exosuit_control/deployment.key`` (``ROS_HOME`` defaults to ``~/.ros``).
See docs/safety.md for what this does not stop.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
import hashlib
import hmac
import math
import os
from pathlib import Path
import secrets
import stat

KEY_ENV = 'EXOSUIT_KEY_FILE'
"""Environment variable naming the key file when the parameter ``auth.key_file`` is empty."""
KEY_NAME = Path('exosuit_control', 'deployment.key')
"""The key file's place under ``ROS_HOME`` by default."""
KEY_BYTES = 32
"""Random bytes in a new key (256 bits, HMAC-SHA256's block of security)."""
MIN_KEY_BYTES = 16
"""Shortest key material accepted from a file someone wrote by hand."""
NONCE_BYTES = 16
GID_BYTES = 16
"""An rmw GID as Fast DDS fills it (the writer's GUID: 12-byte participant prefix, entity id)."""
PREFIX_BYTES = 12
"""The participant part of a GID: every writer of one process's participant shares it."""
MAC_BYTES = 32
_DOMAIN = b'exosuit-pair-v1'


class KeyFileError(ValueError):
    """The key file cannot be used: the message says why, in one line."""


def key_path(parameter: str = '', env: Mapping[str, str] | None = None) -> Path:
    """Return the key file's path: ``parameter``, else ``$EXOSUIT_KEY_FILE``, else the default."""
    env = os.environ if env is None else env
    if parameter:
        return Path(parameter).expanduser()
    if env.get(KEY_ENV):
        return Path(env[KEY_ENV]).expanduser()
    home = env.get('ROS_HOME') or str(Path('~', '.ros').expanduser())
    return Path(home).expanduser() / KEY_NAME


def create_key(path: Path) -> bool:
    """
    Create a new key at ``path`` (mode 0600) unless a file is there; return whether it did.

    Written to a private temporary file, then linked into place: never a partial key, and of
    two processes starting at once one key wins and both read it.
    """
    path = Path(path)
    created_dir = not path.parent.exists()
    path.parent.mkdir(parents=True, exist_ok=True)
    if created_dir:
        os.chmod(path.parent, 0o700)
    tmp = path.with_name(f'.{path.name}.{secrets.token_hex(8)}')
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.write(fd, secrets.token_hex(KEY_BYTES).encode() + b'\n')
        os.fsync(fd)
    finally:
        os.close(fd)
    try:
        os.link(tmp, path)
        return True
    except FileExistsError:
        return False
    finally:
        os.unlink(tmp)


def load_key(path: Path, create: bool = True) -> bytes:
    """
    Return the key in ``path``, creating it first (``create``) if there is none.

    Raises ``KeyFileError`` for a file the group or others may read or write, one that is not a
    regular file, cannot be read or holds less than ``MIN_KEY_BYTES`` bytes.
    """
    path = Path(path)
    if create and not path.exists():
        try:
            create_key(path)
        except OSError as exc:
            raise KeyFileError(f'cannot create the key file {path}: {exc.strerror}') from exc
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, 'O_NOFOLLOW', 0))
    except OSError as exc:
        raise KeyFileError(f'cannot read the key file {path}: {exc.strerror}') from exc
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise KeyFileError(f'the key file {path} is not a regular file')
        mode = stat.S_IMODE(info.st_mode)
        if mode & 0o077:
            raise KeyFileError(f'the key file {path} is open to group or others (mode '
                               f'{mode:04o}): chmod 600 {path}')
        data = os.read(fd, 4096).strip()
    except OSError as exc:
        raise KeyFileError(f'cannot read the key file {path}: {exc.strerror}') from exc
    finally:
        os.close(fd)
    if len(data) < MIN_KEY_BYTES:
        raise KeyFileError(f'the key file {path} holds {len(data)} bytes; at least '
                           f'{MIN_KEY_BYTES} are needed (delete it to have a new one made)')
    return data


def mac(key: bytes, topic: str, nonce: bytes, gid: bytes) -> bytes:
    """Return the proof that the holder of ``key`` owns writer ``gid`` on ``topic``."""
    message = b'\0'.join((_DOMAIN, topic.encode(), nonce, gid))
    return hmac.new(key, message, hashlib.sha256).digest()


@dataclass(frozen=True)
class Challenge:
    """A verifier's question: prove you own writer ``gid`` (with this fresh ``nonce``)."""

    nonce: bytes
    gid: bytes

    def encode(self) -> str:
        return f'{self.nonce.hex()} {self.gid.hex()}'


@dataclass(frozen=True)
class Proof:
    """A prover's answer to a challenge: ``mac`` over the challenge's nonce and GID."""

    nonce: bytes
    gid: bytes
    mac: bytes

    def encode(self) -> str:
        return f'{self.nonce.hex()} {self.gid.hex()} {self.mac.hex()}'


def _fields(text: str, sizes: tuple[int, ...]) -> list[bytes] | None:
    """Split ``text`` into hex fields of ``sizes`` bytes; None if it is anything else."""
    if len(text) != sum(2 * n for n in sizes) + len(sizes) - 1:  # bounded before any parsing
        return None
    parts = text.split(' ')
    if len(parts) != len(sizes):
        return None
    try:
        values = [bytes.fromhex(p) for p in parts]
    except ValueError:
        return None
    if any(len(v) != n for v, n in zip(values, sizes)):
        return None
    return values


def parse_challenge(text: str) -> Challenge | None:
    fields = _fields(text, (NONCE_BYTES, GID_BYTES))
    return None if fields is None else Challenge(*fields)


def parse_proof(text: str) -> Proof | None:
    fields = _fields(text, (NONCE_BYTES, GID_BYTES, MAC_BYTES))
    return None if fields is None else Proof(*fields)


@dataclass(frozen=True)
class PairingSettings:
    retry: float = 0.05
    """s between two challenges to the same writer while it has not answered."""
    lifetime: float = 2.0
    """s a challenge's nonce stays answerable."""
    outstanding: int = 16
    """Nonces kept at most (the oldest forgotten first): bounded memory whatever happens."""
    ghost_after: float = 0.5
    """s a writer that proved the key before may leave a challenge unanswered before it counts
    as a ghost (a killed process whose writer DDS keeps until its lease runs out)."""
    remembered: int = 8
    """Writers that proved the key, remembered at most (ghost candidates)."""
    most_writers: int = 4
    """More publishers than this on the topic: nobody is asked, nothing is followed."""


class Verifier:
    """
    The reader's side of a command hop's pairing (see module); time passed in, no ROS.

    ``on_graph`` is told what the graph shows (the publishers' GIDs, the matched total) and
    returns the challenges due; ``on_proof`` judges an answer; ``trusted`` is the per-message
    check.

    **Ghosts.** A process killed without goodbye (SIGKILL) leaves its writer in the graph until
    its DDS lease runs out (5 s with the suit's profile): two publishers, which a reader must
    refuse (it cannot tell whose message it got). A restarted keyed peer would wait the lease
    out. Instead, while several writers are there, every one is asked every ``retry``: a writer
    that proved the key (now or before) and leaves a challenge unanswered for ``ghost_after`` is
    a ghost and does not count, for as long as it keeps not answering (if it answers, it lives,
    and two live writers are refused). The one live writer must keep answering meanwhile. A
    writer that never proved the key is never a ghost: it counts as a rival however silent.
    """

    def __init__(self, key: bytes, topic: str, settings: PairingSettings | None = None,
                 token: Callable[[int], bytes] = secrets.token_bytes) -> None:
        self._key, self.topic, self._token = key, topic, token
        self.settings = settings or PairingSettings()
        self.pinned: bytes | None = None
        """The live writer proved to hold the key in the epoch ``epoch``."""
        self.epoch: int | None = None
        self.ghosts: frozenset[bytes] = frozenset()
        """Writers of this epoch that proved the key before and no longer answer."""
        self._allowed = 1
        """Publishers the paired epoch may show: the pinned writer and its ghosts."""
        self._nonces: OrderedDict[bytes, tuple[bytes, int, float]] = OrderedDict()
        """Outstanding nonce → (the GID challenged, the epoch then, when it expires)."""
        self._keyed: OrderedDict[bytes, None] = OrderedDict()
        """Writers that ever proved the key (the newest ``remembered``)."""
        self._round: int | None = None
        """The epoch the bookkeeping below is for."""
        self._proved: set[bytes] = set()
        """Writers that proved the key in this epoch."""
        self._pending: dict[bytes, float] = {}
        """Writer → when its oldest unanswered challenge of this epoch went out."""
        self._asked: dict[bytes, float] = {}
        """Writer → its newest challenge in this epoch."""
        self.counts = {'challenges': 0, 'pairings': 0, 'bad_proofs': 0, 'unknown_nonces': 0,
                       'expired_proofs': 0}

    def trusted(self, publishers: int, matches: int) -> bool:
        """Whether a command arriving now comes from the paired writer (per message: cheap)."""
        return 0 < publishers <= self._allowed and matches == self.epoch

    def effective(self, publishers: int) -> int:
        """Return the publishers that count as such now (``publishers`` less the ghosts)."""
        return max(publishers - len(self.ghosts), min(publishers, 1))

    def on_graph(self, gids: Sequence[bytes], matches: int, now: float) -> list[Challenge]:
        """
        Take the publishers' GIDs the graph shows now and the reader's matched total ``matches``.

        Decide the pairing for this epoch (see the class) and return the challenges to send, at
        most every ``retry`` to a writer: to each one that has not proved the key in this epoch,
        and, while several writers are there, to every one (which of them still lives).
        """
        # One writer, one GID: the graph may list an endpoint twice for a moment (a participant
        # rediscovered after its lease ran out, once under its name and once without), and
        # counted twice it could never be the one live writer.
        gids = list(dict.fromkeys(bytes(g) for g in gids))
        if matches != self._round:
            self._round, self._proved, self._pending, self._asked = matches, set(), {}, {}
        self._decide(gids, matches, now)
        if not gids or len(gids) > self.settings.most_writers:
            return []
        due = []
        for gid in gids:
            if len(gids) == 1 and gid in self._proved:
                continue
            if now - self._asked.get(gid, -math.inf) < self.settings.retry:
                continue
            self._asked[gid] = now
            self._pending.setdefault(gid, now)
            nonce = self._token(NONCE_BYTES)
            self._nonces[nonce] = (gid, matches, now + self.settings.lifetime)
            while len(self._nonces) > self.settings.outstanding:
                self._nonces.popitem(last=False)
            self.counts['challenges'] += 1
            due.append(Challenge(nonce, gid))
        return due

    def _overdue(self, gid: bytes, now: float) -> bool:
        since = self._pending.get(gid)
        return since is not None and now - since >= self.settings.ghost_after

    def _decide(self, gids: list[bytes], matches: int, now: float) -> None:
        """Pin the one live keyed writer of this epoch if every other one is a ghost."""
        live = [g for g in gids if g in self._proved and not self._overdue(g, now)]
        ghosts = frozenset(g for g in gids if g in self._keyed and self._overdue(g, now))
        if (len(live) == 1 and len(gids) <= self.settings.most_writers
                and len(live) + len(ghosts) == len(gids)):
            self.pinned, self.epoch, self.ghosts = live[0], matches, ghosts
            self._allowed = len(gids)
        elif not (len(gids) <= 1 and self.epoch == matches
                  and set(gids) <= {self.pinned}):
            self.pinned, self.epoch, self.ghosts, self._allowed = None, None, frozenset(), 1

    def on_proof(self, proof: Proof, now: float) -> str | None:
        """
        Judge an answer; note its writer as live if it holds. Return why it was refused.

        None: the proof holds; the writer is paired by the next ``on_graph`` once it is the one
        live keyed writer. A nonce serves once: a replayed proof finds it gone. A wrong MAC
        leaves the nonce open (a forger must not use up the real prover's question).
        """
        entry = self._nonces.get(proof.nonce)
        if entry is None:
            self.counts['unknown_nonces'] += 1
            return 'unknown or used nonce'
        gid, epoch, expires = entry
        if now > expires:
            del self._nonces[proof.nonce]
            self.counts['expired_proofs'] += 1
            return 'expired challenge'
        if proof.gid != gid or not hmac.compare_digest(
                proof.mac, mac(self._key, self.topic, proof.nonce, gid)):
            self.counts['bad_proofs'] += 1
            return 'wrong proof'
        del self._nonces[proof.nonce]
        self._keyed[gid] = None
        self._keyed.move_to_end(gid)
        while len(self._keyed) > self.settings.remembered:
            self._keyed.popitem(last=False)
        if epoch == self._round:
            self._proved.add(gid)
            self._pending.pop(gid, None)
            if gid in self.ghosts:  # it answered: alive, so two live writers
                self.pinned, self.epoch, self.ghosts, self._allowed = None, None, frozenset(), 1
            self.counts['pairings'] += 1
        return None


class Prover:
    """
    The writer's side: answers challenges for its own writers (``own``), at most ``rate`` a second.

    A challenge for a writer that is not this process's costs a set lookup; the rate limit (a
    token bucket, ``burst`` deep) bounds what a flood of challenges naming ours costs.
    """

    def __init__(self, key: bytes, topic: str, rate: float = 200.0, burst: int = 20) -> None:
        self._key, self.topic = key, topic
        self.own: frozenset[bytes] = frozenset()
        """The GIDs of this process's writers on ``topic`` (the node finds them in the graph)."""
        self.rate, self.burst = rate, burst
        self._tokens = float(burst)
        self._at: float | None = None
        self.counts = {'proofs': 0, 'not_ours': 0, 'rate_limited': 0}

    def answer(self, challenge: Challenge, now: float) -> Proof | None:
        """Return the proof for ``challenge`` if it names one of ours and the rate allows."""
        if challenge.gid not in self.own:
            self.counts['not_ours'] += 1
            return None
        if self._at is not None:
            self._tokens = min(float(self.burst),
                               self._tokens + max(now - self._at, 0.0) * self.rate)
        self._at = now
        if self._tokens < 1.0:
            self.counts['rate_limited'] += 1
            return None
        self._tokens -= 1.0
        self.counts['proofs'] += 1
        return Proof(challenge.nonce, challenge.gid,
                     mac(self._key, self.topic, challenge.nonce, challenge.gid))
