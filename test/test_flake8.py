# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""ament_flake8 on the repository, as `ros2 pkg create --build-type ament_python` sets it up."""

from ament_flake8.main import main_with_errors
from lint_scope import linted_paths, pending_paths
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch, tmp_path):
    # ament_flake8 walks its working directory for AMENT_IGNORE markers: an empty one, not the
    # repository's .venv; the paths to check are given.
    monkeypatch.chdir(tmp_path)
    rc, errors = main_with_errors(argv=[*linted_paths(), '--exclude', *pending_paths()])
    assert rc == 0, \
        f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
