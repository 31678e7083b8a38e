# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Which of the graph's nodes share a process: deployment specs (no ROS).

A spec lists processes separated by ``,``, the nodes of one process joined by ``+``; nodes may
be named by their short names. On a real suit the controller and the cable drive sit on one
board, hence ``board``::

    separate  plant,controller,cable,monitor     four processes (the default)
    board     plant,controller+cable,monitor     controller and transmission share a process
    loop      plant+controller+cable,monitor     the whole control loop in one process
    one       plant+controller+cable+monitor     every node in one process
    in-process                                   every node inside the calling process

``in-process`` is only meaningful for a caller that hosts nodes itself (``exosuit-trial``).
"""

from __future__ import annotations

from exosuit_control.params.registry import GRAPH, SHORT_NAMES

NODES: tuple[str, ...] = GRAPH
"""The graph's four nodes (``params.registry``: the one list)."""
NAMED: dict[str, str] = {
    'separate': 'plant,controller,cable,monitor',
    'board': 'plant,controller+cable,monitor',
    'loop': 'plant+controller+cable,monitor',
    'one': 'plant+controller+cable+monitor',
}
IN_PROCESS = 'in-process'

Deployment = tuple[tuple[str, ...], ...]


def parse_deployment(spec: str, required: tuple[str, ...] = NODES) -> Deployment:
    """
    Return the processes of ``spec`` (a ``NAMED`` name or a ``,``/``+`` list), full node names.

    Every node of ``required`` must appear, and no node twice; raises ValueError otherwise.
    """
    text = NAMED.get(spec, spec)
    processes = []
    seen: list[str] = []
    for group in text.split(','):
        names = []
        for raw in group.split('+'):
            name = SHORT_NAMES.get(raw.strip(), raw.strip())
            if name not in NODES:
                raise ValueError(f'unknown node {raw.strip()!r} in deployment {spec!r}; '
                                 f'nodes: {", ".join((*NODES, *SHORT_NAMES))}')
            if name in seen:
                raise ValueError(f'{name} appears twice in deployment {spec!r}')
            seen.append(name)
            names.append(name)
        processes.append(tuple(names))
    missing = [n for n in required if n not in seen]
    if missing:
        raise ValueError(f'deployment {spec!r} leaves out {", ".join(missing)}')
    return tuple(processes)


def describe(deployment: Deployment) -> str:
    """``plant | controller+cable | monitor`` style text."""
    short = {full: short for short, full in SHORT_NAMES.items() if short != 'transmission'}
    return ' | '.join('+'.join(short[n] for n in group) for group in deployment)
