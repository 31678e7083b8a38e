# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
rclpy's ``Node`` with types where rclpy leaves them out: the rclpy boundary, for the checker.

rclpy ships ``py.typed`` but leaves some of the methods every node calls unannotated
(``Node.get_logger``, ``Node.destroy_node``, ``LifecycleNode.trigger_configure``, ...). mypy's
``untyped_calls_exclude = rclpy`` (mypy.ini) lets a call through when it names rclpy's class,
but a call on a subclass (``self.get_logger()`` in a node) is named after the subclass. These
classes declare the signatures, for the checker only: at run time they add nothing to rclpy's.
"""

from typing import TYPE_CHECKING

from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.node import Node


class TypedNode(Node):
    """An rclpy ``Node`` whose logger and destruction are typed."""

    if TYPE_CHECKING:
        def get_logger(self) -> RcutilsLogger:
            """Return the node's logger."""

        def destroy_node(self) -> None:
            """Destroy the node's entities and the node."""


class TypedLifecycleNode(LifecycleNode):
    """An rclpy ``LifecycleNode`` whose transition triggers are typed."""

    if TYPE_CHECKING:
        def trigger_configure(self) -> TransitionCallbackReturn:
            """Configure the node (unconfigured -> inactive)."""

        def trigger_activate(self) -> TransitionCallbackReturn:
            """Activate the node (inactive -> active)."""
