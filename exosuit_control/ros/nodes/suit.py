"""exosuit_suit: several of the graph's nodes in one process, on one executor.

A real suit runs its controller and cable drive on one board; this executable deploys any
selection of the four nodes that way, e.g. ::

    exosuit_suit --nodes agc_controller,cable_transmission --ros-args \\
        --params-file agc_controller.yaml --params-file cable_transmission.yaml

Every node reads its own section (its name) of each ``--params-file``, exactly as when it runs
alone. The nodes talk through the same topics and QoS as across processes; Fast DDS delivers
between readers and writers of one process without the network transport. Each node's class is
imported only if it is selected, so a board without the metabolic monitor never loads the
muscle model. ``--executor events|single`` and ``--nice N`` as for the single-node
executables.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import importlib
import sys
from typing import Any

from rclpy.node import Node

from exosuit_control.ros.nodes.runner import run_nodes
from exosuit_control.trials.deployment import NODES, SHORT_NAMES

NODE_CLASSES = {
    'arm_plant': ('exosuit_control.ros.nodes.arm_plant', 'ArmPlantNode'),
    'agc_controller': ('exosuit_control.ros.nodes.agc_controller', 'AgcControllerNode'),
    'cable_transmission': ('exosuit_control.ros.nodes.cable_transmission',
                           'CableTransmissionNode'),
    'metabolic_monitor': ('exosuit_control.ros.nodes.metabolic_monitor', 'MetabolicMonitorNode'),
}
"""Node name → (module, class), imported on demand."""


def node_class(name: str) -> Any:
    module, cls = NODE_CLASSES[SHORT_NAMES.get(name, name)]
    return getattr(importlib.import_module(module), cls)


def make_nodes(names: Sequence[str], **node_options: Any) -> list[Node]:
    """Build the named nodes (``node_options`` go to each); on failure destroy those built."""
    nodes: list[Node] = []
    try:
        for name in names:
            nodes.append(node_class(name)(**node_options))
    except BaseException:
        for node in nodes:
            node.destroy_node()
        raise
    return nodes


def _node_list(text: str) -> list[str]:
    names = [SHORT_NAMES.get(n.strip(), n.strip()) for n in text.split(',') if n.strip()]
    unknown = [n for n in names if n not in NODES]
    if unknown or not names or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f'--nodes takes distinct names out of {", ".join(NODES)}, got {text!r}')
    return names


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog='exosuit_suit', description=__doc__.split('\n\n')[0])
    parser.add_argument('--nodes', type=_node_list, default=list(NODES),
                        help='comma-separated nodes to run (default: all four)')
    return run_nodes(lambda options: make_nodes(options.nodes), parser, argv)


if __name__ == '__main__':
    raise SystemExit(main())
