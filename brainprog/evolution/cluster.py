"""Fitness evaluation on a Dask cluster (``dask.distributed``): the ``dask`` backend of the :class:`Evaluator`.

A run's images travel to the workers once: shard k of the training stack is placed on worker k of
the run's :class:`WorkerSlice` by a task (:func:`_hold`) whose result stays in that worker's memory,
and every generation's shard-k task is sent there with the programs only, so the worker's per-image
caches stay warm; when the run is over its workers drop those images' entries from their caches
(:func:`~brainprog.evolution.fitness.forget_stack`) and hand the memory back. Placement
is a task, not ``Client.scatter``: when a worker dies the scheduler re-runs a lost task elsewhere
from its description, whereas scattered data whose holder dies is gone (and the replicas of
``scatter(broadcast=True)`` are trimmed by Dask's active memory manager). The price: the scheduler
keeps a copy of every placed shard while the run lasts (Dask's "large graph" warning is silenced).
Tasks on a dead worker are re-run on the others (the scheduler's ``distributed.scheduler.allowed-failures``
bounds how often one task may be on a worker that dies); a task that raises is retried
``TASK_RETRIES`` times. The result never depends on the number of workers: each image's metrics
are computed alone.

While a job is connected its workers' statistical profiler (Dask's ``distributed.worker.profile``, the
dashboard's Profile page) is paused (:data:`PROFILER_CALLBACKS`): it samples the task's stack every 10 ms,
which cost 1.4–2.6 % of the workers' CPU in a horse_5fold job (benchmarks/dask_job.py). :func:`disconnect`
starts it again.

Losing the scheduler ends the job with one line (:class:`~brainprog.errors.ClusterError`) once the
client has tried to reconnect for Dask's ``distributed.comm.timeouts.connect`` (30 s by default; also
how long a first connection may take); the checkpoints written after every generation let
``--resume`` continue.
"""

from __future__ import annotations

import logging
import warnings
from collections import Counter
from concurrent.futures import CancelledError
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brainprog.errors import ClusterError
from brainprog.evolution.fitness import forget_stack, score_shard
from brainprog.evolution.stacks import ImageStack, ShardStack
from brainprog.safety import read_json_document

__all__ = [
    "WORKER_WAIT_SECONDS",
    "FORGET_SECONDS",
    "TASK_RETRIES",
    "RESUME",
    "DASK_LOGGERS",
    "PROFILER_CALLBACKS",
    "connect",
    "disconnect",
    "scheduler_address",
    "describe",
    "SHARED_BY",
    "WorkerSlice",
    "worker_slices",
    "ClusterShards",
    "lost",
]

WORKER_WAIT_SECONDS = 120
"""How long to wait for a first worker to join the scheduler."""
FORGET_SECONDS = 30
"""How long a run that is over waits for its workers to drop its images from their caches."""
TASK_RETRIES = 2
"""Retries of a scoring task that raised (a worker's transient failure); a dead worker's tasks are re-run anyway."""
RESUME = "--resume continues from the last checkpoints"
DASK_LOGGERS = ("distributed", "tornado", "asyncio")
"""Loggers silenced once a client connects: a lost scheduler is brainprog's one line, not Dask's many."""
PROFILER_CALLBACKS = ("profile", "profile-cycle")
"""A Dask worker's periodic callbacks of its statistical profiler, paused while a job is connected."""
SHARED_BY = 2
"""Runs side by side whose shards each worker serves (:func:`worker_slices`): while one of them breeds or waits
for its slowest shard the other's tasks keep the worker busy, and a run left alone at the end of a job still
has twice its share of the workers."""


def connect(*, scheduler: str = "", scheduler_file: str = ""):
    """A ``distributed.Client`` of the scheduler at ``scheduler`` (tcp://HOST:PORT) or in ``scheduler_file``,
    once at least one worker has joined, with its workers' profiler paused (close it with :func:`disconnect`);
    a :class:`ClusterError` naming the address otherwise."""
    try:
        from distributed import Client
    except ImportError:
        raise ClusterError("--backend dask needs dask.distributed: pip install 'brainprog[dask]'") from None

    where = scheduler or scheduler_file
    address = scheduler or scheduler_address(Path(scheduler_file))
    for name in [*DASK_LOGGERS, *logging.root.manager.loggerDict]:
        if name.split(".")[0] in DASK_LOGGERS:
            logging.getLogger(name).setLevel(logging.CRITICAL)
    try:
        client = Client(address, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"{where}: cannot reach the Dask scheduler ({_reason(exc)})") from None
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_SECONDS)
    except (OSError, TimeoutError) as exc:
        client.close()
        raise ClusterError(f"{where}: no Dask worker joined within {WORKER_WAIT_SECONDS} s ({_reason(exc)})") from None
    try:
        client.run(_pause_profiler)
    except BaseException as exc:
        client.close()
        raise lost(client, exc) from None
    return client


