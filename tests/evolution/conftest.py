"""Fixtures of the Dask backend's tests: a small experiment's config and a real cluster on 127.0.0.1."""

from __future__ import annotations

import contextlib
import subprocess
import sys
import time
from pathlib import Path

import pytest

DASK = Path(sys.executable).with_name("dask")


def _cluster_config(sample_dir: Path, **cluster) -> dict:
    return {
        "name": "cluster",
        "seed": 11,
        "data": {"path": str(sample_dir / "weizmann_horse"), "resolution": [40, 30], "folds": 3},
        "protocol": {"runs_per_fold": 2, "test_folds": [0], "pixel_classifier": False},
        "gp": {"population": 6, "generations": 4, "islands": 2, "migration_interval": 2},
        "cluster": cluster,
    }


class LocalCluster:
    """A ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 (no nanny: a killed worker stays dead)."""

    def __init__(self, folder: Path, workers: int):
        self.scheduler_file = folder / "scheduler.json"
        self.scheduler = self._start(
            "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", self.scheduler_file
        )
        deadline = time.monotonic() + 60
        while not self.scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        self.workers = [
            self._start(
                "worker",
                "--scheduler-file",
                self.scheduler_file,
                "--nthreads",
                "1",
                "--no-nanny",
                "--host",
                "127.0.0.1",
                "--no-dashboard",
            )  # fmt: skip
            for _ in range(workers)
        ]
        with self.client() as client:
            client.wait_for_workers(workers, timeout=60)

    @staticmethod
    def _start(*args):
        return subprocess.Popen([str(DASK), *map(str, args)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def client(self):
        import distributed

        return distributed.Client(scheduler_file=str(self.scheduler_file), set_as_default=False)

    def stop(self):
        for process in [*self.workers, self.scheduler]:
            if process.poll() is None:
                process.kill()
            process.wait(10)


@contextlib.contextmanager
def _local_cluster(folder: Path, workers: int):
    cluster = LocalCluster(folder, workers)
    try:
        yield cluster
    finally:
        cluster.stop()


@pytest.fixture(scope="session")
def cluster_config():
    """``cluster_config(sample_dir, **cluster)``: a three-fold experiment of the sample horses, small
    enough for a cluster test, with ``cluster`` as its ``[cluster]`` table."""
    return _cluster_config


@pytest.fixture(scope="session")
def start_cluster():
    """``with start_cluster(folder, workers) as cluster``: a ``dask scheduler`` and ``workers`` ``dask
    worker`` processes on 127.0.0.1 (no nanny: a killed worker stays dead), stopped on leaving."""
    pytest.importorskip("distributed")
    return _local_cluster
