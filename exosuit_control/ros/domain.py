# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Is a ROS domain the trial's own? Another graph on it, seen from the ROS graph.

A trial picks a domain no other trial of this project holds (``trials.graph.isolated_domain``,
by lock files), but other ROS users on the host do not take those locks: a second exosuit graph,
or anything publishing on the trial's topics, on the same domain makes the safety chain hold
zero torque (rival publishers) and a lockstep trial wait for commands that never come. So:

* before the trial, a short probe (``trials.graph.probe_domain``): a domain with any ROS node on
  it (``visible_nodes``) is not empty;
* during the trial, a watch (``foreign_graph``): more than one publisher on one of its topics
  is another graph (the publishers' nodes named); the trial fails with that reason instead of
  timing out.

Nodes whose name starts with an underscore (hidden: the ``ros2`` daemon, ``ros2 topic echo``)
and nodes that only read (a person watching with ``ros2 topic echo``, rqt) change nothing of the
trial and are not counted.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any, Protocol


class GraphView(Protocol):
    """What the checks read of the ROS graph (an rclpy ``Node`` has it)."""

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]: ...

    def count_publishers(self, topic_name: str) -> int: ...

    def get_publishers_info_by_topic(self, topic_name: str) -> list[Any]: ...


def _full(namespace: str, name: str) -> str:
    return f'{namespace.rstrip("/")}/{name}' if namespace not in ('', '/') else f'/{name}'


def visible_nodes(graph: GraphView, leave_out: Iterable[str] = ()) -> list[str]:
    """Return the full names of the non-hidden nodes ``graph`` sees, but those in ``leave_out``."""
    skip = set(leave_out)
    return sorted(_full(ns, name) for name, ns in graph.get_node_names_and_namespaces()
                  if not name.startswith('_') and _full(ns, name) not in skip)


def foreign_graph(graph: GraphView, namespace: str, topics: Sequence[str],
                  own: int = 1) -> str | None:
    """
    Return why another graph shares the trial's domain, or None.

    ``topics``: the trial's topics (relative to its ``namespace``); ``own``: how many publishers
    of each the trial itself has (1 while it runs, 0 before it starts): more is someone else's.
    """
    # By the publishers on the trial's topics, not by node names: a destroyed in-process node
    # can stay in the graph by name a while (with nothing published), and it is publishers that
    # would disturb the trial. Their nodes' names say whose they are.
    problems = []
    for topic in topics:
        full = _full(namespace, topic.lstrip('/'))
        count = graph.count_publishers(full)
        if count > own:
            nodes = sorted({_full(i.node_namespace, i.node_name)
                            for i in graph.get_publishers_info_by_topic(full)})
            what = f'{count} publishers' if count > 1 else 'a publisher'
            problems.append(f'{what} on {full} (nodes {", ".join(nodes)})')
    if not problems:
        return None
    return 'another ROS graph shares this domain: ' + ', '.join(problems)
