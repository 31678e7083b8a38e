# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Code quality gates that CI enforces: ruff, strict mypy, the Any ceiling, generated docs."""

import ast
import configparser
from pathlib import Path
import re
import subprocess
import sys
import tomllib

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


PACKAGES = ('exosuit_control', 'exosuit_sim')


def test_mypy_strict_on_the_whole_package():
    """
    Check strict typing on both packages, with mypy.ini's configuration only.

    The strictness lives in mypy.ini (``strict = True``), not on this command line, so that
    ``mypy`` run by hand checks what CI checks; the test fails if mypy.ini stops saying so.
    """
    config = configparser.ConfigParser()
    config.read(ROOT / 'mypy.ini')
    assert config.getboolean('mypy', 'strict', fallback=False), 'mypy.ini must set strict = True'
    run(sys.executable, '-m', 'mypy', *PACKAGES)


ANY_CEILING = 138
"""Explicit ``Any`` in the package's annotations, aliases and casts: at most this many. It only
goes down: type the code (TypedDicts, dataclasses, Protocols, ``object``) rather than raise it;
``Any`` is for the rclpy boundary (message and service types, which ship no stubs)."""


def _any_nodes(tree: ast.AST) -> int:
    """Count the references to ``Any`` (``Any`` or ``typing.Any``) in a tree, imports aside."""
    count = 0
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id == 'Any':
            count += 1
        elif isinstance(node, ast.Attribute) and node.attr == 'Any':
            count += 1
        elif isinstance(node, (ast.arg, ast.AnnAssign, ast.FunctionDef, ast.AsyncFunctionDef)):
            # A quoted annotation ('dict[str, Any]') is a string: parse it.
            annotation = node.returns if isinstance(
                node, (ast.FunctionDef, ast.AsyncFunctionDef)) else node.annotation
            if isinstance(annotation, ast.Constant) and isinstance(annotation.value, str):
                count += _any_nodes(ast.parse(annotation.value, mode='eval'))
    return count


def explicit_any(source: str) -> int:
    """Return how many times the module ``source`` names ``typing.Any`` outside its imports."""
    return _any_nodes(ast.parse(source))


def any_by_file() -> dict[str, int]:
    """Return the explicit ``Any`` count of each module of the package that has one."""
    counts = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob('*.py')):
            count = explicit_any(path.read_text())
            if count:
                counts[str(path.relative_to(ROOT))] = count
    return counts


def test_the_any_counter_counts_annotations_aliases_and_casts():
    source = """
import typing
from typing import Any, cast

Row = dict[str, Any]


def f(x: Any, *args: Any, **kwargs: 'list[Any]') -> typing.Any:
    y: 'Any' = cast(Any, x)
    return y


class C:
    value: Any = None
"""
    # x, *args, **kwargs' string, the return, y's string, the cast, the alias, the attribute.
    assert explicit_any(source) == 8
    assert explicit_any('from typing import Any\n\nx: int = 1\n') == 0


def test_explicit_any_stays_under_a_ceiling_that_only_goes_down():
    counts = any_by_file()
    total = sum(counts.values())
    worst = ', '.join(f'{path} {n}' for path, n in
                      sorted(counts.items(), key=lambda item: -item[1])[:8])
    assert total <= ANY_CEILING, (
        f'{total} explicit Any in the package, more than the ceiling of {ANY_CEILING}: give '
        f'the new code real types (most: {worst})')
    assert total == ANY_CEILING, (
        f'{total} explicit Any in the package, fewer than the ceiling: lower ANY_CEILING in '
        f'test/test_lint.py to {total}')


def python_versions() -> dict[str, str]:
    """Return the Python version each configuration names (mypy, ruff's target, setup.py)."""
    mypy = configparser.ConfigParser()
    mypy.read(ROOT / 'mypy.ini')
    ruff = tomllib.loads((ROOT / 'ruff.toml').read_text())['target-version']
    setup = next(node for node in ast.walk(ast.parse((ROOT / 'setup.py').read_text()))
                 if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'setup')
    keywords = {k.arg: ast.literal_eval(k.value) for k in setup.keywords
                if k.arg in ('python_requires', 'classifiers')}
    minors = [c.rsplit(' :: ', 1)[1] for c in keywords.get('classifiers', ())
              if re.fullmatch(r'Programming Language :: Python :: 3\.\d+', c)]
    return {
        'mypy.ini python_version': mypy['mypy']['python_version'],
        'ruff.toml target-version': re.sub(r'^py3', '3.', ruff),
        'setup.py python_requires': keywords['python_requires'].removeprefix('>='),
        **{f'setup.py classifier {i}': minor for i, minor in enumerate(minors)},
    }


def test_one_python_version_across_mypy_ruff_and_setup():
    versions = python_versions()
    assert 'setup.py classifier 0' in versions, versions
    assert len(set(versions.values())) == 1, versions
    # ... and it is the interpreter's, or older (the venv: 3.11; ROS Jazzy's system: 3.12).
    major, minor = map(int, versions['mypy.ini python_version'].split('.'))
    assert sys.version_info[:2] >= (major, minor), versions


def test_config_files_and_readme_tables_are_generated_from_the_parameter_tables():
    run(sys.executable, 'tools/generate_docs.py', '--check')
