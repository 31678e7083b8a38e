# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""What the ROS lint tests (test_flake8, test_pep257, test_copyright) check, and what not yet."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Every Python source of the repository: the two packages, the tests, the tools, the benchmarks,
# the launch file and setup.py.
LINTED = ['exosuit_control', 'exosuit_sim', 'test', 'tools', 'bench', 'launch', 'setup.py']

# Files the linters skip for now (while a branch that edits them is being merged, say): empty
# since the lint pass of issue 12 was merged, and it should stay so.
PENDING: list[str] = []


def pending_paths() -> list[str]:
    """
    Return the absolute paths of the PENDING Python files, each checked to exist.

    A pending file that was renamed or removed must leave the list, not hide its successor.
    """
    missing = [name for name in PENDING if not (ROOT / name).is_file()]
    assert not missing, f'lint_scope.PENDING names files that do not exist: {missing}'
    return [str(ROOT / name) for name in PENDING]


def linted_paths() -> list[str]:
    """Return the absolute paths of the LINTED directories and files."""
    return [str(ROOT / name) for name in LINTED]


def python_files() -> list[Path]:
    """
    Return every Python file under LINTED but not PENDING.

    Directories starting with '.' or '_' (caches) are skipped, as ament's linters skip them.
    """
    pending = set(pending_paths())
    files = []
    for name in LINTED:
        path = ROOT / name
        candidates = [path] if path.is_file() else sorted(path.rglob('*.py'))
        files += [p for p in candidates
                  if str(p) not in pending
                  and not any(part[0] in '._' for part in p.relative_to(ROOT).parts[:-1])]
    return files
