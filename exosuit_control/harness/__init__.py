# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The harness around the controller (no ROS): the plant's step and the offline closed loop.

Between the pure control layer (``exosuit_control.control``) and the ROS plumbing
(``exosuit_control.ros``): it may import control and the plant's physics (``exosuit_sim``),
control may not import it. ``stepper.PlantStepper`` is the one plant step that ``arm_plant``
and ``offline.run_loop`` both drive.
"""
