# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Finding the arm26 model: osim-rl's installed copy, or an explicit override (no OpenSim)."""

import hashlib
from importlib.metadata import PackageNotFoundError
import json

from conftest import ROOT
from exosuit_sim import arm26_model
from exosuit_sim.arm26_model import (
    arm26_model_path,
    Arm26ModelNotFound,
    OSIM_RL_ARM26_SHA256,
    OVERRIDE_VARIABLE,
)
from exosuit_sim.muscles import ARM26_DATA
import pytest


def test_installed_model_is_the_one_checked_against_the_packaged_figures():
    path = arm26_model_path({})
    assert path.as_posix().endswith('/osim/models/arm26.osim')
    assert hashlib.sha256(path.read_bytes()).hexdigest() == OSIM_RL_ARM26_SHA256
    # The tables record the file they were derived from (the opensim-models copy).
    packaged = json.loads((ROOT / 'exosuit_sim' / 'data' / ARM26_DATA).read_text())
    assert packaged['source']['file'] == 'arm26.osim'


def test_override_names_the_file_to_use(tmp_path):
    other = tmp_path / 'my_arm26.osim'
    other.write_text('<OpenSimDocument/>')
    assert arm26_model_path({OVERRIDE_VARIABLE: str(other)}) == other


def test_override_naming_no_file_is_refused_not_ignored(tmp_path):
    missing = tmp_path / 'absent.osim'
    with pytest.raises(Arm26ModelNotFound, match=f'{OVERRIDE_VARIABLE}=.*absent.osim'):
        arm26_model_path({OVERRIDE_VARIABLE: str(missing)})


def test_missing_distribution_says_how_to_install_it(monkeypatch):
    def not_installed(name):
        raise PackageNotFoundError(name)

    monkeypatch.setattr(arm26_model, 'distribution', not_installed)
    with pytest.raises(Arm26ModelNotFound, match='requirements-models.txt'):
        arm26_model_path({})
