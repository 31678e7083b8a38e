# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A study on Dask distributed: the local cluster or an existing one, a ROS domain per worker.

``connect`` returns a client: of an embedded ``LocalCluster`` (worker processes, one thread
each, bound to 127.0.0.1) or of the scheduler at ``--scheduler`` (checked before any trial
starts). ``run_dask`` keeps a few trials per worker in flight and appends each row as it comes
back; ``WorkerDomain`` gives each worker process a ROS domain of its own for its life.

A worker lost mid-trial: the scheduler runs its task again on another worker (up to
``distributed.scheduler.allowed-failures`` times), and the table counts the row once
(``StudyTable``); a trial that kept killing its workers gets a failed row (``KilledWorker``).
"""

from __future__ import annotations

import atexit
from collections.abc import Iterator, Sequence
from concurrent.futures import CancelledError
import contextlib
import math
import os
import time

from distributed import as_completed, Client, Future, LocalCluster
from distributed.diagnostics.plugin import WorkerPlugin
from exosuit_control.trials import study_engine
from exosuit_control.trials.study_engine import Add, Facts, failed_row, Progress, Row, run_row
from exosuit_control.trials.study_spec import StudyTrial


class WorkerDomain(WorkerPlugin):
    """
    The worker process holds one ROS domain (``graph.isolated_domain``) for its life.

    No other process on the host takes it meanwhile (lock files); discovery stays on the host
    (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, also what ``live.ros_context`` sets). Taken at
    the first set-up and released when the process exits, not at the plugin's teardown: a
    second study's client registers the plugin again while the first's last trial may still
    run on its domain.
    """

    name = 'exosuit-study-domain'

    def setup(self, worker: object) -> None:
        if study_engine.worker_domain:
            return
        from exosuit_control.trials.graph import isolated_domain

        stack = contextlib.ExitStack()
        domain = stack.enter_context(isolated_domain())
        atexit.register(stack.close)
        study_engine.worker_domain[:] = [domain]
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        os.environ.pop('ROS_LOCALHOST_ONLY', None)


def _dashboard() -> str | None:
    """Return where the local cluster's dashboard listens (None: bokeh is not installed)."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return None
    return '127.0.0.1:0'


@contextlib.contextmanager
def connect(workers: int, scheduler: str | None, timeout_s: float = 10.0) -> Iterator[Client]:
    """
    Yield a Dask client: of the scheduler at ``scheduler``, or of a local cluster.

    The local cluster has ``workers`` worker processes of one thread each, everything bound
    to 127.0.0.1. An unreachable scheduler raises OSError before anything runs.
    """
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f'{timeout_s}s')
        except (OSError, TimeoutError) as exc:
            raise OSError(f'cannot reach the scheduler at {scheduler}: {exc}') from None
        with client:
            yield client
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      host='127.0.0.1', dashboard_address=_dashboard(),
                      silence_logs=40) as cluster, Client(cluster) as client:
        yield client


def dashboard_link(client: Client) -> str | None:
    """Return the cluster's dashboard URL, if it serves one."""
    try:
        info = client.scheduler_info()
    except Exception:  # noqa: BLE001 - only a nicety
        return None
    port = info.get('services', {}).get('dashboard')
    return None if port is None else client.dashboard_link


def run_dask(client: Client, trials: Sequence[StudyTrial], add: Add, progress: Progress,
             in_flight: int = 0, storage: str = 'mcap') -> None:
    """
    Run the trials on the client's cluster, appending each row as it comes back.

    At most ``in_flight`` tasks are submitted at a time (0: twice the workers' threads, at
    least 4): the client keeps nothing per trial but those few futures and their trials.
    ``storage``: the bags' storage plugin (a trial with a ``bag``).
    """
    client.register_plugin(WorkerDomain(), name=WorkerDomain.name)
    if not in_flight:
        threads = sum(client.nthreads().values()) or 1
        in_flight = max(4, 2 * threads)
    pending = iter(trials)
    by_key: dict[str, StudyTrial] = {}

    def submit() -> Future[tuple[Row, Facts]] | None:
        trial = next(pending, None)
        if trial is None:
            return None
        by_key[trial.key] = trial
        # A task name of its own per submission: a resumed study never gets a result the
        # scheduler still holds from before.
        return client.submit(run_row, trial, storage,
                             key=f'trial-{trial.key}-{time.time_ns()}', pure=False)

    futures = as_completed([f for f in (submit() for _ in range(in_flight)) if f is not None])
    for future in futures:
        trial = by_key.pop(future.key.split('-')[1])
        try:
            row, facts = future.result()
        except CancelledError:  # the scheduler went away: not the trial's failure; the study
            raise  # ends, its trials left for --resume
        except Exception as exc:  # noqa: BLE001 - KilledWorker: it failed, the study goes on
            row = failed_row(trial, f'{type(exc).__name__}: {exc}'.strip())
            facts = {'key': trial.key, 'index': trial.index, 'status': 'failed', 'host': '',
                     'pid': -1, 'wall_s': math.nan}
        future.release()
        add(row, facts)
        progress.update(row['status'] == 'ok')
        following = submit()
        if following is not None:
            futures.add(following)
