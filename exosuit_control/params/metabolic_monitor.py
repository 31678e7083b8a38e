# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""metabolic_monitor's parameters: the energy model and its publishing."""

from __future__ import annotations

from exosuit_control.params.table import Param
from exosuit_sim.energy import DEFAULT_BODY_MASS, MODELS
from exosuit_sim.metabolics import ARM26_MINIMUM_ACTIVATION

PARAMETERS = (
    Param('model', 'umberger2010', 'Metabolic energy model: the six-muscle arm26 model with '
          'Umberger 2010 or Bhargava 2004 heat rates, or the first, joint-level lumped model',
          choices=MODELS),
    Param('body_mass', DEFAULT_BODY_MASS, "Mass the basal rate applies to (arm26's arm, "
          'without payload: a held load does not raise the basal rate)', 'kg', 0.0, 300.0),
    Param('minimum_activation', ARM26_MINIMUM_ACTIVATION, 'Lower bound of every muscle '
          'activation in the load sharing (arm26: 0.01)', '', 0.0, 0.5),
    Param('publish_rate_hz', 0.0, 'Publish rate; 0 publishes every sample (lockstep)', 'Hz',
          0.0, 10000.0, live=True),
    Param('max_stamp_jump', 1.0, 'A sample stamped more than this after the newest is refused '
          'unless the next one continues from it (a restart, or samples lost)', 's', 1e-3,
          3600.0),
)
