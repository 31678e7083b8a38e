# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The graph's four nodes by name: their classes, imported on demand, and built together.

``exosuit_suit`` builds the nodes it is told to run with ``make_nodes``, and so does a trial that
runs every node inside its own process (``exosuit_control.trials.live``). A node's module is
imported only when that node is built, so a board without the metabolic monitor never loads the
muscle model.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import importlib

from exosuit_control.params.registry import NODES, SHORT_NAMES
from rclpy.node import Node

NODE_CLASSES = {n.name: (n.module, n.node_class) for n in NODES if n.graph}
"""Node name → (module, class), imported on demand (from ``params.registry``)."""
_EVERY_CLASS = {n.name: (n.module, n.node_class) for n in NODES if n.node_class}
"""The graph's and the tools' (the trial recorder, which an in-process trial makes here)."""


def node_class(name: str) -> Callable[..., Node]:
    module, cls = _EVERY_CLASS[SHORT_NAMES.get(name, name)]
    node: Callable[..., Node] = getattr(importlib.import_module(module), cls)
    return node


def make_nodes(names: Sequence[str], **node_options: object) -> list[Node]:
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
