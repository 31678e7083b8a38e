# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The console's Foxglove endpoint: the live trial on a Foxglove WebSocket server (foxglove-sdk).

With the console's ``foxglove`` parameter, ``exosuit_console`` also serves what it watches on a
Foxglove WebSocket server (``foxglove-sdk``; Foxglove's app connects to
``ws://127.0.0.1:<foxglove_port>``): one JSON channel per stream the console reads, each sample
logged at its stamp (sim time in lockstep), with a JSON schema. The samples are the console's
own (``console.bridge.LatestRecording``): the newest of each stream at each of the ROS thread's
wake-ups (``spin_rate`` per second), not every sample, and never the loop's own topics (see
docs/console.md): the torques are those the plant applied (``/ground_truth/joint_states``).

The endpoint is read-only: the server advertises no capability (no client publishing, no
parameters, no services, no assets), so what a client sends is dropped by foxglove-sdk.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from exosuit_control.ros.conversions import JointSample
from exosuit_sim.energy import ENERGY_NAMES

if TYPE_CHECKING:  # the bridge imports rclpy; this module does not
    from exosuit_control.console.bridge import LatestRecording

_NUMBER = {'type': 'number'}
_STAMP = {'type': 'object', 'title': 'time', 'properties': {
    'sec': {'type': 'integer'}, 'nsec': {'type': 'integer'}}}


def _schema(title: str, **properties: object) -> dict[str, object]:
    return {'type': 'object', 'title': title,
            'properties': {'timestamp': _STAMP, **properties}}


JOINT_FIELDS = ('angle', 'velocity', 'assist_torque', 'motor_angle', 'motor_velocity',
                'motor_torque')
"""θ, θ̇, τ_a (rad, rad/s, N·m) and θ_m, θ̇_m, τ_m (motor side), as ``JointSample`` has them."""
ESTIMATE_FIELDS = ('inertia', 'damping', 'sigma', 'prediction_error', 'excitation')
"""/agc/estimate's entries (``console.bridge.ESTIMATE_NAMES``); excitation < 0: not measured."""

CHANNELS: dict[str, dict[str, object]] = {
    '/ground_truth/joint_states': _schema(
        'exosuit.JointState', **dict.fromkeys(JOINT_FIELDS, _NUMBER)),
    '/ground_truth/human_torque': _schema('exosuit.Torque', torque=_NUMBER),
    '/human/reference': _schema('exosuit.Reference', angle=_NUMBER),
    '/agc/estimate': _schema('exosuit.Estimate', **dict.fromkeys(ESTIMATE_FIELDS, _NUMBER)),
    '/metabolic/energy': _schema('exosuit.MetabolicEnergy', **{
        f'{name}_{what}': _NUMBER for name in ENERGY_NAMES for what in ('energy', 'power')}),
    '/diagnostics': _schema('exosuit.Diagnostics', status={'type': 'array', 'items': {
        'type': 'object', 'properties': {
            'name': {'type': 'string'}, 'level': {'type': 'integer'},
            'message': {'type': 'string'},
            'values': {'type': 'object', 'additionalProperties': {'type': 'string'}}}}}),
}
"""Topic → JSON schema of every channel served. ``*_energy`` J since the trial began,
``*_power`` W; each node's level is diagnostic_msgs' (0 OK, 1 WARN, 2 ERROR, 3 STALE)."""


def timestamp(stamp_ns: int) -> dict[str, int]:
    return {'sec': stamp_ns // 1_000_000_000, 'nsec': stamp_ns % 1_000_000_000}


def joint_message(stamp_ns: int, sample: JointSample) -> dict[str, object]:
    return {'timestamp': timestamp(stamp_ns),
            **{name: getattr(sample, name) for name in JOINT_FIELDS}}


def estimate_message(stamp_ns: int, values: list[float]) -> dict[str, object]:
    return {'timestamp': timestamp(stamp_ns), **dict(zip(ESTIMATE_FIELDS, values))}


def energy_message(stamp_ns: int, terms: dict[str, tuple[float, float]]) -> dict[str, object]:
    """``terms``: name → (energy J, power W), as ``console.bridge.energy_and_power`` reads."""
    message: dict[str, object] = {'timestamp': timestamp(stamp_ns)}
    for name, (energy, power) in terms.items():
        message[f'{name}_energy'], message[f'{name}_power'] = energy, power
    return message


def diagnostics_message(stamp_ns: int, reports: dict[str, dict[str, str]],
                        levels: dict[str, int]) -> dict[str, object]:
    return {'timestamp': timestamp(stamp_ns), 'status': [
        {'name': name, 'level': levels.get(name, 3), 'message': values.get('_message', ''),
         'values': {k: v for k, v in values.items() if not k.startswith('_')}}
        for name, values in sorted(reports.items())]}


class FoxgloveEndpoint:
    """
    A foxglove-sdk WebSocket server with the console's channels, in a context of its own.

    ``publish(latest)`` (from the console's ROS thread, after each wake-up) logs every stream's
    sample that is newer than the one logged last; ``stop()`` closes the server.
    """

    def __init__(self, host: str, port: int, name: str = 'exosuit_console') -> None:
        import foxglove

        self._context = foxglove.Context()
        self.channels = {topic: foxglove.Channel(topic, schema=schema, context=self._context)
                         for topic, schema in CHANNELS.items()}
        # No capabilities, services or asset handler: nothing a client sends is acted on.
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port,
                                                capabilities=[], context=self._context)
        except RuntimeError as exc:  # FoxgloveError: the port is taken, say
            raise OSError(f'Foxglove endpoint on {host}:{port}: {exc}') from None
        self.url = f'ws://{"[" + host + "]" if ":" in host else host}:{self.server.port}'
        self._logged: dict[str, int] = {}
        self.messages = 0

    def _due(self, key: str, count: int) -> bool:
        if self._logged.get(key) == count:
            return False
        self._logged[key] = count
        return True

    def _log(self, topic: str, stamp_ns: int, message: dict[str, object]) -> None:
        self.channels[topic].log(message, log_time=stamp_ns)
        self.messages += 1

    def publish(self, latest: LatestRecording) -> None:
        """Log what ``latest`` holds that was not logged yet."""
        newest = 0
        streams = (('/ground_truth/joint_states', latest.joints, joint_message),
                   ('/ground_truth/human_torque', latest.human_torque,
                    lambda s, v: {'timestamp': timestamp(s), 'torque': v}),
                   ('/human/reference', latest.reference,
                    lambda s, v: {'timestamp': timestamp(s), 'angle': v}),
                   ('/agc/estimate', latest.estimates, estimate_message),
                   ('/metabolic/energy', latest.energy, lambda s, v: energy_message(s, v[2])))
        for topic, stream, make in streams:
            if stream.stamp is None:
                continue
            newest = max(newest, stream.stamp)
            if self._due(topic, stream.count):
                self._log(topic, stream.stamp, make(stream.stamp, stream.value))
        if latest.diagnostics and self._due('/diagnostics', latest.reports):
            # Reports carry wall-clock stamps; logged at the newest sample's (sim) time so
            # that they sit beside the samples on Foxglove's time line.
            self._log('/diagnostics', newest,
                      diagnostics_message(newest, latest.diagnostics, latest.levels))

    def stop(self) -> None:
        self.server.stop()
