"""Hardening catalogue, families 1 and 2: no data loss, and no write outside the output folder.

Every case runs the real CLI on real files and expects exit 2 with one line naming the path
and the problem, and that nothing it did not write was touched.
"""

from __future__ import annotations

import json
import os

import pytest

from brainprog import paths
from brainprog.protocol.locking import RunLock
from brainprog.safety import write_atomic

HORSE = paths.sample_dir() / "weizmann_horse" / "images" / "horse001.jpg"
SWAN = paths.sample_dir() / "davis2016-blackswan"


@pytest.fixture
def config(tmp_path, small_set, tiny_config):
    return tiny_config(tmp_path / "tiny.toml", small_set(tmp_path / "set"))


def _other_experiment(folder):
    folder.mkdir()
    (folder / "experiment.json").write_text(json.dumps({"config": {"name": "other", "seed": 3}}))
    (folder / "notes.txt").write_text("mine")
    return folder


def test_demo_respects_the_lock_of_a_live_run(tmp_path, run_cli, expect_one_line):
    folder = _other_experiment(tmp_path / "live")
    with RunLock(folder):
        expect_one_line(run_cli("demo", "--quick", "--out", folder), str(folder), "in use by a live run")
    assert (folder / "notes.txt").read_text() == "mine" and (folder / "experiment.json").exists()


def test_demo_refuses_a_folder_of_another_experiment(tmp_path, run_cli, expect_one_line):
    folder = _other_experiment(tmp_path / "other")
    expect_one_line(run_cli("demo", "--quick", "--out", folder), str(folder), "started with seed 3")
    assert sorted(p.name for p in folder.iterdir()) == ["experiment.json", "notes.txt"]


def test_evolve_refuses_a_folder_of_another_experiment(tmp_path, config, run_cli, expect_one_line):
    folder = _other_experiment(tmp_path / "other")
    expect_one_line(run_cli("evolve", config, "--out", folder, "--quiet"), "holds an earlier experiment")
    assert sorted(p.name for p in folder.iterdir()) == ["experiment.json", "notes.txt"]


def test_evolve_resume_respects_the_lock_of_a_live_run(tmp_path, config, run_cli, expect_one_line):
    folder = _other_experiment(tmp_path / "live")
    with RunLock(folder):
        expect_one_line(run_cli("evolve", config, "--out", folder, "--resume"), "in use by a live run")
    assert (folder / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize(
    ("name", "needle"),
    [
        ("/tmp/brainprog-absolute", "plain folder name"),
        ("../escape", "plain folder name"),
        ("a/b", "plain folder name"),
        ("", "plain folder name"),
        (".hidden", "plain folder name"),
        ("x" * 101, "plain folder name"),
    ],
    ids=["absolute", "climbs", "separator", "empty", "hidden", "too-long"],
)
def test_a_config_name_never_becomes_a_path(
    tmp_path, monkeypatch, name, needle, run_cli, expect_one_line, small_set, tiny_config
):
    config = tiny_config(tmp_path / "named.toml", small_set(tmp_path / "set"))
    config.write_text(config.read_text().replace('name = "tiny"', f"name = {json.dumps(name)}"))
    monkeypatch.chdir(tmp_path)
    before = set(tmp_path.parent.iterdir())
    expect_one_line(run_cli("evolve", config, "--quiet"), str(config), needle)
    assert set(tmp_path.parent.iterdir()) == before and not (tmp_path / "results").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["evolve", "CONFIG", "--out", ""],
        ["detect", "--program", "itti", str(HORSE), "--out", ""],
        ["track", "--program", "itti", "--video", str(SWAN), "--out", ""],
        ["bench-trackers", "--videos", str(SWAN.parent), "--out", ""],
        ["demo", "--quick", "--out", ""],
    ],
    ids=["evolve", "detect", "track", "bench-trackers", "demo"],
)
def test_an_empty_out_is_not_the_working_directory(tmp_path, config, monkeypatch, argv, run_cli, expect_one_line):
    monkeypatch.chdir(tmp_path)
    before = sorted(tmp_path.iterdir())
    argv = [str(config) if a == "CONFIG" else a for a in argv]
    expect_one_line(run_cli(*argv), "--out", "working directory")
    assert sorted(tmp_path.iterdir()) == before


def _planted(tmp_path):
    """An output folder with a link to a file outside it, named like an output."""
    outside = tmp_path / "precious.txt"
    outside.write_text("keep")
    out = tmp_path / "out"
    out.mkdir()
    return out, outside


