"""``brainprog compare``: every method on the same folds and sequences, in one table."""

import csv
import json

import pytest

import brainprog
from brainprog.cli.main import main
from brainprog.protocol.comparison import GIVEN, IMAGE_METHODS, ROWS, TRACKER_METHODS


@pytest.fixture(scope="module")
def evolution(sample_dir, tmp_path_factory):
    """A small 3-fold evolution on the sample horses (its folds and per-fold best programs are compared)."""
    out = tmp_path_factory.mktemp("evolution") / "run"
    config = {
        "name": "tiny",
        "seed": 5,
        "data": {"path": str(sample_dir / "weizmann_horse"), "resolution": [40, 30], "folds": 3},
        "protocol": {"runs_per_fold": 1},
        "gp": {"population": 4, "generations": 1},
    }
    return brainprog.evolve(config, out=out)


def _config(tmp_path, sample_dir, evolution, **trackers) -> str:
    methods = ["itti-topdown", "frame-centre", "frozen"]
    text = f"""
name = "tiny-compare"
seed = 1
[images]
path = "{sample_dir / "weizmann_horse"}"
results = "{evolution.root}"
resolution = [40, 30]
methods = ["evolved", "itti", "itti-topdown", "itti-topdown-context", "central-ellipse"]
[trackers]
videos = "{sample_dir}"
sequences = ["davis2016-blackswan"]
teaching_frames = "0-2"
resolution = [107, 60]
methods = {json.dumps(trackers.get("methods", methods))}
"""
    path = tmp_path / "compare.toml"
    path.write_text(text)
    return str(path)


def test_compare_scores_every_method_on_the_same_folds_and_frames(sample_dir, evolution, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["compare", _config(tmp_path, sample_dir, evolution), "--out", str(out)]) == 0
    with (out / "images.csv").open() as handle:
        images = list(csv.DictReader(handle))
    assert {(r["fold"], r["method"]) for r in images} == {
        (str(f), m)
        for f in range(3)
        for m in ("evolved", "itti", "itti-topdown", "itti-topdown-context", "central-ellipse")
    }
    best = evolution.best_per_fold()
    for row in images:
        if row["method"] == "evolved":  # re-scored on its own test fold, the run's recorded test F
            assert float(row["mean_f"]) == best[int(row["fold"])].summary["test_f"]
    with (out / "trackers.csv").open() as handle:
        trackers = list(csv.DictReader(handle))
    assert [r["method"] for r in trackers] == ["itti-topdown", "frame-centre", "frozen"]
    record = json.loads((out / "compare.json").read_text())
    assert record["ran"]["sequences"] == ["davis2016-blackswan"] and record["ran"]["folds"] == [0, 1, 2]
    table = (out / "compare.md").read_text()
    assert GIVEN[("trackers", "frozen")] in table and GIVEN[("images", "itti-topdown")] in table
    assert "Pixel classifier" not in table and "Top-down Itti-Koch (papers/003 §4.2.1)" in table


def test_every_method_has_a_row_and_says_what_it_was_given():
    assert {m for _, m, _ in ROWS if m} == set(IMAGE_METHODS)
    assert {m for _, _, m in ROWS if m} == set(TRACKER_METHODS)
    assert set(GIVEN) == {("images", m) for m in IMAGE_METHODS} | {("trackers", m) for m in TRACKER_METHODS}


def test_a_bad_compare_config_is_one_line_and_exit_2(sample_dir, evolution, tmp_path, capsys):
    path = _config(tmp_path, sample_dir, evolution, methods=["itti", "deep-net"])
    assert main(["compare", path, "--only", "trackers", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown method 'deep-net'" in err and path in err
    (tmp_path / "extra.toml").write_text('name = "x"\ncolour = 1\n')
    assert main(["compare", str(tmp_path / "extra.toml")]) == 2
    assert "unknown key 'colour'" in capsys.readouterr().err


def test_the_checked_in_comparison_agrees_with_its_record_and_with_horse_5fold():
    from brainprog.paths import checkout_root
    from brainprog.protocol.comparison import markdown_table
    from brainprog.protocol.results import ResultsFolder

    root = checkout_root() / "results" / "compare"
    record = json.loads((root / "compare.json").read_text())
    assert (root / "compare.md").read_text() == markdown_table(record["rows"])
    with (root / "images.csv").open() as handle:
        evolved = {int(r["fold"]): float(r["mean_f"]) for r in csv.DictReader(handle) if r["method"] == "evolved"}
    best = ResultsFolder(checkout_root() / "results" / "horse_5fold_prior").best_per_fold()
    assert evolved == {fold: run.summary["test_f"] for fold, run in best.items()}


def test_quick_runs_the_first_sequences_and_a_missing_sequence_is_named(tmp_path):
    from brainprog.errors import ConfigError
    from brainprog.protocol.comparison import TrackerPart, tracker_sequences

    for name in ("davis2016-d", "davis2016-a", "davis2016-c", "otb-b"):
        (tmp_path / name).mkdir()
    part = TrackerPart(videos=str(tmp_path), quick_sequences=2)
    assert [p.name for p in tracker_sequences(part, quick=False)] == ["davis2016-a", "davis2016-c", "davis2016-d"]
    assert [p.name for p in tracker_sequences(part, quick=True)] == ["davis2016-a", "davis2016-c"]
    with pytest.raises(ConfigError, match="davis2016-x: no such sequence"):
        tracker_sequences(TrackerPart(videos=str(tmp_path), sequences=("davis2016-x",)), quick=False)


def test_the_evolved_tracker_row_runs_a_committee_and_names_its_rule_and_members(
    sample_dir, evolution, tmp_path, horse_committee
):
    path = _config(tmp_path, sample_dir, evolution, methods=["evolved"])
    with open(path, "a") as config:
        config.write(f'program = "{horse_committee}"\n')
    out = tmp_path / "out"
    assert main(["compare", path, "--only", "trackers", "--out", str(out)]) == 0
    row = json.loads((out / "compare.json").read_text())["rows"][0]
    assert row["tracker_method"] == "evolved" and row["sequences"] == 1 and 0.0 <= row["davis_j"] <= 1.0
    committee = "a committee of 5 programs, rule mean, weights 2, 1, 1, 1, 1, proto-object threshold 0.3"
    assert row["tracker_given"].startswith(GIVEN[("trackers", "evolved")] + "; " + committee + ": member 1 (fold 0")
    assert "member 5 (fold 4, run" in row["tracker_given"] and committee in (out / "compare.md").read_text()
