"""Persistent evaluation processes: worker k scores shard k + 1 of every batch (shard 0 is the caller's).

Processes are started once per pool size and shared by every Evaluator of the
process; programs travel as program dicts, images never (workers memory-map the stack).
"""

from __future__ import annotations

import atexit
import contextlib
import signal
import traceback

from loky.backend.context import get_context

from brainprog.errors import WorkerError
from brainprog.evolution.fitness import score_shard
from brainprog.programs.json_form import program_from_dict

__all__ = ["WorkerPool", "POOLS", "shared_pool", "drop_pool"]


def _worker_main(connection) -> None:
    """Loop of an evaluation process: score the shards it is sent until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            task = connection.recv()
        except EOFError:
            return
        if task is None:
            return
        dicts, *rest = task
        try:
            reply = ("ok", score_shard([program_from_dict(d).program for d in dicts], *rest))
        except Exception:  # noqa: BLE001 - sent to the parent, which raises it
            reply = ("error", traceback.format_exc())
        try:
            connection.send(reply)
        except (BrokenPipeError, ConnectionResetError):
            return


class WorkerPool:
    """Evaluation processes; worker k always gets shard k + 1 of a stack (shard 0 is the caller's)."""

    def __init__(self, count: int):
        context = get_context("loky")  # a fresh interpreter that does not re-run the caller's __main__
        self.processes, self.connections = [], []
        for _ in range(count):
            mine, theirs = context.Pipe()
            process = context.Process(target=_worker_main, args=(theirs,), daemon=True, name="brainprog-evaluator")
            process.start()
            theirs.close()
            self.processes.append(process)
            self.connections.append(mine)

    def send(self, tasks: list) -> None:
        for process, connection, task in zip(self.processes, self.connections, tasks):
            try:
                connection.send(task)
            except (BrokenPipeError, ConnectionResetError):
                raise WorkerError(self._death(process)) from None

    def receive(self, count: int) -> list:
        """The replies of the first ``count`` workers (all are read before any error is raised)."""
        replies = []
        for process, connection in zip(self.processes[:count], self.connections):
            try:
                replies.append(connection.recv())
            except (EOFError, ConnectionResetError):
                replies.append(("died", self._death(process)))
        for reply in replies:
            if reply[0] == "died":
                raise WorkerError(reply[1])
            if reply[0] != "ok":
                raise RuntimeError(f"evaluation worker failed:\n{reply[1]}")
        return [reply[1] for reply in replies]

    @staticmethod
    def _death(process) -> str:
        process.join(1.0)
        return (
            f"evaluation worker {process.pid} died (exit code {process.exitcode}); "
            "--resume continues from the last checkpoint"
        )

    def close(self) -> None:
        for connection in self.connections:
            with contextlib.suppress(OSError):  # a worker that died has closed its end
                connection.send(None)
            connection.close()
        for process in self.processes:
            process.join(2.0)
            if process.is_alive():
                process.terminate()


POOLS: dict[int, WorkerPool] = {}


def shared_pool(count: int) -> WorkerPool:
    """A started pool of ``count`` processes, shared by every Evaluator of this process."""
    if count not in POOLS:
        POOLS[count] = WorkerPool(count)
    return POOLS[count]


def drop_pool(count: int) -> None:
    pool = POOLS.pop(count, None)
    if pool is not None:
        pool.close()


@atexit.register
def _close_all_workers() -> None:
    for count in list(POOLS):
        drop_pool(count)
