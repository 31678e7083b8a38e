# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""What the ROS lint tests (test_flake8, test_pep257, test_copyright) check, and what not yet."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Every Python source of the repository: the two packages, the tests, the tools, the benchmarks,
# the launch file and setup.py.
LINTED = ['exosuit_control', 'exosuit_sim', 'test', 'tools', 'bench', 'launch', 'setup.py']

# Being edited on other branches while the lint pass (issue 12) landed, so left as they were to
# spare the merges. THIS LIST MUST BE EMPTY BEFORE ISSUE 12 IS CALLED DONE: after merging those
# branches, fix the files (and any new file they bring, e.g. new console tools), then delete
# their lines here.
PENDING = [
    'exosuit_control/ros/nodes/cable_transmission.py',
    'exosuit_control/trials/live.py',
    'exosuit_control/trials/plots.py',
    'exosuit_control/trials/results.py',
    'exosuit_control/trials/trial.py',
    'setup.py',
    'test/test_faults.py',
    'tools/generate_docs.py',
    'tools/run_results.py',
]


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