@pytest.mark.parametrize(
    ("argv", "link"),
    [
        (["evolve", "CONFIG", "--quiet", "--out", "OUT"], "folds.csv"),
        (["evolve", "CONFIG", "--quiet", "--out", "OUT"], "stacks"),
        (["detect", "--program", "itti", str(HORSE), "--out", "OUT"], "horse001_saliency.png"),
        (["track", "--program", "itti", "--video", str(SWAN), "--out", "OUT"], "summary.json"),
        (["bench-trackers", "--videos", str(SWAN.parent), "--trackers", "kcf", "--out", "OUT"], "trackers.csv"),
    ],
    ids=["evolve-file", "evolve-folder", "detect", "track", "bench-trackers"],
)
def test_a_symlink_planted_in_out_is_never_followed(tmp_path, config, argv, link, run_cli, expect_one_line):
    out, outside = _planted(tmp_path)
    (out / link).symlink_to(outside if "." in link else tmp_path)
    argv = [str(config) if a == "CONFIG" else str(out) if a == "OUT" else a for a in argv]
    expect_one_line(run_cli(*argv), str(out / link), "symbolic link")
    assert outside.read_text() == "keep"


@pytest.mark.parametrize(
    "argv",
    [
        ["evolve", "CONFIG", "--quiet", "--out", "FILE"],
        ["detect", "--program", "itti", str(HORSE), "--out", "FILE"],
        ["track", "--program", "itti", "--video", str(SWAN), "--out", "FILE"],
        ["bench-trackers", "--videos", str(SWAN.parent), "--trackers", "kcf", "--out", "FILE"],
        ["evolve", "CONFIG", "--quiet", "--out", "FILE/sub"],
        ["detect", "--program", "itti", str(HORSE), "--out", "FILE/sub"],
        ["track", "--program", "itti", "--video", str(SWAN), "--out", "FILE/sub"],
        ["bench-trackers", "--videos", str(SWAN.parent), "--trackers", "kcf", "--out", "FILE/sub"],
    ],
    ids=[
        "evolve-file",
        "detect-file",
        "track-file",
        "bench-file",
        "evolve-under-file",
        "detect-under-file",
        "track-under-file",
        "bench-under-file",
    ],
)
def test_an_out_that_is_no_folder_is_one_line_before_any_work(tmp_path, config, argv, run_cli, expect_one_line):
    blocker = tmp_path / "afile"
    blocker.write_text("not a folder")
    argv = [str(config) if a == "CONFIG" else a.replace("FILE", str(blocker)) for a in argv]
    line = expect_one_line(run_cli(*argv), str(blocker))
    assert "not a folder" in line or "cannot create" in line
    assert blocker.read_text() == "not a folder"


@pytest.mark.parametrize(
    ("target", "needle"),
    [("FILE/x.json", "cannot create its folder"), ("DIR", "not a regular file"), ("/dev/null", "not a regular file")],
    ids=["under-a-file", "a-folder", "a-device"],
)
def test_an_unwritable_json_path_is_refused_before_the_work(tmp_path, target, needle, run_cli, expect_one_line):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    target = target.replace("FILE", str(blocker)).replace("DIR", str(tmp_path))
    out = tmp_path / "maps"
    expect_one_line(run_cli("detect", "--program", "itti", HORSE, "--out", out, "--json", target), needle)
    assert not list(out.iterdir())


def test_export_under_a_file_is_one_line(tmp_path, run_cli, expect_one_line):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    expect_one_line(run_cli("export", "table7", "--out", blocker / "p.txt"), str(blocker), "cannot write")


def test_a_read_only_out_is_one_line(tmp_path, run_cli, expect_one_line, root_bypasses_permissions):
    locked = tmp_path / "ro"
    locked.mkdir()
    os.chmod(locked, 0o500)
    try:
        root_bypasses_permissions(locked)
        expect_one_line(run_cli("detect", "--program", "itti", HORSE, "--out", locked), str(locked))
    finally:
        os.chmod(locked, 0o700)


def test_a_failed_track_rerun_leaves_the_earlier_outputs_whole(tmp_path, run_cli, expect_one_line):
    """Family 6: a rerun that fails on a bad frame writes nothing into the folder (staging is discarded)."""
    import shutil

    video = tmp_path / "swan"
    for part in ("frames", "masks"):  # the first 5 frames of the sample swan
        (video / part).mkdir(parents=True)
        for path in sorted((SWAN / part).iterdir())[:5]:
            shutil.copy(path, video / part)
    out = tmp_path / "out"
    argv = ("track", "--video", video, "--tracker", "open", "--out", out)
    assert run_cli(*argv)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    last = sorted((video / "frames").iterdir())[-1]
    last.write_bytes(last.read_bytes()[:200])  # truncated JPEG: the rerun stops on it
    expect_one_line(run_cli(*argv), "truncated")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_failed_atomic_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "record.json"
    write_atomic(target, "old\n")
    with pytest.raises(TypeError):
        write_atomic(target, 3.0)  # neither text nor bytes: fails once the temporary file is open
    assert target.read_text() == "old\n" and [path.name for path in tmp_path.iterdir()] == ["record.json"]
    assert write_atomic(target, b"new", fsync=True).read_bytes() == b"new"
