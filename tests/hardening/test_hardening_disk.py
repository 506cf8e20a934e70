"""Hardening catalogue: a full disk is one line naming the file that could not be written.

Each case writes into a small tmpfs filled to the brim (mounting one needs the privilege to;
elsewhere the cases are skipped); an evolution stopped by a full disk continues with ``--resume``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from brainprog import paths

SAMPLE = paths.sample_dir()
HORSE = SAMPLE / "weizmann_horse"
SWAN = SAMPLE / "davis2016-blackswan"


@pytest.fixture(scope="module")
def disk(tmp_path_factory):
    """A 512 KB tmpfs (skipped where it cannot be mounted)."""
    where = tmp_path_factory.mktemp("disk")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(where)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs the privilege)")
    yield where
    subprocess.run(["umount", "--lazy", str(where)], check=True)  # memory-mapped stacks may still be open


def _fill(disk, leave: int = 0):
    """Empty ``disk``, then fill it up to ``leave`` bytes short of full."""
    for entry in disk.iterdir():
        shutil.rmtree(entry) if entry.is_dir() else entry.unlink()
    with open(disk / "filler", "wb", buffering=0) as handle:
        try:
            while True:
                handle.write(b"\0" * 4096)
        except OSError:
            pass
    if leave:
        with open(disk / "filler", "r+b") as handle:
            handle.truncate(max(0, (disk / "filler").stat().st_size - leave))


@pytest.fixture(scope="module")
def finished_track(tmp_path_factory):
    out = tmp_path_factory.mktemp("track") / "t"
    assert (
        subprocess.run(
            [sys.executable, "-m", "brainprog", "track", "--video", SWAN, "--tracker", "kcf", "--out", out]
        ).returncode
        == 0
    )
    return out


VERBS = {
    "detect": ["detect", "--program", "itti", HORSE / "images" / "horse001.jpg", "--out", "DISK/d"],
    "score-json": ["score", "--images", HORSE, "--resolution", "32x24", "--json", "DISK/s.json"],
    "export": ["export", "table7", "--out", "DISK/p.py"],
    "track": ["track", "--video", SWAN, "--tracker", "kcf", "--out", "DISK/t"],
    "fixations": ["fixations", "--video", SWAN, "--out", "DISK/f"],
    "bench-trackers": ["bench-trackers", "--videos", SAMPLE, "--trackers", "kcf", "--out", "DISK/b"],
    "report": ["report", "TRACK", "--out", "DISK/r"],
    "evolve": ["evolve", "CONFIG", "--out", "DISK/e", "--quiet"],
    "demo": ["demo", "--quick", "--out", "DISK/demo"],
}


@pytest.mark.parametrize("verb", list(VERBS))
def test_a_full_disk_is_one_line_naming_the_file(
    expect_one_line, run_cli, small_set, tiny_config, disk, finished_track, tmp_path, capsys, verb
):
    config = tiny_config(tmp_path / "tiny.toml", small_set(tmp_path / "set"))
    _fill(disk)
    argv = [str(a).replace("DISK", str(disk)).replace("TRACK", str(finished_track)) for a in VERBS[verb]]
    argv = [str(config) if a == "CONFIG" else a for a in argv]
    line = expect_one_line(run_cli(*argv), "No space left on device")
    assert line.startswith(f"brainprog: error: {disk}/"), line


def test_an_evolution_stopped_by_a_full_disk_continues_with_resume(
    expect_one_line, run_cli, small_set, tiny_config, disk, tmp_path, capsys
):
    config = tiny_config(tmp_path / "tiny.toml", small_set(tmp_path / "set"))
    _fill(disk, leave=96 * 1024)
    out = disk / "e"
    line = expect_one_line(run_cli("evolve", config, "--out", out, "--quiet"), "No space left on device")
    assert line.startswith(f"brainprog: error: {out}/"), line
    assert not (out / ".lock").exists() and not list(out.rglob("*.tmp"))
    (disk / "filler").unlink()
    code, lines = run_cli("evolve", config, "--out", out, "--quiet", "--resume")
    assert code == 0, lines
    assert (out / "results.csv").is_file()
