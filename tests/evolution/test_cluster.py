"""The Dask backend on a real cluster of this machine (127.0.0.1 only): a scheduler and worker processes.

Same seed, same results as the local pool whatever the number of workers; a worker killed with
SIGKILL mid-run is replaced by the others and the result is unchanged; a lost scheduler stops the
job with one line and ``--resume`` finishes it; cells run apart and merged give the whole run's tables.
"""

import json
import os
import signal
import socket
import threading

import pandas as pd
import pytest

from brainprog.cli.main import main
from brainprog.errors import ConfigError
from brainprog.evolution import engine
from brainprog.evolution.caches import cached_bytes
from brainprog.evolution.cluster import WorkerSlice, connect, disconnect, worker_slices
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.stacks import ImageStack
from brainprog.protocol.config import config_from_dict
from brainprog.protocol.experiment import Experiment
from brainprog.protocol.results import ResultsFolder

distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")


@pytest.fixture(scope="module")
def reference(sample_dir, tmp_path_factory, cluster_config) -> dict:
    """The experiment on the local backend, one process."""
    out = tmp_path_factory.mktemp("local") / "out"
    Experiment(config_from_dict(cluster_config(sample_dir)), out, quiet=True).run()
    return ResultsFolder(out).decisions()


@pytest.fixture(scope="module")
def two_workers(tmp_path_factory, start_cluster):
    with start_cluster(tmp_path_factory.mktemp("cluster"), 2) as cluster:
        yield cluster


def test_two_dask_workers_give_the_local_results(sample_dir, tmp_path, reference, two_workers, cluster_config):
    config = config_from_dict(
        cluster_config(sample_dir, backend="dask", scheduler_file=str(two_workers.scheduler_file))
    )
    Experiment(config, tmp_path / "out", quiet=True).run()  # two cells side by side, each on both workers
    assert ResultsFolder(tmp_path / "out").decisions() == reference
    Experiment(config, tmp_path / "alone", quiet=True, cells=[(0, 1)]).run()  # one cell sharded over both
    assert ResultsFolder(tmp_path / "alone").decisions() == {"fold0/run1": reference["fold0/run1"]}


def test_runs_side_by_side_share_the_workers_whose_profiler_is_paused_while_connected(two_workers):
    def profiling(client) -> set:
        return set(client.run(lambda dask_worker: dask_worker.periodic_callbacks["profile"].is_running()).values())

    client = connect(scheduler_file=str(two_workers.scheduler_file))
    try:
        assert profiling(client) == {False}
        side_by_side = [(where.first, where.shards, where.runs) for where in worker_slices(client, 4)]
        assert side_by_side == [(0, 2, 2), (1, 2, 2)]  # each run on both workers, each worker serving both runs
        assert [(where.first, where.shards, where.runs) for where in worker_slices(client, 1)] == [(0, 2, 1)]
    finally:
        disconnect(client)
    with two_workers.client() as client:
        assert profiling(client) == {True}


def test_evaluator_on_a_cluster_matches_local_processes(sample_dir, tmp_path, two_workers, cluster_config):
    import numpy as np

    from brainprog.datasets.images import ImageSet
    from brainprog.evolution.variation import random_program

    images, masks = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(48, 36))
    stack = ImageStack.write(tmp_path, "all", images[:9], masks[:9])
    config = config_from_dict(cluster_config(sample_dir))
    rng = np.random.default_rng(3)
    programs = [random_program(rng, 1, 4) for _ in range(12)]
    with two_workers.client() as client:
        on_cluster = Evaluator(stack, config.ads, cluster=WorkerSlice(client))
        found = on_cluster.metrics(programs, images=[0, 2, 3, 7, 8])
        assert on_cluster.jobs == 2
        assert sum(client.run(cached_bytes).values()) > 0
        on_cluster.close()
        assert set(client.run(cached_bytes).values()) == {0}  # the run is over: its workers' caches are empty
    expected = Evaluator(stack, config.ads, jobs=1).metrics(programs, images=[0, 2, 3, 7, 8])
    assert all(np.array_equal(a, b) for a, b in zip(found, expected))


def _after_checkpoint(monkeypatch, generation: int, action) -> threading.Event:
    """Call ``action()`` once, right after the first checkpoint of ``generation`` is written; the event tells it was.

    The job runs in this process, so the named point replaces polling the checkpoint file from another thread.
    """
    done, lock, save = threading.Event(), threading.Lock(), engine.save_checkpoint

    def save_then_act(path, state, made_with=None):
        save(path, state, made_with)
        with lock:
            if state.generation == generation and not done.is_set():
                action()
                done.set()

    monkeypatch.setattr(engine, "save_checkpoint", save_then_act)
    return done


def test_a_worker_killed_mid_run_is_replaced_and_the_result_is_unchanged(
    sample_dir, tmp_path, reference, monkeypatch, cluster_config, start_cluster
):
    with start_cluster(tmp_path, 2) as cluster:
        with cluster.client() as client:
            pids = client.run(os.getpid)
        victim = next(p for p in cluster.workers if p.pid in pids.values())
        config = config_from_dict(
            cluster_config(sample_dir, backend="dask", scheduler_file=str(cluster.scheduler_file))
        )
        killed = _after_checkpoint(monkeypatch, 1, lambda: (victim.send_signal(signal.SIGKILL), victim.wait(10)))
        Experiment(config, tmp_path / "out", quiet=True).run()
        assert killed.is_set() and victim.returncode == -signal.SIGKILL
        with cluster.client() as client:
            assert len(client.ncores()) == 1
    assert ResultsFolder(tmp_path / "out").decisions() == reference


