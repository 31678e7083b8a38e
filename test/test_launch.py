# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
launch/exosuit.launch.py against a minimal stand-in for ``launch`` and ``launch_ros``.

Neither is on the package index, so this runs the file's own logic with stand-ins that record
what it asks for: the arguments it declares, and for each combination of them the processes
(executable, node name, namespace, ``--nodes``) and parameters it would start, checked against
the package's entry points, installed configs and the nodes' parameter tables. What it cannot
check: ``launch``'s own handling of these actions (substitution, the parameter files launch_ros
writes, process start and stop) — that needs a full ROS install: ``ros2 launch exosuit_control
exosuit.launch.py``, by hand.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
import sys
import types

from exosuit_control.params.registry import TABLES
import pytest

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILE = ROOT / 'launch' / 'exosuit.launch.py'


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Configuration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


@pytest.fixture
def launch_file(monkeypatch, tmp_path):
    """
    Import the launch file's module with the stand-ins.

    Its share directory is the source tree (config/ as installed).
    """
    stand_ins = {
        'launch': {'LaunchDescription': _Recorded},
        'launch.actions': {'DeclareLaunchArgument': _Recorded, 'OpaqueFunction': _Recorded},
        'launch.substitutions': {'LaunchConfiguration': _Configuration},
        'launch_ros': {},
        'launch_ros.actions': {'Node': _Recorded},
    }
    for name, attributes in stand_ins.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    import ament_index_python.packages as index
    monkeypatch.setattr(index, 'get_package_share_directory', lambda package: str(ROOT))
    spec = importlib.util.spec_from_file_location('exosuit_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _processes(module, **arguments):
    description = module.generate_launch_description()
    declared = {a.args[0]: a.kwargs['default_value'] for a in description.args[0]
                if 'default_value' in a.kwargs}
    (opaque,) = [a for a in description.args[0] if 'function' in a.kwargs]
    return declared, opaque.kwargs['function']({**declared, **arguments})


def _entry_points() -> set[str]:
    text = (ROOT / 'setup.py').read_text()
    return {line.split('=')[0].strip().strip("'") for line in text.splitlines()
            if ' = exosuit_control.' in line}


def test_it_declares_the_arguments_with_defaults(launch_file):
    declared, _ = _processes(launch_file)
    assert declared == {'namespace': '', 'controller': 'agc', 'payload': '0.0',
                        'timing': 'realtime', 'deployment': 'separate',
                        'plant_model': 'rigid_1dof'}


@pytest.mark.parametrize('deployment, processes', [
    ('separate', [('arm_plant',), ('agc_controller',), ('cable_transmission',),
                  ('metabolic_monitor',)]),
    ('board', [('arm_plant',), ('agc_controller', 'cable_transmission'),
               ('metabolic_monitor',)]),
    ('one', [('arm_plant', 'agc_controller', 'cable_transmission', 'metabolic_monitor')]),
])
def test_each_process_starts_what_the_trial_starts_with_valid_parameters(
        launch_file, deployment, processes):
    _, nodes = _processes(launch_file, namespace='/left_arm', controller='gc', payload='3',
                          timing='lockstep', deployment=deployment, plant_model='opensim_arm26')
    got = []
    for node in nodes:
        kw = node.kwargs
        assert kw['package'] == 'exosuit_control' and kw['namespace'] == '/left_arm'
        assert kw['executable'] in _entry_points()
        if kw['executable'] == 'exosuit_suit':
            assert kw['name'] is None  # a __node remap would rename every node of it
            group = tuple(kw['arguments'][1].split(','))
        else:
            assert kw['name'] == kw['executable'] and not kw['arguments']
            group = (kw['executable'],)
        got.append(group)
        *files, overrides = kw['parameters']
        assert files == [str(ROOT / 'config' / f'{name}.yaml') for name in group]
        assert all(Path(f).is_file() for f in files)
        # Every override is a parameter of some node of the process, with a value it takes.
        rows = {p.name: p for name in group for p in TABLES[name]}
        for key, value in overrides.items():
            assert key in rows, key
            assert rows[key].check(value) is None, (key, value)
    assert got == processes
    everything = {k: v for n in nodes for k, v in n.kwargs['parameters'][-1].items()}
    assert everything['mode'] == 'gc' and everything['payload_mass'] == 3.0
    assert everything['gc.payload_mass'] == 3.0 and everything['timing'] == 'lockstep'
    assert everything['plant.model'] == 'opensim_arm26'


def test_a_bad_deployment_is_refused_with_the_trial_reason(launch_file):
    with pytest.raises(ValueError, match='leaves out'):
        _processes(launch_file, deployment='plant,controller')


def test_setup_installs_the_launch_file():
    assert "glob('launch/*.launch.py')" in (ROOT / 'setup.py').read_text()


def test_the_launch_file_sets_every_graph_node_and_only_those(launch_file):
    from exosuit_control.params.registry import GRAPH

    assert tuple(launch_file.node_overrides('agc', 2.0, 'lockstep')) == GRAPH
