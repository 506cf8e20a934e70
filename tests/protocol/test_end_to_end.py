"""End-to-end checks on the shipped sample and on the shared horse set."""

import json

import pandas as pd
import pytest

from brainprog.cli import main
from brainprog.protocol.results import ResultsFolder

TINY = """
name = "tiny"
seed = 11
[data]
path = "{horses}"
resolution = [64, 48]
folds = 3
[protocol]
runs_per_fold = 1
final_runs = 1
[gp]
population = 10
generations = 3
"""


def _evolve(tmp_path, name: str, jobs: int, sample_dir, *, protocol: str = "") -> ResultsFolder:
    """TINY (``protocol``: lines added to its protocol table) run by the CLI into ``tmp_path/name``."""
    config = tmp_path / f"{name}.toml"
    text = TINY.replace("{horses}", str(sample_dir / "weizmann_horse"))
    config.write_text(text.replace("[protocol]", f"[protocol]\n{protocol}"))
    out = tmp_path / name
    assert main(["evolve", str(config), "--out", str(out), "--jobs", str(jobs), "--quiet"]) == 0
    return ResultsFolder(out)


def test_a_tiny_experiment_end_to_end_is_reproducible(tmp_path, sample_dir):
    """Every file of the layout is written, and the same config and seed give the same programs and
    numbers with one process and with two."""
    one = _evolve(tmp_path, "one", 1, sample_dir, protocol="pixel_classifier = true")
    two = _evolve(tmp_path, "two", 2, sample_dir)  # the baselines do not change the runs
    for name in ("experiment.json", "folds.csv", "results.csv", "results.md", "baselines.csv", "usage.csv"):
        assert (one.root / name).is_file(), name
    runs = one.runs()
    assert [(r.group, r.run) for r in runs] == [(0, 0), (1, 0), (2, 0)]
    for record in runs + one.runs(final=True):
        for form in ("best.json", "best.py", "best.txt", "generations.csv", "config.json"):
            assert (record.folder / form).is_file(), form
        assert 0.0 < record.train_f <= 1.0
    for a, b in zip(runs, two.runs(), strict=True):
        numbers = ("test_f", "nodes", "test_f_per_image")
        assert a.train_f == b.train_f and all(a.summary[k] == b.summary[k] for k in numbers)
        assert (a.folder / "best.txt").read_text() == (b.folder / "best.txt").read_text()
    baselines = json.loads((one.root / "fold0" / "baselines.json").read_text())
    assert 0.0 < baselines["pixel_classifier_test_f"] <= 1.0 and 0.0 < baselines["itti_test_f"] <= 1.0
    assert set(pd.read_csv(one.root / "results.csv").baselines) == {"itti ellipse pixel_classifier"}
    handed_on = one.handed_on()
    assert handed_on.group == "all" and (one.root / "best.json").read_text() == handed_on.program.read_text()


def test_score_of_a_run_on_its_test_fold_equals_the_recorded_test_f(tmp_path, sample_dir):
    folder = _evolve(tmp_path, "scored", 2, sample_dir)  # a job this small does not train the pixel classifier
    baselines = json.loads((folder.root / "fold0" / "baselines.json").read_text())
    assert "pixel_classifier_test_f" not in baselines and 0.0 < baselines["ellipse_test_f"] <= 1.0
    assert set(pd.read_csv(folder.root / "results.csv").baselines) == {"itti ellipse"}
    assert "pixel classifier was not trained" in (folder.root / "results.md").read_text()
    for record in folder.runs():
        result = tmp_path / f"fold{record.group}.json"
        argv = ["score", "--program", str(record.program), "--images", str(sample_dir / "weizmann_horse")]
        argv += ["--folds", str(folder.folds_csv), "--fold", str(record.group), "--json", str(result)]
        assert main(argv) == 0
        scores = json.loads(result.read_text())
        assert [row["f"] for row in scores["images"]] == record.summary["test_f_per_image"]
        assert scores["mean_f"] == record.summary["test_f"]


def test_itti_koch_on_all_shared_horses_matches_the_recorded_figure(shared_data, tmp_path):
    """benchmarks/RESULTS.md records mean F 0.543 for Itti-Koch on the 245 horses."""
    out = tmp_path / "itti.json"
    assert (
        main(
            [
                "score",
                "--program",
                "itti",
                "--images",
                str(shared_data / "images" / "weizmann_horse"),
                "--json",
                str(out),
            ]
        )
        == 0
    )
    result = json.loads(out.read_text())
    assert result["n"] == 245
    assert result["mean_f"] == pytest.approx(0.543, abs=0.0005)
