# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The one registry of nodes (``exosuit_control.params.registry``) against what names the nodes.

setup.py's entry points, each node module's ``main`` and class, the tables and typed
parameters, the graph's node list as the deployments, ``exosuit_suit``, the console and the
launch file use it: each is derived from the registry or checked here against it. (README's
table of nodes and docs/parameters.md are generated from it: ``generate_docs.py --check``.)
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
from pathlib import Path

from exosuit_control.params import typed
from exosuit_control.params.registry import GRAPH, NODES, SHORT_NAMES, TABLES
from exosuit_control.params.table import field_names
from importgraph import imports, module_path
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _console_scripts() -> list[str]:
    """Return setup.py's console_scripts entries written out as strings (not the tools')."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    scripts = next(k.value for node in ast.walk(tree) if isinstance(node, ast.Call)
                   for k in node.keywords if k.arg == 'entry_points')
    assert isinstance(scripts, ast.Dict)
    (entries,) = [v for key, v in zip(scripts.keys, scripts.values)
                  if isinstance(key, ast.Constant) and key.value == 'console_scripts']
    assert isinstance(entries, ast.List)
    return [e.value for e in entries.elts if isinstance(e, ast.Constant)]


def test_setup_py_has_one_entry_point_per_registered_executable():
    assert _console_scripts() == [f'{n.name} = {n.module}:main' for n in NODES]


@pytest.mark.parametrize('spec', NODES, ids=[n.name for n in NODES])
def test_each_registered_module_has_its_main_class_table_and_typed_parameters(spec):
    tree = ast.parse(module_path(spec.module).read_text())
    defined = {node.name for node in tree.body
               if isinstance(node, (ast.FunctionDef, ast.ClassDef))}
    assert 'main' in defined
    if spec.node_class:
        assert spec.node_class in defined
    if not spec.table:
        assert spec.typed_class == '' and not spec.graph
        return
    # The module declares the table the registry names (imported from its params module) ...
    source = next(m for m in imports(spec.module)
                  if m.startswith('exosuit_control.params.')
                  and getattr(importlib.import_module(m), 'PARAMETERS', None) is spec.table)
    assert source == f'exosuit_control.params.{spec.name.removeprefix("exosuit_")}', source
    # ... and reads it through the typed dataclass generated from it, one field per row.
    cls = getattr(typed, spec.typed_class)
    assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen
    assert [f.name for f in dataclasses.fields(cls)] == list(field_names(spec.table).values())
    assert spec.typed_class in {alias.name for node in tree.body
                                if isinstance(node, ast.ImportFrom)
                                and node.module == 'exosuit_control.params.typed'
                                for alias in node.names}


def test_the_graph_is_the_four_nodes_and_their_short_names():
    assert GRAPH == ('arm_plant', 'agc_controller', 'cable_transmission', 'metabolic_monitor')
    assert set(SHORT_NAMES.values()) == set(GRAPH)
    assert set(TABLES) == {n.name for n in NODES if n.table}


def test_the_deployments_the_suit_and_the_console_take_the_registry_graph():
    from exosuit_control.console.bridge import GRAPH_NODES
    from exosuit_control.ros.nodes import suit
    from exosuit_control.ros.nodes.registry import node_class, NODE_CLASSES
    from exosuit_control.trials.deployment import NODES as DEPLOYED
    from exosuit_control.trials.deployment import parse_deployment

    assert DEPLOYED == GRAPH == GRAPH_NODES
    assert tuple(NODE_CLASSES) == GRAPH
    assert parse_deployment('one') == (GRAPH,)
    assert suit._node_list('plant,cable') == ['arm_plant', 'cable_transmission']
    for spec in NODES:
        if spec.node_class:  # the recorder too: an in-process trial makes it by name
            assert node_class(spec.name).__name__ == spec.node_class
