# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""ament_flake8 on the repository, as `ros2 pkg create --build-type ament_python` sets it up."""

import subprocess
import sys

from lint_scope import linted_paths, pending_paths
import pytest

RUN = """
import sys
from ament_flake8.main import main_with_errors
rc, errors = main_with_errors(argv=sys.argv[1:])
print('\\n'.join(errors))
sys.exit(rc)
"""


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(tmp_path):
    # In a process of its own: flake8 forks workers, and a fork of this process (whose earlier
    # tests started DDS threads) can deadlock on a lock one of them held. ament_flake8 walks its
    # working directory for AMENT_IGNORE markers: an empty one, not the repository's .venv.
    result = subprocess.run(
        [sys.executable, '-c', RUN, *linted_paths(), '--exclude', *pending_paths()],
        cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, \
        f'ament_flake8 found code style errors / warnings:\n{result.stdout}{result.stderr}'
