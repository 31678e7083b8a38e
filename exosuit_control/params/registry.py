# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The one list of the package's node executables: name, module, class, parameter table, what it does.

Everything else that names the nodes derives from ``NODES``: setup.py's entry points, the
graph's four nodes (``GRAPH``: the launch file's node list, ``exosuit_suit``'s selection and
the deployments, ``trials.deployment``), the parameter tables by node (``TABLES``, for the
tooling's early checks), the typed parameters (``params.typed``, generated from the tables),
config/*.yaml and the tables of README.md and docs/parameters.md (``tools/generate_docs.py``).
Modules and classes are named, not imported: this layer is below the nodes and loads no ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

from exosuit_control.params import (
    agc_controller,
    arm_plant,
    cable_transmission,
    console,
    metabolic_monitor,
    trial_player,
    trial_recorder,
)
from exosuit_control.params.table import Param


@dataclass(frozen=True)
class NodeSpec:
    """One node executable: how it is run, built and described."""

    name: str
    """Executable and node name (``ros2 run exosuit_control <name>``)."""
    module: str
    """The module whose ``main()`` the executable runs."""
    node_class: str
    """The ``Node`` class in ``module`` that ``exosuit_suit`` builds ('' if none)."""
    table: tuple[Param, ...]
    """Its parameter table (``params.<name>``); empty for an executable without parameters."""
    typed_class: str
    """Its typed parameters' dataclass in ``params.typed`` ('' without a table)."""
    description: str
    """What it does (README's table of nodes)."""
    short_names: tuple[str, ...] = ()
    """Other names a deployment spec or ``--nodes`` may use for it."""
    graph: bool = False
    """One of the graph's nodes: launched, deployable in a shared process, run by a trial."""


NODES: tuple[NodeSpec, ...] = (
    NodeSpec('arm_plant', 'exosuit_control.ros.nodes.arm_plant', 'ArmPlantNode',
             arm_plant.PARAMETERS, 'ArmPlantParameters',
             "the simulated forearm and payload (with the elbow's range of motion), the human "
             '(computed-torque tracking), the cable, and the motor-driver stage that applies '
             "every command within its own limits and the elbow's envelope (torque cap, range "
             'of motion, speed); owns sim time in lockstep',
             ('plant',), graph=True),
    NodeSpec('agc_controller', 'exosuit_control.ros.nodes.agc_controller', 'AgcControllerNode',
             agc_controller.PARAMETERS, 'AgcControllerParameters',
             'the none / GC / AGC law and the estimator of Θ; requests τ_a',
             ('controller',), graph=True),
    NodeSpec('cable_transmission', 'exosuit_control.ros.nodes.cable_transmission',
             'CableTransmissionNode', cable_transmission.PARAMETERS,
             'CableTransmissionParameters',
             'τ_m = G⁻¹·τ_a, tension only, torque and rise limits, slack check; the last node '
             'before the motor',
             ('cable', 'transmission'), graph=True),
    NodeSpec('metabolic_monitor', 'exosuit_control.ros.nodes.metabolic_monitor',
             'MetabolicMonitorNode', metabolic_monitor.PARAMETERS, 'MetabolicMonitorParameters',
             "metabolic power and energy of the human's six elbow muscles (arm26, static "
             'optimisation, Umberger 2010 or Bhargava 2004)',
             ('monitor',), graph=True),
    NodeSpec('trial_recorder', 'exosuit_control.ros.nodes.trial_recorder', 'TrialRecorderNode',
             trial_recorder.PARAMETERS, 'TrialRecorderParameters',
             "records the trial's topics into a rosbag2 bag (wire bytes) and checks it got all "
             'that was published'),
    NodeSpec('trial_player', 'exosuit_control.ros.nodes.trial_player', 'TrialPlayerNode',
             trial_player.PARAMETERS, 'TrialPlayerParameters',
             'publishes a bag again, at recorded timing or in lockstep'),
    NodeSpec('exosuit_suit', 'exosuit_control.ros.nodes.suit', '', (), '',
             "any selection of the four graph nodes in one process (a suit's board)"),
    NodeSpec('exosuit_console', 'exosuit_control.console.server', '', console.PARAMETERS,
             'ConsoleParameters', 'the operator console: a web page that watches and steers a '
             'graph (docs/console.md)'),
)
"""Every node executable of the package, in the order the docs list them."""

BY_NAME: dict[str, NodeSpec] = {n.name: n for n in NODES}
GRAPH: tuple[str, ...] = tuple(n.name for n in NODES if n.graph)
"""The graph's four nodes, in the order they start."""
SHORT_NAMES: dict[str, str] = {short: n.name for n in NODES for short in n.short_names}
"""Short name → node name, for deployment specs and ``exosuit_suit --nodes``."""
TABLES: dict[str, tuple[Param, ...]] = {n.name: n.table for n in NODES if n.table}
"""Node name → its parameter table."""
