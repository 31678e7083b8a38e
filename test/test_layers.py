"""The layers, checked on the import graph the source really has (``importgraph``).

* ``exosuit_sim`` (the plant's physics: arm, human, reference, cable, muscles, metabolics) and
  ``exosuit_control.control`` (laws, estimators, drive, motor guard, gates, the nodes'
  decisions) are pure: no ROS package, not even imported inside a function.
* The plant's physics depends on nothing of the control side; pure control on nothing of the
  ROS plumbing or the trial tooling.
* ``exosuit-report`` loads no rclpy (it rebuilds results from bags alone).
"""

from __future__ import annotations

from importgraph import modules, reaches, ROS
import pytest

PURE_LAYERS = [*modules('exosuit_sim'), *modules('exosuit_control.control')]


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


def test_the_report_loads_no_rclpy():
    chain = reaches('exosuit_control.trials.report', ('rclpy',))
    assert chain is None, ' -> '.join(chain)


def test_the_checker_sees_a_violation():
    """The graph is real: the nodes reach rclpy, the trial tooling reaches the nodes."""
    assert reaches('exosuit_control.ros.nodes.agc_controller', ('rclpy',)) is not None
    assert reaches('exosuit_control.trials.trial', ROS, lazy=True) is not None
