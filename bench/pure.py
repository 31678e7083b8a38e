# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
µs per call of the pure layer, one loop of each on this machine (no ROS).

    .venv/bin/python bench/pure.py [--samples N]     # the installed package (scripts/bootstrap)

* controller: ``AssistController.update`` (regressor, RLS or gradient estimator, AGC law) plus
  ``CableDrive.command`` (the cable drive's τ_m = G⁻¹·τ_a with its torque, rate and slack
  checks), i.e. what the controller and cable nodes compute per sample;
* plant: ``PlantModel.step`` (human, cable, RK4);
* monitor: ``EnergyAccumulator.add`` with each metabolic model, what the monitor computes per
  sample.

Inputs come from an offline AGC trial at 3 kg (the real operating points, not constants), and
each figure is the best of five passes over them (the least disturbed by other processes).
"""

from __future__ import annotations

import argparse
import json
import time

from exosuit_control.control.controllers import AssistController, Measurement
from exosuit_control.control.drive import CableDrive, DriveLimits
from exosuit_control.control.estimators import EstimatorParams
from exosuit_control.control.supervision import (
    CableSupervisor,
    ControllerSupervisor,
    LoopTiming,
    WatchdogSettings,
)
from exosuit_control.harness.offline import JointValues, LoopConfig, run_loop
from exosuit_sim.arm import ArmParams
from exosuit_sim.cable import CableParams
from exosuit_sim.energy import EnergyAccumulator, make_energy_model, MODELS
from exosuit_sim.plant import PlantModel

PASSES = 5


def _best_us(run, count: int) -> float:
    best = float('inf')
    for _ in range(PASSES):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best / count * 1e6


def measure(samples: int = 4000) -> dict[str, float]:
    arm = ArmParams(payload_mass=3.0)
    record = run_loop(LoopConfig(controller='agc', arm=arm, duration=samples / 1000.0))
    points = record.samples[:samples]
    cable = CableParams()
    figures: dict[str, float] = {}

    for estimator in ('least_squares', 'gradient'):
        def control(estimator: str = estimator) -> None:
            controller = AssistController('agc', arm, estimator, EstimatorParams(), 80.0)
            drive = CableDrive(cable, DriveLimits())
            for s in points:
                out = controller.update(Measurement(s.angle, s.velocity, s.acceleration,
                                                    s.human_torque, s.assist_torque), 1e-3)
                drive.command(out.assist_torque, s.angle, s.velocity, s.motor_velocity, 1e-3,
                              s.motor_torque)
        figures[f'controller_{estimator}_us'] = _best_us(control, len(points))

        def supervised(estimator: str = estimator) -> None:
            # What the controller and cable nodes run per sample, gates and watchdogs included.
            timing = LoopTiming()
            ctrl = ControllerSupervisor(
                AssistController('agc', arm, estimator, EstimatorParams(), 80.0), timing,
                WatchdogSettings())
            cable_sup = CableSupervisor(CableDrive(cable, DriveLimits()), timing,
                                        WatchdogSettings())
            for k, s in enumerate(points):
                stamp = k * 1_000_000
                joint = JointValues(stamp, s.angle, s.velocity, s.assist_torque, s.motor_angle,
                                    s.motor_velocity, s.motor_torque)
                ctrl.offer('human', stamp, s.human_torque, 0.0)
                ctrl.offer('accel', stamp, s.acceleration, 0.0)
                request = ctrl.offer('joint', stamp, joint, 0.0)
                cable_sup.on_joint(stamp, joint, 0.0)
                assert request is not None
                cable_sup.on_assist(stamp, request.torque, 0.0)
        figures[f'supervised_{estimator}_us'] = _best_us(supervised, len(points))

    plant = PlantModel(arm=arm)
    commands = record.motor_commands[:samples]

    def step() -> None:
        for s, tau in zip(points, commands):
            plant.step(s, tau, 1e-3)
    figures['plant_step_us'] = _best_us(step, len(points))

    for kind in MODELS:
        model = make_energy_model(kind)

        def monitor(model=model) -> None:
            energy = EnergyAccumulator(model)
            for k, s in enumerate(points):
                energy.add(k * 1_000_000, s.angle, s.velocity, s.human_torque)
        figures[f'monitor_{kind}_us'] = _best_us(monitor, len(points))
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--samples', type=int, default=4000)
    parser.add_argument('--json', action='store_true', help='print JSON instead of a table')
    args = parser.parse_args()
    figures = measure(args.samples)
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        for name, value in figures.items():
            print(f'{name:36s} {value:8.2f} µs')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
