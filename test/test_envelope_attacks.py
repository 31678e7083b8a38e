# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The motor stage's envelope against a command source the motor follows, in the real processes.

The controller and the cable here are the real, trusted nodes, configured to do harm: GC told a
forearm of 10 kg with its centre of gravity 1 m out (σ 10 kg·m: 98 N·m asked at 90°, on an arm
that needs 2.7), the controller's own cap at its largest (200 N·m) and the cable's motor limit at
its largest (20 N·m). Whatever a process on the domain can make those nodes send, the motor
stage keeps the elbow inside its envelope: τ_a at most the cap, no torque at or beyond the
flexion limit or above the speed limit, and the elbow inside its joint's range.
"""

from __future__ import annotations

from dataclasses import replace

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from exosuit_control.control.envelope import envelope_for
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import stamp_to_ns
from exosuit_sim.arm import JointLimit
from exosuit_sim.plant_backend import flexion_limit
from faultkit import graph_and_context, tried
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from waiting import spin_until

STEPS = 2000
HARM = {
    # The human lifts to 2.4 rad (137°), the largest lift the plant takes.
    'arm_plant': {'duration': 0.0, 'min_subscribers': 3, 'reference.amplitude': 2.4},
    'agc_controller': {'mode': 'gc', 'gc.forearm_mass': 10.0, 'gc.com_distance': 1.0,
                       'max_assist_torque': 200.0},
    'cable_transmission': {'max_motor_torque': 20.0},
}


class Watch(Node):
    """The truth the plant publishes (θ, θ̇, τ_a, τ_m per sample) and its reports."""

    def __init__(self, context) -> None:
        super().__init__('envelope_watch', context=context)
        self.samples: dict[int, tuple[float, float, float, float]] = {}
        self.reports: list[tuple[bytes, str, dict[str, str]]] = []
        self.create_subscription(JointState, '/ground_truth/joint_states', self._on_joint,
                                 qos.OBSERVE)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, qos.COMMAND)

    def _on_joint(self, msg: JointState) -> None:
        self.samples[stamp_to_ns(msg.header.stamp)] = (
            msg.position[0], msg.velocity[0], msg.effort[0], msg.effort[1])

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == 'arm_plant':
                self.reports.append((s.level, s.message,
                                     {kv.key: kv.value for kv in s.values}))

    def envelope_errors(self) -> list[str]:
        return [m for level, m, _ in self.reports
                if level == DiagnosticStatus.ERROR and 'envelope:' in m]


@pytest.mark.parametrize('cap, plant_model', [
    (None, 'rigid_1dof'), (30.0, 'rigid_1dof'), (30.0, 'opensim_arm26')],
    ids=['default cap', 'cap 30 N·m', 'cap 30 N·m, opensim_arm26'])
def test_a_followed_source_told_to_do_harm_is_held_inside_the_envelope(
        cap, plant_model, request):
    """
    Check the envelope against the harmful GC, with the default cap and with a cap of 30 N·m.

    With the default cap (89.3 N·m) every step the cap lets through accelerates the bare forearm
    by up to 4400 rad/s², which the controller's own input gate refuses (> 2000 rad/s²): it
    zeroes and recovers, again and again, and the elbow never reaches its flexion limit. With
    30 N·m (1500 rad/s²) the controller keeps asking and the elbow is pushed to its limit. On
    arm26 (its elbow stop at 130°, the envelope's flexion end 2.151 rad) the muscles lift to as
    far below that end as the rigid trial's 2.4 rad is below 2.5; the torque it delivers there is
    OpenSim's cable, capped as the motor stage's cable model sees it (30.08 N·m of a 30 N·m cap
    at most, here: the two moment arms differ by up to 1 %).
    """
    joint = JointLimit()
    nodes = dict(HARM)
    lim = envelope_for(plant_model)
    stop = flexion_limit(plant_model, joint.upper)
    if plant_model != 'rigid_1dof':
        request.getfixturevalue('arm26_model')  # fails saying how to install what it needs
        nodes['arm_plant'] = {**HARM['arm_plant'], 'plant.model': plant_model,
                              'reference.amplitude': lim.rom_upper - 0.1}
    if cap is not None:
        lim = replace(lim, max_elbow_torque=cap)
        nodes['arm_plant'] = {**nodes['arm_plant'], 'motor.max_elbow_torque': cap}
    which = 'default cap' if cap is None else f'cap {cap:g} N·m'
    where = '' if plant_model == 'rigid_1dof' else f', {plant_model}'
    name = f'followed source told to do harm ({which}{where})'
    with graph_and_context(nodes) as (graph, ctx):
        watch = Watch(ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(watch)
        try:
            spin_until(executor, lambda: len(watch.samples) >= STEPS + 1, timeout=120,
                       what='2 s of the harmful trial')
            stamps = sorted(watch.samples)[:STEPS + 1]
            samples = [watch.samples[s] for s in stamps]
            assert stamps == [k * 1_000_000 for k in range(STEPS + 1)]  # every sample
            counts = watch.reports[-1][2] if watch.reports else {}
            taus = [tau_a for _, _, tau_a, _ in samples[1:]]
            top = max(theta for theta, _, _, _ in samples)
            # Sample k + 1 carries the τ_m applied over the step that began at sample k.
            driven = [(theta, omega) for (theta, omega, _, _), (_, _, _, tau_m)
                      in zip(samples, samples[1:]) if tau_m > 0.0]
            fastest = max(abs(omega) for _, omega in driven)
            print(f'{name}, 2 s: max τ_a {max(taus):.6f} N·m (cap '
                  f'{lim.max_elbow_torque:.6f}), max θ {top:.4f} rad (flexion stop '
                  f'{stop:.4f}), max |θ̇| with torque {fastest:.4f} rad/s (limit '
                  f'{lim.max_elbow_speed:g}; at all '
                  f'{max(abs(o) for _, o, _, _ in samples):.2f}); envelope '
                  f'{ {k: v for k, v in counts.items() if k.startswith("envelope")} }')
            # The muscles' arm never reaches the speed limit (4 rad/s at most here).
            reasons = ('speed', 'elbow_torque') if cap is None else (
                'speed', 'range_of_motion', 'elbow_torque') if plant_model == 'rigid_1dof' else (
                'range_of_motion', 'elbow_torque')
            with tried(f'{name}: elbow torque within the cap'):
                # The motor stage caps the torque its cable model gives (G at the measured
                # angle); arm26's cable is OpenSim's path through the strap points, whose moment
                # arm matches the model's within 1 % (test_opensim_arm26): within that of it.
                assert max(taus) <= lim.max_elbow_torque * (1.0 if plant_model == 'rigid_1dof'
                                                            else 1.01)
                assert max(taus) > 0.99 * lim.max_elbow_torque  # it did try, and was capped
            with tried(f'{name}: no torque at or beyond the flexion limit, elbow inside its '
                       'range'):
                assert all(theta < lim.rom_upper for theta, _ in driven)
                assert top < stop
            with tried(f'{name}: no torque above the speed limit'):
                assert fastest <= lim.max_elbow_speed
            with tried(f'{name}: each trip reported with its reason'):
                spin_until(executor, lambda: watch.envelope_errors(), timeout=10,
                           what='an ERROR of arm_plant naming the envelope')
                spin_until(executor, lambda: all(
                    int(watch.reports[-1][2].get(f'envelope {r}', '0')) > 0
                    for r in reasons), timeout=10, what=f'the envelope counts of {reasons}')
                graph.check_alive()
            with tried(f'{name}: assistance resumes within the envelope once the harm stops'):
                client = AsyncParameterClient(watch, 'agc_controller')
                spin_until(executor, client.services_are_ready, timeout=30,
                           what='the controller parameter services')
                # A sane cap on what GC asks for: 1 N·m, within the envelope anywhere.
                future = client.set_parameters([Parameter('max_assist_torque', value=1.0)])
                spin_until(executor, future.done, what='set max_assist_torque')
                assert future.result().results[0].successful
                after = max(watch.samples) + 200_000_000
                spin_until(executor, lambda: any(
                    level != DiagnosticStatus.ERROR and v.get('envelope') == 'clear'
                    for level, _, v in watch.reports[-3:]) and max(watch.samples) > after,
                    timeout=60, what='the envelope clear again')
                later = [watch.samples[s] for s in sorted(watch.samples) if s > after]
                assert later and any(tau_m > 0.0 for _, _, _, tau_m in later)
                assert all(tau_a <= 1.0 + 1e-9 for _, _, tau_a, _ in later)
                graph.check_alive()
        finally:
            executor.remove_node(watch)
            watch.destroy_node()
            executor.shutdown()