def disconnect(client) -> None:
    """Start the workers' profiler again (unless the scheduler is gone) and close ``client``."""
    try:
        if client.status == "running":
            client.run(_resume_profiler)
    except (OSError, CancelledError, TimeoutError):
        pass  # workers or scheduler gone: nothing to start again
    finally:
        client.close()


def scheduler_address(path: Path) -> str:
    """The address in a scheduler file (``dask scheduler --scheduler-file``), read once; one line if it has none."""
    if not path.exists():
        raise ClusterError(f"{path}: no such scheduler file (written by dask scheduler --scheduler-file)")
    data = read_json_document(path, what="scheduler file", error=ClusterError, limit=2**20)
    address = data.get("address") if isinstance(data, dict) else None
    if not isinstance(address, str) or "://" not in address:
        raise ClusterError(f'{path}: not a Dask scheduler file (no "address": "tcp://HOST:PORT")')
    return address


def describe(client) -> str:
    """One line: the scheduler, its workers and the dashboard's link."""
    workers = client.ncores()
    threads = sum(workers.values())
    return (
        f"dask scheduler {client.scheduler.address}: {len(workers)} workers, {threads} threads; "
        f"dashboard {client.dashboard_link}"
    )


@dataclass(frozen=True)
class WorkerSlice:
    """The workers one run's shards go to: ``shards`` of the cluster's workers (in address order, wrapping
    round) from the ``first``; ``shards`` 0 means one per worker. ``runs``: how many runs side by side have
    shards on each of these workers; they share its caches, whose budgets are then that many runs'."""

    client: object
    first: int = 0
    shards: int = 0
    runs: int = 1


def worker_slices(client, count: int) -> list[WorkerSlice]:
    """The slices of the workers for ``count`` runs: as many side by side as there are workers (at most
    ``count``), each sharded over :data:`SHARED_BY` times its share of them (all of them at most), so that
    each worker serves that many runs' shards."""
    workers = len(client.ncores())
    side_by_side = max(1, min(count, workers))
    stride = max(1, workers // side_by_side)
    shards = min(workers, SHARED_BY * stride)
    served = Counter((slot * stride + k) % workers for slot in range(side_by_side) for k in range(shards))
    runs = max(served.values())
    return [WorkerSlice(client, first=slot * stride, shards=shards, runs=runs) for slot in range(side_by_side)]


class ClusterShards:
    """The images of one run placed on the workers of a :class:`WorkerSlice`, one contiguous shard per worker.

    The number of shards is fixed when the run starts (at most the workers then, and one per image);
    shard k is always sent to the same worker while it lives. Dask may still run a task elsewhere (an idle
    worker steals it, or its worker died): each task names the worker it ran on, and the run's end drops
    the shard's cache entries on every worker that scored it.
    """

    def __init__(self, where: WorkerSlice, stack: ImageStack):
        client = self.client = where.client
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_SECONDS)
            workers = sorted(client.ncores())
        except (OSError, CancelledError, TimeoutError) as exc:
            raise lost(client, exc) from None
        count = max(1, min(where.shards or len(workers), len(workers), len(stack)))
        self.bounds = np.linspace(0, len(stack), count + 1).astype(int)
        self.workers = [workers[(where.first + k) % len(workers)] for k in range(count)]
        shards = [ShardStack.of(stack, int(a), int(b)) for a, b in zip(self.bounds[:-1], self.bounds[1:])]
        with warnings.catch_warnings():  # the images are in the task on purpose (see the module's docstring)
            warnings.filterwarnings("ignore", "Sending large graph", UserWarning)
            self.shards = [
                client.submit(_hold, shard, workers=[worker], allow_other_workers=True, pure=False)
                for shard, worker in zip(shards, self.workers)
            ]
        self.identities = [shard.identity() for shard in shards]
        self.scored_on = [{worker} for worker in self.workers]

    def __len__(self) -> int:
        return len(self.shards)

    def score(self, dicts: list, params, rows: np.ndarray, budgets: tuple, thresholds: list) -> list:
        """(metrics, cache counters) of every shard for the program dicts on the image indices ``rows``."""
        futures = []
        for shard, worker, a, b in zip(self.shards, self.workers, self.bounds[:-1], self.bounds[1:]):
            local = [int(i) - int(a) for i in rows if a <= i < b]
            futures.append(
                self.client.submit(
                    _score,
                    shard,
                    dicts,
                    params,
                    local,
                    budgets,
                    thresholds,
                    workers=[worker],
                    allow_other_workers=True,
                    pure=False,
                    retries=TASK_RETRIES,
                )
            )
        try:
            results = self.client.gather(futures)
        except BaseException as exc:
            raise lost(self.client, exc) from None
        for scored_on, (_, _, worker) in zip(self.scored_on, results):
            scored_on.add(worker)
        return [(metrics, counts) for metrics, counts, _ in results]

    def release(self, budgets: tuple) -> None:
        """Free the workers' copies of the images and their caches' entries for them, of ``budgets`` (the run is
        over). A worker or scheduler gone meanwhile holds nothing more: it is not waited for."""
        if self.client.status != "running":  # the scheduler is gone, and the workers' copies with it
            return
        forgets = []
        try:
            alive = set(self.client.ncores())
            for identity, scored_on in zip(self.identities, self.scored_on):
                for worker in sorted(scored_on & alive):  # on that worker only: an idle one must not steal it
                    forgets.append(self.client.submit(_forget, identity, budgets, workers=[worker], pure=False))
            for future in forgets:
                future.result(timeout=FORGET_SECONDS)
        except (OSError, CancelledError, TimeoutError):
            pass
        for future in (*self.shards, *forgets):
            future.release()


