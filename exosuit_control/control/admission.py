# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What a node lets in through its parameter services (no ROS, time passed in).

Any process on the domain may call a node's ``~/set_parameters``. Before rclpy does anything
with a request, a node checks it here, each check O(1) per parameter, so that a refusal is
cheap and a flood of requests costs the loop little:

* ``parameter_name_problem``: a name that is not a valid ROS parameter name (empty, a token
  that is not ``[A-Za-z_][A-Za-z0-9_]*``, too long) is refused with the reason; rclpy 7.1 by
  itself declares a parameter named ``''`` on any node.
* ``TIME_SOURCE_PARAMETER``: ``use_sim_time`` is fixed at start-up: a change at run time is
  refused (``TIME_SOURCE_FIXED``). A client that could switch a node to ``/clock`` could let
  whoever publishes ``/clock`` decide the node's time, and so which stamps are fresh. At
  start-up, ``time_source_problem``: ``use_sim_time:=false`` does not make a lockstep node
  real-time, so it is refused where the node would be lockstep only by default.
* ``RateLimit``: parameter changes are admitted at a bounded rate (a token bucket counted in
  parameters): what a person, ``ros2 param set``/``load`` or a tuning tool sends is never
  refused, a flood is, each refused request answered at once with the reason. A request that
  only latches STOP (``Requested.stops``) is admitted whatever the rate: stopping is always
  safe, and a flood must not keep a suit from stopping (a flood of STOPs costs the node its
  time only while the suit is stopped).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import re

MAX_NAME_LENGTH = 255
"""Characters in a parameter name; ROS names are short, and rclpy keeps every declared one."""

_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')

TIME_SOURCE_PARAMETER = 'use_sim_time'
TIME_SOURCE_FIXED = (
    "use_sim_time is fixed at start-up: a node's time source is part of its deployment "
    '(restart it with --ros-args -p use_sim_time:=<true|false>)')
LOCKSTEP_NOT_WALL_TIME = (
    'use_sim_time:=false does not make this node real-time: its timing is lockstep (the '
    "default), which steps with the plant's samples, on sim time, whatever its clock. For "
    'real time give -p timing:=realtime (to the plant, the controller and the transmission); '
    'to keep lockstep with a wall-clock node clock, give -p timing:=lockstep as well')


def time_source_problem(timing: str, timing_given: bool, use_sim_time: bool | None) -> str | None:
    """
    Return why a loop node (one with a ``timing`` parameter) must not start so, or None.

    The rule (issue 21): ``timing`` alone chooses how the node steps; ``use_sim_time`` only
    which clock the node reads (wall time, or ``/clock``). A ROS user passes
    ``use_sim_time:=false`` to mean "real time, not a simulation"; on a node that is lockstep
    by default that would silently give a node waiting for the plant's sim-time steps, so it
    is refused (``LOCKSTEP_NOT_WALL_TIME``) — unless ``timing:=lockstep`` is given too, as a
    ``ros2 param dump`` of a lockstep node does. ``use_sim_time`` None: not given.
    """
    if timing == 'lockstep' and not timing_given and use_sim_time is False:
        return LOCKSTEP_NOT_WALL_TIME
    return None


def parameter_name_problem(name: str) -> str | None:
    """
    Return why ``name`` is not a valid ROS parameter name, or None.

    A valid name is one or more tokens joined by ``.``, each a letter or underscore followed by
    letters, digits or underscores (the tokens of a ROS name, ``rcl_validate_topic_name``), at
    most ``MAX_NAME_LENGTH`` characters.
    """
    if not name:
        return 'a parameter name must not be empty'
    if len(name) > MAX_NAME_LENGTH:
        return (f'a parameter name must be at most {MAX_NAME_LENGTH} characters, got '
                f'{len(name)}')
    for token in name.split('.'):
        if not _TOKEN.fullmatch(token):
            shown = name if len(name) <= 64 else name[:61] + '...'
            return (f'invalid parameter name {shown!r}: dot-separated tokens of letters, '
                    'digits and underscores, none starting with a digit, none empty')
    return None


@dataclass(frozen=True)
class RateSettings:
    """How many parameter changes a node admits: ``rate`` a second, ``burst`` at once."""

    rate: float = 50.0
    """Parameters a second, sustained: a person or a tuning slider sends a few to some tens."""
    burst: float = 100.0
    """Parameters at once: ``ros2 param load`` sends a node's whole table (< 60) in one request.
    An admitted change costs the node ~0.5 ms (validation, /parameter_events, the log line), so a
    full burst delays the loop by some 50 ms once; what is refused costs ~20 µs."""


DEFAULT_RATE = RateSettings()


