# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
r"""
exosuit_suit: several of the graph's nodes in one process, on one executor.

A real suit runs its controller and cable drive on one board; this executable deploys any
selection of the four nodes that way, e.g. ::

    exosuit_suit --nodes agc_controller,cable_transmission --ros-args \
        --params-file agc_controller.yaml --params-file cable_transmission.yaml

Every node reads its own section (its name) of each ``--params-file``, exactly as when it runs
alone. The nodes talk through the same topics and QoS as across processes; Fast DDS delivers
between readers and writers of one process without the network transport. Each node's class is
imported only if it is selected (``registry``), so a board without the metabolic monitor never
loads the muscle model. ``--executor events|single`` and ``--nice N`` as for the single-node
executables.
"""

from __future__ import annotations

import argparse
import sys

from exosuit_control.params.registry import GRAPH, SHORT_NAMES
from exosuit_control.ros.nodes.host import serve
from exosuit_control.ros.nodes.registry import make_nodes
from exosuit_control.ros.nodes.runner import run_nodes, start_process
import rclpy.utilities


def _node_list(text: str) -> list[str]:
    names = [SHORT_NAMES.get(n.strip(), n.strip()) for n in text.split(',') if n.strip()]
    unknown = [n for n in names if n not in GRAPH]
    if unknown or not names or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f'--nodes takes distinct names out of {", ".join(GRAPH)}, got {text!r}')
    return names


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog='exosuit_suit', description=__doc__.split('\n\n')[0])
    parser.add_argument('--nodes', type=_node_list, default=list(GRAPH),
                        help='comma-separated nodes to run (default: all four)')
    parser.add_argument('--warm', action='store_true',
                        help='a warm process for a sweep: make and destroy the nodes on orders '
                        'read from standard input, one trial at a time (exosuit_control.ros.'
                        'nodes.host); for the trial tools, not for use by hand')
    if '--warm' in rclpy.utilities.remove_ros_args(argv)[1:]:
        options = start_process(parser, argv)
        return serve(options.nodes, options.executor)
    return run_nodes(lambda options: make_nodes(options.nodes), parser, argv)


if __name__ == '__main__':
    raise SystemExit(main())
