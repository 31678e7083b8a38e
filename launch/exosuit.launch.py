# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The exosuit graph (arm plant, AGC controller, cable transmission, metabolic monitor).

    ros2 launch exosuit_control exosuit.launch.py [namespace:=/left_arm] [controller:=agc]
        [payload:=3.0] [timing:=realtime] [deployment:=board] [plant_model:=opensim_arm26]

A thin description of the processes ``exosuit-trial`` starts: each node with its installed
config (share/exosuit_control/config/<node>.yaml) and the arguments below on top; nodes that
share a process (``deployment``) run in one ``exosuit_suit``. Unlike a trial it runs until
stopped (``duration`` 0) and the plant starts stepping as soon as its graph is connected.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from exosuit_control.params.common import payload_parameters
from exosuit_control.params.registry import GRAPH
from exosuit_control.trials.deployment import NAMED, parse_deployment
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'exosuit_control'
ARGUMENTS = {
    'namespace': ('', 'namespace of every node (e.g. /left_arm); empty: the root'),
    'controller': ('agc', 'assistance law: none, gc or agc'),
    'payload': ('0.0', 'payload in the hand, kg (the plant holds it; GC is told it)'),
    'timing': ('realtime', 'realtime (wall-clock steps) or lockstep (one step per command)'),
    'deployment': ('separate', f'which nodes share a process: {", ".join(NAMED)} or a spec '
                   'such as plant,controller+cable,monitor'),
    'plant_model': ('rigid_1dof', "the plant's dynamics back end: rigid_1dof or opensim_arm26 "
                    '(needs OpenSim 4.6)'),
}


def node_overrides(controller: str, payload: float, timing: str,
                   plant_model: str = 'rigid_1dof') -> dict[str, dict[str, object]]:
    """
    Return what the launch arguments set on each node, over its installed config.

    Every node of the graph (``params.registry.GRAPH``) has an entry; the payload goes to the
    plant and to GC as a trial gives it (``params.common.payload_parameters``).
    """
    overrides: dict[str, dict[str, object]] = {name: {} for name in GRAPH}
    held = payload_parameters(payload)
    overrides['arm_plant'].update(timing=timing, **held['arm_plant'])
    overrides['arm_plant']['plant.model'] = plant_model
    overrides['agc_controller'].update(timing=timing, mode=controller, **held['agc_controller'])
    overrides['cable_transmission'].update(timing=timing)
    return overrides


def _processes(context):
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    config = Path(get_package_share_directory(PACKAGE)) / 'config'
    overrides = node_overrides(value['controller'], float(value['payload']), value['timing'],
                               value['plant_model'])
    actions = []
    for group in parse_deployment(value['deployment']):
        # Per node: its config file (keyed by node name), then its overrides (applied to
        # every node of the process, which ignore what they do not declare).
        parameters: list[object] = [str(config / f'{name}.yaml') for name in group]
        merged: dict[str, object] = {}
        for name in group:
            merged.update(overrides[name])
        parameters.append(merged)
        single = len(group) == 1
        actions.append(Node(
            package=PACKAGE, executable=group[0] if single else 'exosuit_suit',
            name=group[0] if single else None,
            arguments=[] if single else ['--nodes', ','.join(group)],
            namespace=value['namespace'], parameters=parameters, output='screen'))
    return actions


def generate_launch_description():
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, (default, text) in ARGUMENTS.items()),
        OpaqueFunction(function=_processes),
    ])
