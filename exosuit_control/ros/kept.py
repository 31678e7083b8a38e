# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
rcl nodes kept from one trial to the next, each trial's nodes new Python objects on them.

A warm graph (``trials.live.WarmGraph``) runs a sweep's trials one after another on the same
processes. Made afresh each trial, a node's endpoints were matched by the other processes
0.1–1.1 s late; made again on a node the domain already knows, at once (measured beside two bare
rclpy processes, 12 rounds each, 2026-12-25: 0.0–0.8 s for a new node's 10 writers, 0.0–0.006 s
for the same 10 writers on a kept rcl node; a new node for the readers alone lagged as much).
So ``KeptNodes`` keeps what the domain knows of a node, its rcl node (name, namespace, its place
in the ROS graph), and nothing else:

- ``release(node)`` destroys what the node made, exactly as ``destroy_node`` does (its
  publishers, subscriptions, services, timers, the lifecycle state machine), and keeps the rcl
  node under the name the node was made by;
- ``make(name, cli_args, build)`` has the next node of that name made on it: a new Python
  object, built by its own constructor from its parameters, with new endpoints; nothing of the
  last trial's node is left in it. Its parameters come from its parameter files, read anew
  (``node_options``): an rcl node holds the files it was made with, so none is made with any;
- ``reserve`` makes a node's rcl node before its first trial, for the domain to learn it while
  the process waits.

What stays on a released rcl node is its own: ``/rosout`` and its type description service.
What a node made this way publishes is what a node made in a new process publishes; the sweep's
warm-graph test checks the bags bit for bit. rclpy has no public call for this: ``make`` hands
the kept rcl node to ``rclpy.node.Node.__init__`` in place of the one it would create, and
``release`` keeps ``destroy_node`` from destroying it (``test_kept`` fails if a new rclpy
changes either).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import contextlib
import sys
import threading
from types import ModuleType
from typing import Protocol, TypeVar
import weakref

from exosuit_control.ros.params_files import (
    namespace_of,
    parameter_files,
    read_parameter_files,
)
import rclpy.node
from rclpy.node import Node
from rclpy.parameter import Parameter

N = TypeVar('N', bound=Node)


class RclNode(Protocol):
    """What is used here of rclpy's handle of an rcl node (``Node.handle``)."""

    def get_node_name(self) -> str: ...

    def destroy_when_not_in_use(self) -> None: ...

    def __enter__(self) -> object: ...

    def __exit__(self, *exc: object) -> None: ...


_MAKING = threading.Lock()
"""One node made on a kept rcl node at a time (the hand-over is module-wide)."""


class _Handover:
    """``rclpy.node._rclpy`` for one node's construction: its ``Node`` is the kept one."""

    def __init__(self, real: ModuleType, handle: RclNode) -> None:
        self._real, self._handle = real, handle
        self.taken = False

    def __getattr__(self, name: str) -> object:
        if name != 'Node':
            return getattr(self._real, name)

        def kept_node(node_name: str, *args: object) -> RclNode:
            if self.taken or node_name != self._handle.get_node_name():
                # Only the node being built gets it, and only under its own name: any other
                # gets an rcl node of its own, as it would without a kept one.
                made: RclNode = self._real.Node(node_name, *args)
                return made
            self.taken = True
            return self._handle
        return kept_node


@contextlib.contextmanager
def _handed_over(handle: RclNode) -> Iterator[_Handover]:
    with _MAKING:
        handover = _Handover(rclpy.node._rclpy, handle)  # type: ignore[attr-defined]
        rclpy.node._rclpy = handover  # type: ignore[attr-defined]
        try:
            yield handover
        finally:
            rclpy.node._rclpy = handover._real  # type: ignore[attr-defined]


class _Held:
    """The rcl node seen by ``destroy_node`` while it is released: everything but its end."""

    def __init__(self, handle: RclNode) -> None:
        self.handle = handle

    def destroy_when_not_in_use(self) -> None:
        pass  # kept for the next trial's node

    def __enter__(self) -> object:
        return self.handle.__enter__()

    def __exit__(self, *exc: object) -> None:
        self.handle.__exit__(*exc)

    def __getattr__(self, name: str) -> object:
        return getattr(self.handle, name)


