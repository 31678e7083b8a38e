# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""ament_pep257 on the repository, as `ros2 pkg create --build-type ament_python` sets it up."""

from ament_pep257.main import main
from lint_scope import linted_paths, pending_paths
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(capsys):
    rc = main(argv=[*linted_paths(), '--exclude', *pending_paths()])
    assert rc == 0, 'Found code style errors / warnings:\n' + capsys.readouterr().err
