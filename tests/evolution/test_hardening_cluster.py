"""Hardening catalogue: the Dask backend fails in one line of brainprog's, never in Dask's many.

A scheduler file that holds no address is refused on reading it (not after Dask's minute of
retries); a scheduler lost mid-run ends the job with one line on a standard error holding only
brainprog's lines (``tests/evolution/test_cluster.py`` resumes such a job exactly).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("distributed")


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"garbage", "not valid JSON"),
        (b"", "not valid JSON"),
        (b"{}", "not a Dask scheduler file"),
        (b"[1, 2]", "not a Dask scheduler file"),
        (b'{"address": 5}', "not a Dask scheduler file"),
        (b'{"address": "127.0.0.1"}', "not a Dask scheduler file"),
        (b'{"address": "tcp://\xff"}', "not UTF-8"),
        ("FOLDER", "folder"),
    ],
    ids=["garbage", "empty", "no-address", "a-list", "a-number", "no-scheme", "not-utf8", "a-folder"],
)
def test_a_scheduler_file_without_an_address_is_one_line(
    expect_one_line, run_cli, sample_dir, tmp_path, capsys, content, needle, cluster_config
):
    config = tmp_path / "c.yaml"
    config.write_text(json.dumps(cluster_config(sample_dir)))
    scheduler = tmp_path / "scheduler.json"
    scheduler.mkdir() if content == "FOLDER" else scheduler.write_bytes(content)
    out = tmp_path / "o"
    argv = ["evolve", config, "--out", out, "--quiet", "--scheduler-file", scheduler]
    expect_one_line(run_cli(*argv), str(scheduler), needle)
    assert not out.exists()


def _brainprog(*argv, env=None):
    return subprocess.Popen(
        [sys.executable, "-m", "brainprog", *map(str, argv)], stderr=subprocess.PIPE, text=True, env=env
    )


def test_a_garbage_scheduler_file_is_one_line_on_stderr(sample_dir, tmp_path, cluster_config):
    config = tmp_path / "c.yaml"
    config.write_text(json.dumps(cluster_config(sample_dir)))
    scheduler = tmp_path / "scheduler.json"
    scheduler.write_text("garbage")
    process = _brainprog("evolve", config, "--out", tmp_path / "o", "--scheduler-file", scheduler)
    _, err = process.communicate(timeout=300)
    assert process.returncode == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"brainprog: error: {scheduler}: not valid JSON")


def test_a_lost_scheduler_is_one_line_among_brainprog_lines_only(sample_dir, tmp_path, cluster_config, start_cluster):
    with start_cluster(tmp_path, 1) as cluster:
        config = cluster_config(sample_dir, backend="dask", scheduler_file=str(cluster.scheduler_file))
        config["gp"]["generations"] = 500  # far more than run before the scheduler is killed
        config_file = tmp_path / "c.yaml"
        config_file.write_text(json.dumps(config))
        out = tmp_path / "out"
        env = dict(os.environ, DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="2s")  # reconnect for 2 s, not 30
        process = _brainprog("evolve", config_file, "--out", out, "--quiet", env=env)
        while not list(out.glob("fold0/run*/checkpoint.json")) and process.poll() is None:
            time.sleep(0.05)
        cluster.scheduler.send_signal(signal.SIGKILL)
        _, err = process.communicate(timeout=600)
    lines = err.splitlines()
    assert process.returncode == 2, err
    assert all(line.startswith("brainprog: ") for line in lines), err
    errors = [line for line in lines if line.startswith("brainprog: error:")]
    assert len(errors) == 1 and "lost the Dask scheduler" in errors[0] and "--resume" in errors[0], err