class RateLimit:
    """
    A token bucket: ``admit(now, n)`` takes ``n`` tokens if there are, else refuses.

    The bucket holds at most ``burst`` tokens and fills at ``rate`` a second (``now`` in
    monotonic seconds, passed in). Each refusal is counted in ``refused``; ``retry_after`` says
    when a refused request of ``n`` would be admitted.
    """

    def __init__(self, settings: RateSettings = DEFAULT_RATE) -> None:
        if not (settings.rate > 0.0 and settings.burst >= 1.0):
            raise ValueError(f'a rate limit needs rate > 0 and burst >= 1, got {settings}')
        self.settings = settings
        self._tokens = settings.burst
        self._at: float | None = None
        self.admitted = 0
        self.refused = 0

    def _fill(self, now: float) -> None:
        if self._at is not None and now > self._at:
            self._tokens = min(self.settings.burst,
                               self._tokens + (now - self._at) * self.settings.rate)
        if self._at is None or now > self._at:
            self._at = now

    def admit(self, now: float, n: int = 1) -> bool:
        self._fill(now)
        if n <= self._tokens:
            self._tokens -= n
            self.admitted += 1
            return True
        self.refused += 1
        return False

    def retry_after(self, n: int = 1) -> float:
        """Seconds until ``n`` tokens are there (inf if ``n`` exceeds the burst)."""
        if n > self.settings.burst:
            return math.inf
        return max(0.0, (n - self._tokens) / self.settings.rate)

    def reason(self, n: int = 1) -> str:
        s = self.settings
        wait = self.retry_after(n)
        if math.isinf(wait):
            return (f'too many parameters in one request: {n}, at most {s.burst:g} '
                    '(split the request)')
        return (f'parameter changes are limited to {s.rate:g} a second (bursts of {s.burst:g}); '
                f'retry in {wait:.2f} s')


@dataclass(frozen=True)
class Requested:
    """One parameter of a set-parameters request, as the node sees it."""

    name: str
    declared: bool
    """The node has a parameter of this name (rclpy's own ``qos_overrides./topic…`` included:
    a declared name is never refused for its spelling)."""
    changes_time_source: bool = False
    """It is ``use_sim_time`` with a value other than the current one."""
    stops: bool = False
    """It latches one of the node's STOPs (a STOP parameter set true)."""


@dataclass(frozen=True)
class Admission:
    """What to do with a request: refuse it whole (``whole``) or parameter by parameter."""

    whole: str | None
    each: tuple[str | None, ...]

    @property
    def admitted(self) -> bool:
        return self.whole is None and not any(self.each)


class ParameterAdmission:
    """
    A node's door for set-parameters requests: rate, names, time source (see the module).

    ``check(now, requested)`` returns the ``Admission``; ``counts`` says how many requests were
    refused for their rate (``parameter_requests_refused``), how many parameters for their
    name (``parameter_names_refused``) or for changing the time source
    (``time_source_changes_refused``); ``admitted`` how many requests passed the rate, so that
    ``admitted + counts['parameter_requests_refused']`` is every request the node answered.
    """

    def __init__(self, settings: RateSettings = DEFAULT_RATE) -> None:
        self.limit = RateLimit(settings)
        self.admitted = 0
        self.counts = {'parameter_requests_refused': 0, 'parameter_names_refused': 0,
                       'time_source_changes_refused': 0}

    def check(self, now: float, requested: list[Requested]) -> Admission:
        n = max(1, len(requested))
        if requested and all(r.stops for r in requested):
            return Admission(None, (None,) * len(requested))  # STOP: never held back
        if not self.limit.admit(now, n):
            self.counts['parameter_requests_refused'] += 1
            return Admission(self.limit.reason(n), ())
        self.admitted += 1
        each: list[str | None] = []
        for r in requested:
            reason = None if r.declared else parameter_name_problem(r.name)
            if reason is not None:
                self.counts['parameter_names_refused'] += 1
            elif r.changes_time_source:
                reason = TIME_SOURCE_FIXED
                self.counts['time_source_changes_refused'] += 1
            each.append(reason)
        return Admission(None, tuple(each))


FLOOD_FACTOR = 4.0
"""A loop input is taken at up to this many times the loop's rate (resends, a late burst)."""


def sample_flood_limit(rate_hz: float) -> RateLimit:
    """
    Return the rate limit of one real-time loop input at ``rate_hz``.

    ``FLOOD_FACTOR`` × ``rate_hz`` samples a second, bursts of half a second's worth (at least
    10): the plant's own stream, resends and a burst after a stall pass; a flood beyond is
    dropped on arrival, before its bytes are read, so its cost to the node is one callback and
    this check (a rival flood trips the source gate anyway, from the samples that pass).
    Real time only: in lockstep the loop's pace is the plant's, however fast the machine.
    """
    return RateLimit(RateSettings(rate=FLOOD_FACTOR * rate_hz, burst=max(10.0, 0.5 * rate_hz)))
