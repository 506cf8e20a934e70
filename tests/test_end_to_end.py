"""End-to-end checks on the shipped sample and on the shared horse set."""

import json

import pytest

from brainprog.cli import main
from brainprog.paths import experiments_dir


def test_demo_experiment_end_to_end(tmp_path):
    out = tmp_path / "demo"
    assert main(["evolve", str(experiments_dir() / "demo.toml"), "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    for name in ("experiment.json", "folds.csv", "results.csv", "results.md", "baselines.csv", "usage.csv"):
        assert (out / name).is_file(), name
    for fold in range(5):
        folder = out / f"fold{fold}" / "run0"
        summary = json.loads((folder / "summary.json").read_text())
        assert 0.0 <= summary["test_f"] <= 1.0 and summary["train_f"] > 0.0
        for form in ("best.json", "best.py", "best.txt", "generations.csv", "config.json"):
            assert (folder / form).is_file(), form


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
