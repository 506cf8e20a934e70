"""Hardening catalogue: ``brainprog report`` writes only inside its folder and reports only whole inputs.

A planted link, an empty ``--out``, a table cut short, a word where a number belongs: one line,
exit 2, nothing written outside the output folder; names are escaped in both the page and its twin.
"""

from __future__ import annotations

import json
import os
import shutil

import pytest

from brainprog import paths
from brainprog.cli.main import main

SWAN = paths.sample_dir() / "davis2016-blackswan"
HOSTILE = '<img src=x onerror="alert(1)"><script>alert(2)</script>'


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    """A track folder of the sample swan (the open-loop tracker)."""
    out = tmp_path_factory.mktemp("tracked") / "t"
    assert main(["track", "--video", str(SWAN), "--tracker", "open", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def benched(tmp_path_factory):
    """A bench folder: KCF and the references on the sample swan."""
    out = tmp_path_factory.mktemp("benched") / "b"
    assert main(["bench-trackers", "--videos", str(SWAN.parent), "--trackers", "kcf", "--out", str(out)]) == 0
    return out


@pytest.fixture(params=["track", "bench"])
def folder(request, tracked, benched, tmp_path):
    """A copy of a track or a bench folder."""
    copy = tmp_path / request.param
    shutil.copytree(tracked if request.param == "track" else benched, copy)
    return copy


@pytest.mark.parametrize("link", ["report.html", "report.md", "figures", "figures/precision.png"])
def test_a_link_planted_in_the_report_folder_is_never_followed(
    expect_one_line, run_cli, folder, tmp_path, capsys, link
):
    outside = tmp_path / "precious.txt"
    outside.write_text("keep")
    (folder / "report" / "figures").mkdir(parents=True)
    if link == "figures":
        (folder / "report" / "figures").rmdir()
        (folder / "report" / link).symlink_to(tmp_path)
    else:
        (folder / "report" / link).symlink_to(outside)
    expect_one_line(run_cli("report", folder), str(folder / "report" / link), "symbolic link")
    assert outside.read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([folder.name, "precious.txt"])


def test_an_empty_out_is_not_the_working_directory(expect_one_line, run_cli, folder, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = sorted(tmp_path.iterdir())
    expect_one_line(run_cli("report", folder, "--out", ""), "--out", "working directory")
    assert sorted(tmp_path.iterdir()) == before


def test_an_out_that_is_a_file_is_one_line(expect_one_line, run_cli, folder, tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    expect_one_line(run_cli("report", folder, "--out", blocker), str(blocker), "not a folder")
    assert blocker.read_text() == "x"


def test_a_read_only_out_is_one_line(expect_one_line, root_bypasses_permissions, run_cli, folder, tmp_path, capsys):
    locked = tmp_path / "ro"
    locked.mkdir()
    os.chmod(locked, 0o500)
    try:
        root_bypasses_permissions(locked)
        expect_one_line(run_cli("report", folder, "--out", locked), str(locked))
    finally:
        os.chmod(locked, 0o700)


def test_a_report_written_twice_is_the_same(run_cli, folder, capsys):
    assert run_cli("report", folder)[0] == 0
    first = (folder / "report" / "report.md").read_text()
    assert run_cli("report", folder)[0] == 0
    assert (folder / "report" / "report.md").read_text() == first


def _cut(path, how):
    data = path.read_bytes()
    if how == "mid-line":
        path.write_bytes(data[: len(data) // 2 + 3])
    elif how == "at-a-line-end":
        lines = data.splitlines(keepends=True)
        path.write_bytes(b"".join(lines[: len(lines) - 2]))
    elif how == "no-last-newline":
        path.write_bytes(data.rstrip(b"\n"))
    else:
        path.write_bytes(b"")


CUTS = ["mid-line", "at-a-line-end", "no-last-newline", "empty"]


@pytest.mark.parametrize("how", CUTS)
def test_a_half_written_frames_csv_is_one_line(expect_one_line, run_cli, tracked, tmp_path, capsys, how):
    folder = tmp_path / "t"
    shutil.copytree(tracked, folder)
    _cut(folder / "frames.csv", how)
    expect_one_line(run_cli("report", folder), str(folder / "frames.csv"))
    assert not (folder / "report" / "report.html").exists()


@pytest.mark.parametrize("how", CUTS)
def test_a_half_written_trackers_csv_is_one_line(expect_one_line, run_cli, benched, tmp_path, capsys, how):
    folder = tmp_path / "b"
    shutil.copytree(benched, folder)
    _cut(folder / "trackers.csv", how)
    expect_one_line(run_cli("report", folder), str(folder / "trackers.csv"))
    assert not (folder / "report" / "report.html").exists()


def test_a_word_in_a_number_column_of_frames_csv_is_one_line(expect_one_line, run_cli, tracked, tmp_path, capsys):
    folder = tmp_path / "t"
    shutil.copytree(tracked, folder)
    lines = (folder / "frames.csv").read_text().splitlines()
    cells = lines[3].split(",")
    cells[2] = "abc"  # x
    lines[3] = ",".join(cells)
    (folder / "frames.csv").write_text("\n".join(lines) + "\n")
    expect_one_line(run_cli("report", folder), str(folder / "frames.csv"), "line 4", "'x'", "not a number")


def test_a_word_in_a_number_column_of_trackers_csv_is_one_line(expect_one_line, run_cli, benched, tmp_path, capsys):
    folder = tmp_path / "b"
    shutil.copytree(benched, folder)
    lines = (folder / "trackers.csv").read_text().splitlines()
    cells = lines[1].split(",")
    cells[2] = "lots"
    lines[1] = ",".join(cells)
    (folder / "trackers.csv").write_text("\n".join(lines) + "\n")
    expect_one_line(run_cli("report", folder), str(folder / "trackers.csv"), "line 2", "not a number")


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("otb_precision_20px", "high"),
        ("fps", [1, 2]),
        ("frames", "25"),
        ("otb_precision_curve", ["a", "b"]),
        ("trajectory", {"n": 3, "mean": ["x", 1.0]}),
        ("line_fit", "none"),
        ("size", True),
    ],
    ids=["string", "list", "frames-string", "curve", "nested", "not-an-object", "bool"],
)
def test_a_wrong_type_in_a_summary_is_one_line(
    expect_one_line, run_cli, tracked, benched, tmp_path, capsys, key, value
):
    for source, relative in ((tracked, "summary.json"), (benched, "runs/davis2016-blackswan/kcf/summary.json")):
        folder = tmp_path / source.name
        shutil.copytree(source, folder)
        summary = json.loads((folder / relative).read_text())
        summary[key] = value
        (folder / relative).write_text(json.dumps(summary))
        expect_one_line(run_cli("report", folder), str(folder / relative), key, "must be")


def test_a_summary_that_is_not_json_is_one_line(expect_one_line, run_cli, tracked, tmp_path, capsys):
    folder = tmp_path / "t"
    shutil.copytree(tracked, folder)
    (folder / "summary.json").write_text('{"frames": 25,')
    expect_one_line(run_cli("report", folder), str(folder / "summary.json"), "not valid JSON")


def test_names_are_escaped_in_the_page_and_its_twin(run_cli, tracked, tmp_path, capsys):
    folder = tmp_path / "t"
    shutil.copytree(tracked, folder)
    summary = json.loads((folder / "summary.json").read_text())
    summary["tracker"] = summary["sequence"] = HOSTILE
    (folder / "summary.json").write_text(json.dumps(summary))
    assert run_cli("report", folder)[0] == 0
    for name in ("report.html", "report.md"):
        text = (folder / "report" / name).read_text()
        assert "<script>alert" not in text and "<img src=x" not in text, name
        assert "&lt;script&gt;alert(2)" in text, name


def test_bench_names_are_escaped_in_the_twin(run_cli, benched, tmp_path, capsys):
    folder = tmp_path / "b"
    shutil.copytree(benched, folder)
    hostile = HOSTILE.replace('"', "")
    table = folder / "trackers.csv"
    table.write_text(table.read_text().replace("kcf", hostile))
    summary = folder / "runs" / "davis2016-blackswan" / "kcf" / "summary.json"
    summary.write_text(summary.read_text().replace('"kcf"', json.dumps(hostile)))
    assert run_cli("report", folder)[0] == 0
    assert "<script>" not in (folder / "report" / "report.md").read_text()


def test_a_folder_that_is_no_results_folder_is_one_line(expect_one_line, run_cli, tmp_path, capsys):
    expect_one_line(run_cli("report", tmp_path), str(tmp_path), "not a results folder")
    expect_one_line(run_cli("report", tmp_path / "missing"), "no such folder")