def lost(client, exc: BaseException) -> BaseException:
    """The one-line :class:`ClusterError` for a cluster failure (scheduler gone, task killing workers);
    any other exception as it is."""
    from distributed import KilledWorker
    from distributed.comm import CommClosedError

    where = getattr(client.scheduler, "address", None) or "the Dask scheduler"
    if isinstance(exc, KilledWorker):
        return ClusterError(f"{where}: a fitness task was on workers that died too often ({exc}); {RESUME}")
    if isinstance(exc, CancelledError):  # its text names a task: the class says enough
        return ClusterError(f"{where}: lost the Dask scheduler ({exc.__class__.__name__}); {RESUME}")
    if isinstance(exc, (CommClosedError, OSError, TimeoutError)):
        return ClusterError(f"{where}: lost the Dask scheduler ({_reason(exc)}); {RESUME}")
    return exc


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else ""
    return exc.__class__.__name__ + (f": {text}" if text else "")


def _pause_profiler(dask_worker) -> None:
    """Stop a worker's profiler callbacks (run on the worker by ``Client.run``)."""
    for name in PROFILER_CALLBACKS:
        if name in dask_worker.periodic_callbacks:
            dask_worker.periodic_callbacks[name].stop()


def _resume_profiler(dask_worker) -> None:
    """Start a worker's profiler callbacks again (run on the worker by ``Client.run``)."""
    for name in PROFILER_CALLBACKS:
        callback = dask_worker.periodic_callbacks.get(name)
        if callback is not None and not callback.is_running():
            callback.start()


def _hold(shard: ShardStack) -> ShardStack:
    """The placement task: its result (the shard) stays in the worker's memory for the run."""
    return shard


def _forget(identity: tuple, budgets: tuple) -> int:
    """The last task of a run on a worker: :func:`~brainprog.evolution.fitness.forget_stack` of a shard."""
    return forget_stack(identity, budgets)


def _score(shard: ShardStack, dicts: list, params, indices: list, budgets: tuple, thresholds: list):
    """A scoring task: :func:`~brainprog.evolution.fitness.score_shard` on a worker's shard, and that worker's
    address."""
    from distributed import get_worker

    from brainprog.programs.json_form import program_from_dict

    programs = [program_from_dict(d).program for d in dicts]
    metrics, counts = score_shard(programs, shard, params, indices, budgets, thresholds)  # one at a time a worker
    return metrics, counts, get_worker().address
