# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Code quality gates that CI enforces: ruff, mypy (strict on the pure modules), generated docs."""

from pathlib import Path
import subprocess
import sys

from importgraph import module_path, pure_modules
from lint_scope import PENDING

ROOT = Path(__file__).resolve().parents[1]


def run(*cmd):
    result = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff():
    pending = ['--extend-exclude', ','.join(PENDING)] if PENDING else []
    run(sys.executable, '-m', 'ruff', 'check', 'exosuit_control', 'exosuit_sim', 'test', 'tools',
        'bench', 'launch', 'setup.py', *pending)
    # The files still waiting for the lint pass (lint_scope.PENDING): every rule but the import
    # order, docstring, comprehension and builtin-shadowing rules that pass brought in.
    if PENDING:
        run(sys.executable, '-m', 'ruff', 'check', '--ignore', 'I,D,C4,A', *PENDING)


def test_mypy_strict_on_every_pure_module():
    """
    Check strict typing wherever the import graph finds no ROS.

    That is exosuit_sim, exosuit_control.control and the pure modules of the other layers (wire
    codec, bags, results, ...).
    """
    paths = [str(module_path(m).relative_to(ROOT)) for m in pure_modules()]
    assert 'exosuit_control/control/supervision.py' in paths and 'exosuit_sim/plant.py' in paths
    run(sys.executable, '-m', 'mypy', '--strict', *paths)


def test_mypy_on_everything():
    run(sys.executable, '-m', 'mypy', 'exosuit_control', 'exosuit_sim')


def test_config_files_and_readme_tables_are_generated_from_the_parameter_tables():
    run(sys.executable, 'tools/generate_docs.py', '--check')
