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

from importgraph import module_path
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


ANY_CEILING = 129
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


def _string_keyed_reads(path: Path, names: set[str]) -> list[str]:
    """Return ``line: text`` of every ``x['name']`` / ``x.get('name')`` read of a parameter."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        key = None
        if isinstance(node, ast.Subscript) and isinstance(node.ctx, ast.Load):
            key = node.slice
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == 'get' and node.args):
            key = node.args[0]
        if isinstance(key, ast.Constant) and key.value in names:
            found.append(f'{path.name}:{node.lineno}: {ast.unparse(node)}')
    return found


def test_nodes_read_their_parameters_typed_never_by_string_key():
    """
    A node reads ``self.params.payload_mass`` (typed, mypy-checked), not ``p['payload_mass']``.

    Checked on every node module (and the console's server): no subscript or ``.get`` whose key
    is the name of one of its parameters; the shared modules are checked against every table.
    """
    from exosuit_control.params.registry import NODES

    every = {p.name for n in NODES for p in n.table}
    modules = {module_path(n.module): {p.name for p in n.table} for n in NODES if n.table}
    shared = [ROOT / 'exosuit_control/ros/nodes/common.py',
              ROOT / 'exosuit_control/ros/nodes/runner.py']
    assert len(modules) == 7, modules  # six nodes and the console
    found = [read for path, names in modules.items() for read in _string_keyed_reads(path, names)]
    found += [read for path in shared for read in _string_keyed_reads(path, every)]
    assert not found, 'string-keyed parameter reads:\n' + '\n'.join(found)


def test_the_string_key_check_sees_a_read(tmp_path):
    node = tmp_path / 'node.py'
    node.write_text("p = {}\nx = p['payload_mass']\ny = p.get('payload_mass', 0.0)\n"
                    "p['payload_mass'] = 1.0\nz = p['rate_hz']\n")
    found = _string_keyed_reads(node, {'payload_mass'})
    assert [read.split(': ', 1)[1] for read in found] == [
        "p['payload_mass']", "p.get('payload_mass', 0.0)"], found


def _param_rows(path: Path) -> list[tuple[str, int, object, object]]:
    """
    Return (name, line, range, choices) of every ``Param(...)`` row written in ``path``.

    ``range`` is the (low, high) literals or None (a named range: ``*PAYLOAD_RANGE``);
    ``choices`` the literal tuple or None (a named list, e.g. ``TIMINGS``).
    """
    rows = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not (isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'Param'
                and node.args and isinstance(node.args[0], ast.Constant)):
            continue
        bounds = node.args[4:6]
        literal = (len(bounds) == 2 and not any(isinstance(b, ast.Starred) for b in bounds)
                   and all(isinstance(b, (ast.Constant, ast.UnaryOp)) for b in bounds))
        choices = next((k.value for k in node.keywords if k.arg == 'choices'), None)
        rows.append((node.args[0].value, node.lineno,
                     tuple(ast.literal_eval(b) for b in bounds) if literal else None,
                     ast.unparse(choices) if isinstance(choices, (ast.Tuple, ast.List))
                     else None))
    return rows


def test_every_limit_and_choice_list_is_written_once():
    """
    One quantity's limits are one named range; a choice list is always a named constant.

    Two rows of one quantity (the same last name part: ``payload_mass``, ``gc.payload_mass``)
    with the same literal bounds are one limit written twice: it is named in ``params.common``
    (``PAYLOAD_RANGE``) instead. A literal tuple of choices would be a second copy of a list the
    model already has (``MODES``, ``TIMINGS``, ...).
    """
    rows = [(path.name, *row) for path in sorted((ROOT / 'exosuit_control/params').glob('*.py'))
            for row in _param_rows(path)]
    assert len(rows) > 100, len(rows)  # the check reads the tables
    seen: dict[tuple[str, object], str] = {}
    twice = []
    for file, name, line, bounds, choices in rows:
        assert choices is None, f'{file}:{line}: {name} lists its choices inline: {choices}'
        if bounds is None:
            continue
        key = (name.rsplit('.', 1)[-1], bounds)
        if key in seen:
            twice.append(f'{file}:{line}: {name} {bounds}, as {seen[key]}')
        seen.setdefault(key, f'{file}:{line}')
    assert not twice, 'a limit written twice (name it in params.common):\n' + '\n'.join(twice)
