# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The project's import graph, read from the source (``ast``), never from a hand-kept list.

``imports(module)`` is what a module imports: at load time only (statements in the module's
body, also under ``if``/``try``, but not under ``if TYPE_CHECKING:``, which never runs), or
everything (``lazy=True``: imports inside functions and type-checking ones too).
``reaches(module, prefixes)`` follows the project's own modules transitively and returns the
first chain that ends in a module starting with one of ``prefixes``.

The layers are folders, in ``LAYERS`` order (lowest first): ``upward_imports`` lists every
import, lazy ones included, from a module in one folder of a module in a higher one, and
``unplaced_folders`` every folder holding a module that ``LAYERS`` does not place. Each works on
any source tree (``ImportGraph(root, packages)``): test_layers checks the checker on a made-up
one. The module-level functions read this project's tree.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('exosuit_control', 'exosuit_sim')
ROS = ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'sensor_msgs',
       'geometry_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'lifecycle_msgs', 'std_srvs',
       'rosidl', 'rpyutils', 'ament_index_python', 'launch')
"""Top-level names of ROS packages (the ROS 2 wheels'); a pure module imports none of them."""

LAYERS = (
    'exosuit_sim',                # the plant's physics
    'exosuit_control',            # the package's own __init__
    'exosuit_control/control',    # control laws, estimators, gates, the nodes' decisions
    'exosuit_control/harness',    # the simulation harness, ROS-free: the plant's step, the
                                  # offline loop
    'exosuit_control/data',       # bag layout and delivery bookkeeping, ROS-free
    'exosuit_control/params',     # every node's parameter table and typed parameters, ROS-free
    'exosuit_control/ros',        # conversions, QoS, parameters: the ROS plumbing
    'exosuit_control/ros/nodes',  # the nodes
    'exosuit_control/trials',     # trials, sweeps, reports: the tooling that runs the nodes
    'exosuit_control/console',    # the operator console
)
"""The folders of the package, lowest layer first: a module may import from its own folder and
from folders before it, never from one after it. A new folder goes into this list (one line)."""


class ImportGraph:
    """The imports of the modules under ``root``, of the top-level ``packages``."""

    def __init__(self, root: Path, packages: Sequence[str]) -> None:
        self.root, self.packages = root, tuple(packages)
        self._imports: dict[tuple[str, bool], tuple[str, ...]] = {}

    def module_path(self, module: str) -> Path | None:
        base = self.root / module.replace('.', '/')
        for candidate in (base.with_suffix('.py'), base / '__init__.py'):
            if candidate.is_file():
                return candidate
        return None

    def modules(self, package: str) -> list[str]:
        """Every module of ``package`` (a dotted name), its subpackages included."""
        root = self.root / package.replace('.', '/')
        found = []
        for path in sorted(root.rglob('*.py')):
            parts = path.relative_to(self.root).with_suffix('').parts
            found.append('.'.join(parts[:-1] if parts[-1] == '__init__' else parts))
        return found

    def every_module(self) -> list[str]:
        return [m for package in self.packages for m in self.modules(package)]

    def _resolve(self, module: str, node: ast.ImportFrom) -> str:
        if not node.level:
            return node.module or ''
        path = self.module_path(module)
        is_package = path is not None and path.name == '__init__.py'
        parts = module.split('.')[:len(module.split('.')) - node.level + (1 if is_package else 0)]
        return '.'.join([*parts, *([node.module] if node.module else [])])

    def imports(self, module: str, lazy: bool = False) -> tuple[str, ...]:
        key = (module, lazy)
        if key not in self._imports:
            self._imports[key] = self._read_imports(module, lazy)
        return self._imports[key]

    def _read_imports(self, module: str, lazy: bool) -> tuple[str, ...]:
        path = self.module_path(module)
        if path is None:
            return ()
        tree = ast.parse(path.read_text(), str(path))
        nodes = ast.walk(tree) if lazy else _load_time(tree.body)
        found: list[str] = []
        for node in nodes:
            if isinstance(node, ast.Import):
                found += [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = self._resolve(module, node)
                found.append(base)
                # `from package import module` imports the module too.
                found += [f'{base}.{alias.name}' for alias in node.names
                          if self.module_path(f'{base}.{alias.name}') is not None]
        return tuple(dict.fromkeys(found))

    def reaches(self, module: str, prefixes: tuple[str, ...],
                lazy: bool = False) -> list[str] | None:
        """Return the first import chain from ``module`` to a module under ``prefixes``."""
        seen: set[str] = set()
        stack: list[list[str]] = [[module]]
        while stack:
            chain = stack.pop()
            for name in self.imports(chain[-1], lazy):
                if any(name == p or name.startswith(f'{p}.') for p in prefixes):
                    return [*chain, name]
                for step in (*_parents(name), name):
                    if step.split('.')[0] in self.packages and step not in seen:
                        seen.add(step)
                        stack.append([*chain, step])
        return None

    def folder(self, module: str) -> str:
        """Return the folder of ``module``'s file, relative to the root ('a/b' for a.b.c)."""
        path = self.module_path(module)
        assert path is not None, module
        return path.parent.relative_to(self.root).as_posix()

    def unplaced_folders(self, layers: Sequence[str]) -> list[str]:
        """Every folder holding a module of the packages that ``layers`` does not name."""
        return sorted({self.folder(m) for m in self.every_module()} - set(layers))

    def upward_imports(self, layers: Sequence[str]) -> list[tuple[str, str]]:
        """
        Return every (importer, imported) pair where the imported module's folder is higher.

        Imports inside functions count too: a lazy import still runs back up. Modules in a
        folder ``layers`` does not place are left to ``unplaced_folders``.
        """
        rank = {folder: i for i, folder in enumerate(layers)}
        found = []
        for module in self.every_module():
            low = rank.get(self.folder(module))
            for name in self.imports(module, lazy=True):
                if name.split('.')[0] not in self.packages or self.module_path(name) is None:
                    continue
                high = rank.get(self.folder(name))
                if low is not None and high is not None and high > low:
                    found.append((module, name))
        return found


def _type_checking(test: ast.expr) -> bool:
    """Whether ``test`` is ``TYPE_CHECKING`` (or ``typing.TYPE_CHECKING``): False at run time."""
    return (isinstance(test, ast.Name) and test.id == 'TYPE_CHECKING'
            or isinstance(test, ast.Attribute) and test.attr == 'TYPE_CHECKING')


def _load_time(body: list[ast.stmt]) -> Iterator[ast.stmt]:
    for stmt in body:
        if isinstance(stmt, (ast.Import, ast.ImportFrom)):
            yield stmt
        elif isinstance(stmt, ast.If) and _type_checking(stmt.test):
            yield from _load_time(stmt.orelse)  # its body is for the type checker only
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


PROJECT = ImportGraph(ROOT, PACKAGES)
"""This project's source tree."""
module_path = PROJECT.module_path
modules = PROJECT.modules
imports = PROJECT.imports
reaches = PROJECT.reaches


def pure_modules() -> list[str]:
    """Every module of the project that imports no ROS package, not even lazily."""
    return [m for m in PROJECT.every_module() if reaches(m, ROS, lazy=True) is None]
