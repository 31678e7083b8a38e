# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The layers, checked on the import graph the source really has (``importgraph``).

* One folder, one layer: no module imports (not even inside a function) a module of a folder
  above its own in ``importgraph.LAYERS``, and every folder with a module is in that list, so a
  new file or folder cannot slip past: no arrow runs back up (the last ones, the nodes'
  ROS-free bag and delivery code in trials/, moved to ``data``, issue 20). The checker itself
  is checked on a made-up tree.
* ``exosuit_sim`` (the plant's physics: arm, human, reference, cable, muscles, metabolics),
  ``exosuit_control.control`` (laws, estimators, drive, motor guard, gates, the nodes'
  decisions), ``exosuit_control.harness`` (the plant's step and the offline loop, between
  control and ROS) and ``exosuit_control.params`` (every node's parameter table) are pure: no
  ROS package, not even imported inside a function; ``arm_plant``
  and the offline loop both take their plant step from ``harness.stepper``.
* The plant's physics depends on nothing of the control side; pure control on nothing of the
  ROS plumbing or the trial tooling.
* ``exosuit-report`` loads no rclpy (it rebuilds results from bags alone).
* No module imports a command-line module (one that defines ``main``) — for a constant, a type
  or a helper — but for the node modules: ``ros.nodes.suit`` (it builds the nodes) may import
  those. The nodes' parameter tables are ROS-free (``exosuit_control.params``), below ``ros/``.
"""

from __future__ import annotations

import ast
from pathlib import Path

from importgraph import (
    ImportGraph,
    imports,
    LAYERS,
    module_path,
    modules,
    PACKAGES,
    PROJECT,
    reaches,
    ROS,
)
import pytest

PURE_LAYERS = [*modules('exosuit_sim'), *modules('exosuit_control.control'),
               *modules('exosuit_control.harness'), *modules('exosuit_control.params')]
EVERY_MODULE = [m for package in PACKAGES for m in modules(package)]


def _defines_main(module: str) -> bool:
    tree = ast.parse(module_path(module).read_text())
    return any(isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == 'main'
               for node in tree.body)


COMMAND_LINE_MODULES = [m for m in EVERY_MODULE if _defines_main(m)]
NODE_MODULES = [m for m in COMMAND_LINE_MODULES if m.startswith('exosuit_control.ros.nodes.')
                and m != 'exosuit_control.ros.nodes.suit']
MAY_IMPORT = {
    'exosuit_control.ros.nodes.suit': NODE_MODULES,  # it builds node classes
}


@pytest.mark.parametrize('module', PURE_LAYERS)
def test_pure_layers_import_no_ros(module):
    chain = reaches(module, ROS, lazy=True)
    assert chain is None, ' -> '.join(chain)


@pytest.mark.parametrize('module', modules('exosuit_sim'))
def test_the_plant_physics_needs_nothing_of_the_control_side(module):
    chain = reaches(module, ('exosuit_control',), lazy=True)
    assert chain is None, ' -> '.join(chain)


@pytest.mark.parametrize('module', modules('exosuit_control.control'))
def test_pure_control_needs_no_plumbing_and_no_tooling(module):
    chain = reaches(module, ('exosuit_control.ros', 'exosuit_control.trials'), lazy=True)
    assert chain is None, ' -> '.join(chain)


def test_both_plant_drivers_take_their_step_from_the_harness():
    """``arm_plant`` and the offline loop import the one stepper (no second copy of it)."""
    assert modules('exosuit_control.harness')  # the layer is not empty
    for driver in ('exosuit_control.ros.nodes.arm_plant', 'exosuit_control.harness.offline'):
        assert 'exosuit_control.harness.stepper' in imports(driver), driver


@pytest.mark.parametrize('module', ['exosuit_control.params.registry',
                                    'exosuit_control.trials.config'])
def test_the_command_lines_parameter_checks_load_no_ros(module):
    """The tooling checks node parameters against the tables before any node (or rclpy)."""
    chain = reaches(module, ROS, lazy=True)
    assert chain is None, ' -> '.join(chain)


def test_the_report_loads_no_rclpy():
    chain = reaches('exosuit_control.trials.report', ('rclpy',))
    assert chain is None, ' -> '.join(chain)


@pytest.mark.parametrize('module', EVERY_MODULE)
def test_no_module_imports_a_command_line_module(module):
    allowed = MAY_IMPORT.get(module, ())
    found = [m for m in imports(module, lazy=True)
             if m in COMMAND_LINE_MODULES and m != module and m not in allowed]
    assert not found, f'{module} imports {", ".join(found)}'


def test_the_checker_finds_the_command_line_modules():
    for cli in ('exosuit_control.trials.trial', 'exosuit_control.trials.sweep',
                'exosuit_control.trials.replay', 'exosuit_control.trials.report',
                'exosuit_control.ros.nodes.suit', 'exosuit_control.ros.nodes.agc_controller'):
        assert cli in COMMAND_LINE_MODULES, cli
    assert 'exosuit_control.trials.cli' not in COMMAND_LINE_MODULES  # shared, has no main
    # ... and sees imports, including one made inside a function.
    assert 'exosuit_control.ros.nodes.registry' in imports('exosuit_control.trials.live',
                                                           lazy=True)


def test_the_checker_sees_a_violation():
    """The graph is real: the nodes reach rclpy, the trial tooling reaches the nodes."""
    assert reaches('exosuit_control.ros.nodes.agc_controller', ('rclpy',)) is not None
    assert reaches('exosuit_control.trials.trial', ROS, lazy=True) is not None


def test_every_folder_is_a_layer():
    assert len(set(LAYERS)) == len(LAYERS), LAYERS
    assert PROJECT.unplaced_folders(LAYERS) == [], 'add the folder to importgraph.LAYERS'


def test_no_module_imports_a_higher_folder():
    upward = sorted(PROJECT.upward_imports(LAYERS))
    assert not upward, 'imports of a higher layer: ' + ', '.join(f'{a} -> {b}' for a, b in upward)


def _tree(root: Path, files: dict[str, str]) -> ImportGraph:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return ImportGraph(root, ('pkg',))


CLEAN = {
    'pkg/__init__.py': '',
    'pkg/low/__init__.py': '',
    'pkg/low/a.py': 'import json\n',
    'pkg/high/__init__.py': '',
    'pkg/high/b.py': 'from pkg.low import a\nfrom ..low.a import json\n',
}
SYNTHETIC_LAYERS = ('pkg', 'pkg/low', 'pkg/middle', 'pkg/high')  # pkg/middle: none there


def test_the_checker_passes_a_clean_tree(tmp_path):
    graph = _tree(tmp_path, CLEAN)
    assert graph.upward_imports(SYNTHETIC_LAYERS) == []
    assert graph.unplaced_folders(SYNTHETIC_LAYERS) == []


@pytest.mark.parametrize('text', [
    'from pkg.high import b\n',
    'import pkg.high.b\n',
    'from ..high import b\n',
    'def later():\n    from pkg.high.b import a\n',  # lazily, inside a function
])
def test_the_checker_reports_a_lower_folder_importing_a_higher_one(tmp_path, text):
    graph = _tree(tmp_path, {**CLEAN, 'pkg/low/a.py': text})
    found = graph.upward_imports(SYNTHETIC_LAYERS)
    # `from pkg.high import b` runs pkg/high/__init__.py too: that is in the higher folder.
    assert ('pkg.low.a', 'pkg.high.b') in found, found
    assert set(found) <= {('pkg.low.a', 'pkg.high.b'), ('pkg.low.a', 'pkg.high')}, found


def test_an_import_for_the_type_checker_is_not_loaded_but_still_a_layer_arrow(tmp_path):
    text = ('from typing import TYPE_CHECKING\nimport typing\n\nif TYPE_CHECKING:\n'
            '    from pkg.high import b\nelse:\n    import csv\n'
            'if typing.TYPE_CHECKING:\n    import pkg.high.b\n')
    graph = _tree(tmp_path, {**CLEAN, 'pkg/low/a.py': text})
    assert graph.imports('pkg.low.a') == ('typing', 'csv')
    assert graph.reaches('pkg.low.a', ('pkg.high',)) is None
    assert graph.reaches('pkg.low.a', ('pkg.high',), lazy=True) is not None
    assert ('pkg.low.a', 'pkg.high.b') in graph.upward_imports(SYNTHETIC_LAYERS)


def test_the_checker_reports_a_folder_without_a_layer(tmp_path):
    graph = _tree(tmp_path, {**CLEAN, 'pkg/new/__init__.py': '', 'pkg/new/c.py': ''})
    assert graph.unplaced_folders(SYNTHETIC_LAYERS) == ['pkg/new']
