"""Hardening catalogue: tracking never writes a folder of empty results, nor leaves a staging folder for good.

A start frame beyond the video is one line before anything is written; a staging folder
``OUT/.partial-PID`` left by a killed run is removed by the next run into that folder when its
owner file proves it a run's that no longer runs, and left alone otherwise.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

import brainprog
from brainprog import paths
from brainprog.cli.main import main
from brainprog.errors import ConfigError
from brainprog.safety import process_start_time
from brainprog.tracking.runner import STAGING_OWNER

SWAN = paths.sample_dir() / "davis2016-blackswan"
FRAMES = len(list((SWAN / "frames").iterdir()))


@pytest.fixture(scope="module")
def taught(tmp_path_factory):
    """A model taught in one second on the swan's first frames."""
    out = tmp_path_factory.mktemp("taught") / "m"
    argv = ["teach", "--video", str(SWAN), "--frames", "0-2", "--out", str(out), "--budget-seconds", "1"]
    assert main([*argv, "--seed", "5", "--jobs", "1", "--no-references"]) == 0
    return out


@pytest.mark.parametrize("start", [FRAMES, FRAMES + 1, 99999], ids=["one-past", "two-past", "far"])
@pytest.mark.parametrize(
    "driver",
    [["--program", "itti"], ["--program", "itti", "--tracker", "open"], ["--tracker", "kcf"], "MODEL"],
    ids=["program-closed", "program-open", "kcf", "model"],
)
def test_a_start_frame_beyond_the_video_is_one_line_and_writes_nothing(
    expect_one_line, run_cli, taught, tmp_path, capsys, start, driver
):
    driver = ["--model", str(taught)] if driver == "MODEL" else driver
    out = tmp_path / "t"
    argv = ["track", "--video", SWAN, *driver, "--start-frame", start, "--out", out]
    expect_one_line(run_cli(*argv), str(SWAN), f"--start-frame {start} is beyond its {FRAMES} frames")
    assert not out.exists()


def test_the_last_frame_is_a_start_frame(run_cli, tmp_path, capsys):
    out = tmp_path / "t"
    code, lines = run_cli("track", "--video", SWAN, "--tracker", "kcf", "--start-frame", FRAMES - 1, "--out", out)
    assert code == 0, lines
    assert len((out / "frames.csv").read_text().splitlines()) == 2


@pytest.mark.parametrize("out", [None, "OUT"], ids=["in-memory", "to-a-folder"])
def test_the_api_refuses_a_start_frame_beyond_the_video(tmp_path, out):
    folder = None if out is None else tmp_path / "t"
    with pytest.raises(ConfigError, match=f"start_frame 99999 is beyond its {FRAMES} frames"):
        brainprog.track(SWAN, tracker="kcf", start_frame=99999, out=folder)
    assert folder is None or not folder.exists()


def _dead_pid() -> int:
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def _staging(out, name, owner):
    folder = out / name
    folder.mkdir(parents=True)
    (folder / "frames.csv").write_text("half")
    if owner is not None:
        (folder / STAGING_OWNER).write_text(owner)
    return folder


@pytest.mark.parametrize(
    ("owner", "removed"),
    [
        ("DEAD", True),
        ("DEAD 12345", True),
        ("1 0", True),  # pid 1 is alive, but started at another time: the pid was reused
        ("SELF", False),
        (None, False),
        ("not a pid", False),
    ],
    ids=["dead", "dead-with-start", "pid-reused", "live", "no-owner-file", "unreadable-owner"],
)
def test_a_staging_folder_of_a_killed_run_is_removed_by_the_next(run_cli, tmp_path, capsys, owner, removed):
    out = tmp_path / "t"
    if owner is not None:
        owner = owner.replace("DEAD", str(_dead_pid()))
        owner = owner.replace("SELF", f"{os.getpid()} {process_start_time(os.getpid()) or ''}".strip())
    stale = _staging(out, ".partial-424242", owner)
    code, lines = run_cli("track", "--video", SWAN, "--tracker", "kcf", "--no-video", "--out", out)
    assert code == 0, lines
    assert stale.exists() != removed
    assert [p.name for p in out.glob(".partial-*")] == ([] if removed else [stale.name])
    assert not (out / STAGING_OWNER).exists()
    shutil.rmtree(out)


def test_a_failed_run_removes_its_own_staging_folder(expect_one_line, run_cli, tmp_path, capsys):
    video = tmp_path / "swan"
    shutil.copytree(SWAN, video)
    last = sorted((video / "frames").iterdir())[-1]
    last.write_bytes(last.read_bytes()[:200])
    out = tmp_path / "t"
    expect_one_line(run_cli("track", "--video", video, "--tracker", "kcf", "--out", out), "truncated")
    assert not list(out.glob(".partial-*"))
