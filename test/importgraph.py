# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The project's import graph, read from the source (``ast``), never from a hand-kept list.

``imports(module)`` is what a module imports: at load time only (statements in the module's
body, also under ``if``/``try``), or everything (``lazy=True``: imports inside functions too).
``reaches(module, prefixes)`` follows the project's own modules transitively and returns the
first chain that ends in a module starting with one of ``prefixes``.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('exosuit_control', 'exosuit_sim')
ROS = ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'sensor_msgs',
       'geometry_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'lifecycle_msgs', 'std_srvs',
       'rosidl', 'rpyutils', 'ament_index_python', 'launch')
"""Top-level names of ROS packages (the ROS 2 wheels'); a pure module imports none of them."""


def module_path(module: str) -> Path | None:
    base = ROOT / module.replace('.', '/')
    for candidate in (base.with_suffix('.py'), base / '__init__.py'):
        if candidate.is_file():
            return candidate
    return None


def modules(package: str) -> list[str]:
    """Every module of ``package`` (a dotted name), its subpackages included."""
    root = ROOT / package.replace('.', '/')
    found = []
    for path in sorted(root.rglob('*.py')):
        parts = path.relative_to(ROOT).with_suffix('').parts
        found.append('.'.join(parts[:-1] if parts[-1] == '__init__' else parts))
    return found


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ''
    is_package = module_path(module) is not None and module_path(module).name == '__init__.py'
    parts = module.split('.')[:len(module.split('.')) - node.level + (1 if is_package else 0)]
    return '.'.join([*parts, *([node.module] if node.module else [])])


@cache
def imports(module: str, lazy: bool = False) -> tuple[str, ...]:
    path = module_path(module)
    if path is None:
        return ()
    tree = ast.parse(path.read_text(), str(path))
    nodes = ast.walk(tree) if lazy else _load_time(tree.body)
    found: list[str] = []
    for node in nodes:
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, node)
            found.append(base)
            # `from package import module` imports the module too.
            found += [f'{base}.{alias.name}' for alias in node.names
                      if module_path(f'{base}.{alias.name}') is not None]
    return tuple(dict.fromkeys(found))


def _load_time(body: list[ast.stmt]):
    for stmt in body:
        if isinstance(stmt, (ast.Import, ast.ImportFrom)):
            yield stmt
        elif isinstance(stmt, (ast.If, ast.Try)):
            yield from _load_time(stmt.body)
            yield from _load_time(getattr(stmt, 'orelse', []))
            for handler in getattr(stmt, 'handlers', []):
                yield from _load_time(handler.body)
            yield from _load_time(getattr(stmt, 'finalbody', []))


def _parents(module: str) -> list[str]:
    """Return the parent packages: importing a.b.c runs a/__init__ and a/b/__init__ first."""
    parts = module.split('.')
    return ['.'.join(parts[:i]) for i in range(1, len(parts))]


def reaches(module: str, prefixes: tuple[str, ...], lazy: bool = False) -> list[str] | None:
    """Return the first import chain from ``module`` to a module under ``prefixes``, or None."""
    seen: set[str] = set()
    stack: list[list[str]] = [[module]]
    while stack:
        chain = stack.pop()
        for name in imports(chain[-1], lazy):
            if name.split('.')[0] in prefixes or name in prefixes:
                return [*chain, name]
            for step in (*_parents(name), name):
                if step.split('.')[0] in PACKAGES and step not in seen:
                    seen.add(step)
                    stack.append([*chain, step])
    return None


def pure_modules() -> list[str]:
    """Every module of the project that imports no ROS package, not even lazily."""
    return [m for package in PACKAGES for m in modules(package) if reaches(m, ROS, lazy=True)
            is None]
