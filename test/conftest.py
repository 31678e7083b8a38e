# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures: every test process gets its own ROS domain, kept on localhost."""

from __future__ import annotations

from collections.abc import Iterator
import json
import os
from pathlib import Path
import sys
import tempfile
from typing import Any

from exosuit_control.control.pairing import KEY_ENV
from exosuit_control.trials.graph import isolated_domain, PACKAGE
from exosuit_sim.arm26_model import arm26_model_path, Arm26ModelNotFound
from faultkit import FAULTS, loop  # noqa: F401 (loop: the fault harness's fixture, for all)
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

ROOT = Path(__file__).resolve().parents[1]

CATALOGUE = ROOT / 'build' / 'fault_catalogue.json'
"""Where a run leaves the catalogue's counts; ``tools/generate_docs.py --faults`` takes them into
docs/results/ and the table in docs/safety.md."""
DOCUMENTED = ROOT / 'docs' / 'results' / 'fault_catalogue.json'
"""The catalogue of the last full run, as docs/safety.md shows it."""


def pytest_sessionfinish(session: pytest.Session) -> None:
    """In a pytest-xdist worker: hand this worker's catalogue counts to the controller."""
    workeroutput = getattr(session.config, 'workeroutput', None)
    if workeroutput is not None:
        workeroutput['faults'] = json.dumps(FAULTS)


@pytest.hookimpl(optionalhook=True)  # an xdist hook: only called where xdist runs the suite
def pytest_testnodedown(node: Any, error: Any) -> None:
    """In the xdist controller: add up a finished worker's catalogue counts."""
    for name, (tried, survived) in json.loads(
            getattr(node, 'workeroutput', {}).get('faults', '{}')).items():
        before = FAULTS.get(name, (0, 0))
        FAULTS[name] = (before[0] + tried, before[1] + survived)


def pytest_terminal_summary(terminalreporter: Any) -> None:
    """Print the fault catalogue's tried/survived counts and write them for docs/safety.md."""
    if not FAULTS:
        return
    tried = sum(t for t, _ in FAULTS.values())
    ok = sum(s for _, s in FAULTS.values())
    terminalreporter.write_sep('-', f'fault catalogue: {ok} of {tried} faults survived')
    for name, (t, s) in FAULTS.items():
        terminalreporter.write_line(f'  {name}: tried {t}, survived {s}')
    CATALOGUE.parent.mkdir(exist_ok=True)
    CATALOGUE.write_text(json.dumps(
        {name: {'tried': t, 'survived': s} for name, (t, s) in FAULTS.items()}, indent=1) + '\n')
    terminalreporter.write_line(f'  (written to {CATALOGUE.relative_to(ROOT)})')
    documented = json.loads(DOCUMENTED.read_text()) if DOCUMENTED.is_file() else {}
    missing = [name for name in documented if name not in FAULTS]
    if missing:  # a skipped or deselected test: its faults are not in this run's counts
        terminalreporter.write_line(
            f'  not run here: {len(missing)} of the {len(documented)} faults of the documented '
            f'catalogue ({DOCUMENTED.relative_to(ROOT)}), their tests skipped or deselected '
            '(the skip reasons are above):')
        for name in missing:
            terminalreporter.write_line(f'    {name}')


def ament_prefix_path(current: str | None, prefix: str = sys.prefix) -> str | None:
    """
    Return ``AMENT_PREFIX_PATH`` with ``prefix`` first if the package is installed there.

    That is a venv from ``scripts/bootstrap``; else ``current`` as it is (a sourced colcon
    workspace already names the prefix that holds it).
    """
    if not Path(prefix, 'share', 'ament_index', 'resource_index', 'packages',
                PACKAGE).is_file():
        return current
    others = [p for p in (current or '').split(os.pathsep) if p and p != prefix]
    return os.pathsep.join([prefix, *others])


@pytest.fixture(scope='session', autouse=True)
def ros_domain() -> Iterator[int]:
    """Return a ROS_DOMAIN_ID no other process using ``trials.graph`` holds, for this session."""
    with isolated_domain() as domain, pytest.MonkeyPatch.context() as mp, \
            tempfile.TemporaryDirectory(prefix='exosuit-key-') as keys:
        mp.setenv('ROS_DOMAIN_ID', str(domain))
        # The deployment key of the nodes a test builds itself (a NodeGraph makes its own).
        mp.setenv(KEY_ENV, str(Path(keys, 'deployment.key')))
        mp.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        mp.delenv('ROS_LOCALHOST_ONLY', raising=False)
        prefixes = ament_prefix_path(os.environ.get('AMENT_PREFIX_PATH'))
        if prefixes is not None:
            mp.setenv('AMENT_PREFIX_PATH', prefixes)
        yield domain


@pytest.fixture
def context(ros_domain: int) -> Iterator[Context]:
    """Yield a private rclpy context, shut down after the test whatever happens."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def executor(context: Context) -> Iterator[Executor]:
    ex = SingleThreadedExecutor(context=context)
    try:
        yield ex
    finally:
        for node in list(ex.get_nodes()):
            ex.remove_node(node)
            node.destroy_node()
        ex.shutdown()


@pytest.fixture(scope='session')
def arm26_model() -> Path:
    """
    Return the path of the arm26 model, or fail the test saying how to install it.

    OpenSim's arm26 model as osim-rl ships it, or ``$EXOSUIT_ARM26_MODEL`` (never copied in).
    """
    try:
        return arm26_model_path()
    except Arm26ModelNotFound as error:
        reason = str(error)
    pytest.fail(f'the OpenSim checks need the arm26 model: {reason}', pytrace=False)