class KeptNodes:
    """The rcl nodes of one process's warm graph, by the caller's name for each node."""

    def __init__(self) -> None:
        self._handles: dict[str, tuple[RclNode, tuple[object, ...]]] = {}
        """The caller's name → (rcl node, the arguments it was made with)."""
        self._made: weakref.WeakKeyDictionary[Node, tuple[str, tuple[object, ...]]] = (
            weakref.WeakKeyDictionary())
        """Each node ``make`` made → (its name here, its arguments)."""

    def __len__(self) -> int:
        return len(self._handles)

    def make(self, name: str, cli_args: Sequence[object], build: Callable[[], N]) -> N:
        """
        Return ``build()``, made on the rcl node kept as ``name`` if there is one.

        ``cli_args`` are the node's arguments but its parameter files (``node_options``), or
        whatever else its rcl node is made from: a kept rcl node made with others (a remap, a
        namespace) is destroyed and a new one made.
        A construction that fails takes the kept rcl node with it (what it made on it cannot
        be told from what it did not), and so does a node of another node name (it gets an rcl
        node of its own): the next node of that name is made anew.
        """
        kept = self._handles.pop(name, None)
        if kept is not None and kept[1] != tuple(cli_args):
            kept[0].destroy_when_not_in_use()
            kept = None
        if kept is None:
            node = build()
            self._made[node] = (name, tuple(cli_args))
            return node
        handle = kept[0]
        with _handed_over(handle) as handover:
            try:
                node = build()
            except BaseException:
                handle.destroy_when_not_in_use()  # taken or not, it goes: made anew next time
                raise
        if not handover.taken:  # another node name: the kept rcl node is not its own
            handle.destroy_when_not_in_use()
        self._made[node] = (name, tuple(cli_args))
        return node

    def reserve(self, name: str, node_name: str, cli_args: Sequence[str] = (),
                **node_options: object) -> None:
        """
        Make an rcl node for the node ``name`` will be (named ``node_name``), and keep it.

        A process that will make its nodes later (a warm node process, before its first trial)
        has the domain learn them now, while it waits: the first trial's endpoints are then
        made on nodes the domain knows, as every later trial's are.
        """
        args = list(cli_args)
        self.release(self.make(name, args, lambda: Node(
            node_name, cli_args=args, start_parameter_services=False,
            enable_logger_service=False, **node_options)))  # type: ignore[arg-type]

    def release(self, node: Node) -> None:
        """Destroy ``node`` as ``destroy_node`` does, keeping its rcl node for the next one."""
        made = self._made.pop(node, None)
        if made is None:  # not made by ``make``: its parameter files may be in its rcl node
            node.destroy_node()
            return
        name, args = made
        handle = node.handle
        node._Node__node = _Held(handle)  # type: ignore[attr-defined]
        try:
            node.destroy_node()
            machine = getattr(node, '_state_machine', None)
            if machine is not None:  # a lifecycle node's: its services, transition events
                machine.destroy_when_not_in_use()
        except BaseException:
            handle.destroy_when_not_in_use()
            raise
        old = self._handles.pop(name, None)
        if old is not None:
            old[0].destroy_when_not_in_use()
        self._handles[name] = (handle, args)

    def destroy(self) -> None:
        """Destroy every kept rcl node (the warm graph ends)."""
        handles, self._handles = self._handles, {}
        for handle, _ in handles.values():
            handle.destroy_when_not_in_use()


def node_options(cli_args: Sequence[str], name: str) -> tuple[list[str], list[Parameter]]:
    """
    Return the ``cli_args`` and ``parameter_overrides`` a node made by ``KeptNodes.make`` takes.

    The parameter files of ``cli_args`` are read here (as rcl reads them, for node ``name`` in
    the namespace this process's and ``cli_args``' ROS arguments give it) and given as
    overrides; the rest of ``cli_args`` stays. So the rcl node holds no
    parameter file of its own and the next node made on it gets its files alone.
    """
    files, rest = parameter_files(cli_args)
    return rest, read_parameter_files(files, name, namespace_of(sys.argv, cli_args))
