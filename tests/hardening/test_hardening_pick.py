"""Hardening catalogue: ``brainprog pick`` trusts no row of a front.csv.

A member's program must be a regular file of its run's own ``front/`` folder, every row whole and
every score a finite number; anything else is one line naming the file and the row.
"""

from __future__ import annotations

import json
import shutil

import pytest

from brainprog.cli.main import main

FRONT = "fold0/run0/front.csv"


@pytest.fixture(scope="module")
def evolved(small_set, tiny_config, tmp_path_factory):
    """Two finished two-objective experiments: the one picked from, and another beside it."""
    root = tmp_path_factory.mktemp("pick")
    data = small_set(root / "set")
    for name, seed in (("out", 1), ("other", 3)):
        config = tiny_config(root / f"{name}.toml", data, gp='objectives = ["f", "ms"]')
        config.write_text(config.read_text().replace("seed = 1", f"seed = {seed}"))
        assert main(["evolve", str(config), "--out", str(root / name), "--quiet"]) == 0
    return root


@pytest.fixture
def out(evolved, tmp_path):
    shutil.copytree(evolved / "out", tmp_path / "out")
    shutil.copytree(evolved / "other", tmp_path / "other")
    return tmp_path / "out"


def _edit(out, line, column, value):
    """Set ``column`` of the front.csv row on ``line`` (1 is the header)."""
    path = out / FRONT
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[line - 1].split(",")
    cells[header.index(column)] = value
    lines[line - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_pick_picks_from_a_whole_front(run_cli, out, capsys):
    code, _ = run_cli("pick", out, "--fps", "1", "--json", out.parent / "p.json")
    assert code == 0 and json.loads((out.parent / "p.json").read_text())["picked"]["program"].startswith("fold0/")


@pytest.mark.parametrize(
    ("program", "needle"),
    [
        ("../../../other/fold0/run0/front/m00.json", "not a file of the run's front/ folder"),
        ("front/../../../../other/fold0/run0/front/m00.json", "not a file of the run's front/ folder"),
        ("ABSOLUTE", "not a file of the run's front/ folder"),
        ("front/m99.json", "not a regular file"),
        ("front/.hidden.json", "not a file of the run's front/ folder"),
        ("front/m00.txt", "not a file of the run's front/ folder"),
        ("best.json", "not a file of the run's front/ folder"),
        ("", "not a file of the run's front/ folder"),
    ],
    ids=["climbs", "climbs-from-front", "absolute", "missing", "hidden", "not-json", "outside-front", "empty"],
)
def test_a_member_path_outside_its_front_folder_is_refused(expect_one_line, run_cli, out, capsys, program, needle):
    program = program.replace("ABSOLUTE", str(out.parent / "other" / "fold0" / "run0" / "front" / "m00.json"))
    path = _edit(out, 2, "program", program)
    expect_one_line(run_cli("pick", out, "--fps", "1"), str(path), "line 2", needle)


def test_a_member_that_is_a_link_is_refused(expect_one_line, run_cli, out, capsys):
    member = out / "fold0" / "run0" / "front" / "m00.json"
    member.unlink()
    member.symlink_to(out.parent / "other" / "fold0" / "run0" / "front" / "m00.json")
    expect_one_line(run_cli("pick", out, "--fps", "1"), str(out / FRONT), "symbolic link")


@pytest.mark.parametrize(
    ("column", "value"),
    [("test_f", "nan"), ("test_f", ""), ("train_f", "inf"), ("predicted_ms", "fast"), ("nodes", "")],
    ids=["nan", "empty-test-f", "inf", "word", "empty-nodes"],
)
def test_a_score_that_is_no_finite_number_is_refused(expect_one_line, run_cli, out, capsys, column, value):
    path = _edit(out, 2, column, value)
    expect_one_line(run_cli("pick", out, "--fps", "1"), str(path), "line 2", column, "not a finite number")


@pytest.mark.parametrize("how", ["short-row", "cut-mid-line", "empty", "header-only-cut"])
def test_a_cut_short_front_is_refused(expect_one_line, run_cli, out, capsys, how):
    path = out / FRONT
    text = path.read_text()
    if how == "short-row":
        text += "2,0.3,0.3\n"
    elif how == "cut-mid-line":
        text = text[: len(text) - 10]
    elif how == "empty":
        text = ""
    else:
        text = text.splitlines()[0][:20]
    path.write_text(text)
    expect_one_line(run_cli("pick", out, "--fps", "1"), str(path))


def test_a_front_without_a_column_is_refused(expect_one_line, run_cli, out, capsys):
    path = out / FRONT
    lines = [",".join(line.split(",")[:-1]) for line in path.read_text().splitlines()]
    path.write_text("\n".join(lines) + "\n")
    expect_one_line(run_cli("pick", out, "--fps", "1"), str(path), "without the column 'program'")


@pytest.mark.parametrize("how", ["folder", "missing"])
def test_a_front_that_is_no_file_is_refused(expect_one_line, run_cli, out, capsys, how):
    path = out / FRONT
    path.unlink()
    if how == "folder":
        path.mkdir()
    expect_one_line(run_cli("pick", out, "--fps", "1"), str(path), "folder" if how == "folder" else "no such")