def test_a_lost_scheduler_stops_with_one_line_and_resume_finishes(
    sample_dir, tmp_path, reference, capsys, monkeypatch, cluster_config, start_cluster
):
    out = tmp_path / "out"
    with start_cluster(tmp_path, 1) as cluster:
        config_file = tmp_path / "cluster.yaml"
        config_file.write_text(
            json.dumps(cluster_config(sample_dir, backend="dask", scheduler_file=str(cluster.scheduler_file)))
        )
        scheduler = cluster.scheduler
        killed = _after_checkpoint(monkeypatch, 1, lambda: (scheduler.send_signal(signal.SIGKILL), scheduler.wait(10)))
        with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):  # reconnect for 2 s, not 30
            code = main(["evolve", str(config_file), "--out", str(out), "--quiet"])
    stderr = capsys.readouterr().err
    errors = [line for line in stderr.splitlines() if line.startswith("brainprog: error:")]
    assert code == 2, stderr
    assert killed.is_set() and scheduler.returncode == -signal.SIGKILL
    assert len(errors) == 1 and "lost the Dask scheduler" in errors[0] and "--resume" in errors[0], stderr
    assert not (out / "results.csv").exists()
    monkeypatch.undo()
    assert main(["evolve", str(config_file), "--out", str(out), "--quiet", "--resume", "--backend", "local"]) == 0
    assert ResultsFolder(out).decisions() == reference


def test_cells_run_apart_and_merged_give_the_whole_experiment(sample_dir, tmp_path, reference, capsys, cluster_config):
    config_file = tmp_path / "cells.yaml"
    config_file.write_text(json.dumps(cluster_config(sample_dir)))
    out = tmp_path / "out"
    assert main(["evolve", str(config_file), "--out", str(out), "--quiet", "--fold", "0", "--run", "1"]) == 0
    assert f"finished cells in {out}: fold0/run1" in capsys.readouterr().out
    assert main(["evolve", str(config_file), "--out", str(out), "--merge"]) == 2
    assert capsys.readouterr().err == f"brainprog: error: {out}: 1 cells not finished (fold0/run0); run them first\n"
    Experiment(config_from_dict(cluster_config(sample_dir)), out, quiet=True, cells=[(0, 0)]).run()
    assert not (out / "results.csv").exists()
    assert main(["evolve", str(config_file), "--out", str(out), "--merge"]) == 0
    assert ResultsFolder(out).decisions() == reference
    assert list(pd.read_csv(out / "results.csv").run) == [0, 1] and (out / "best.json").exists()


def test_a_cell_needs_a_seed_and_must_be_in_the_grid(sample_dir, tmp_path, cluster_config):
    unseeded = config_from_dict(cluster_config(sample_dir) | {"seed": None})
    with pytest.raises(ConfigError, match="give the seed"):
        Experiment(unseeded, tmp_path / "a", cells=[(0, 0)]).run()
    with pytest.raises(ConfigError, match="--fold 2 --run 0: not a cell"):
        Experiment(config_from_dict(cluster_config(sample_dir)), tmp_path / "b", cells=[(2, 0)]).run()


@pytest.mark.parametrize(
    "cluster, message",
    [
        ({"backend": "slurm"}, "cluster.backend must be one of"),
        ({"backend": "dask"}, "exactly one of cluster.scheduler or cluster.scheduler_file"),
        ({"backend": "dask", "scheduler": "127.0.0.1:8786"}, "must look like tcp://HOST:PORT"),
        ({"backend": "dask", "scheduler": "tcp://127.0.0.1:0"}, "must look like tcp://HOST:PORT"),
        ({"scheduler": "tcp://127.0.0.1:8786"}, "need cluster.backend = 'dask'"),
        ({"workers": 4}, "unknown key 'cluster.workers'"),
    ],
)
def test_bad_cluster_settings_are_one_line_errors(sample_dir, cluster, message, cluster_config):
    with pytest.raises(ConfigError, match=message):
        config_from_dict(cluster_config(sample_dir, **cluster))


def test_the_cli_names_a_missing_scheduler_file(sample_dir, tmp_path, capsys, cluster_config):
    config_file = tmp_path / "c.yaml"
    config_file.write_text(json.dumps(cluster_config(sample_dir)))
    missing = tmp_path / "nowhere.json"
    assert main(["evolve", str(config_file), "--out", str(tmp_path / "o"), "--scheduler-file", str(missing)]) == 2
    assert capsys.readouterr().err == (
        f"brainprog: error: {missing}: no such scheduler file (written by dask scheduler --scheduler-file)\n"
    )
    assert not (tmp_path / "o").exists()


def test_an_unreachable_scheduler_is_one_line_and_leaves_no_folder(sample_dir, tmp_path, capsys, cluster_config):
    config_file = tmp_path / "c.yaml"
    config_file.write_text(json.dumps(cluster_config(sample_dir)))
    with socket.socket() as probe:  # a port nothing listens on once the probe is closed
        probe.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{probe.getsockname()[1]}"
    out = tmp_path / "o"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        assert main(["evolve", str(config_file), "--out", str(out), "--backend", "dask", "--scheduler", address]) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"brainprog: error: {address}: cannot reach the Dask scheduler (")
    assert error.count("\n") == 1
    assert not out.exists()
