"""Every checked-in result re-scores to the numbers it recorded, and its top-level best is the one handed on."""

import json
from pathlib import Path

import pytest

from brainprog.datasets.folds import read_folds_csv
from brainprog.datasets.images import ImageSet
from brainprog.paths import checkout_root
from brainprog.protocol.config import config_from_dict
from brainprog.protocol.experiment import config_dataset
from brainprog.protocol.results import ResultsFolder
from brainprog.protocol.scoring import score_image_set
from brainprog.safety import plain_name
from brainprog.tracking.detectors import resolve_detector

RESULTS = sorted(p.parent for p in (checkout_root() / "results").glob("*/experiment.json"))


def _dataset(folder: ResultsFolder) -> ImageSet:
    return config_dataset(config_from_dict(json.loads(folder.experiment_json.read_text())["config"]))


@pytest.mark.parametrize("root", RESULTS, ids=[p.name for p in RESULTS])
def test_the_best_run_of_every_fold_rescores_to_its_recorded_test_f(root: Path, shared_data):
    folder = ResultsFolder(root)
    dataset = _dataset(folder)
    mapping, _ = read_folds_csv(folder.folds_csv)
    for fold, record in folder.best_per_fold().items():
        test = dataset.subset([stem for stem, f in mapping.items() if f == fold])
        result = score_image_set(resolve_detector(str(record.program)), test)
        assert [row["f"] for row in result["images"]] == record.summary["test_f_per_image"], (root.name, fold)
        assert result["mean_f"] == record.summary["test_f"]


@pytest.mark.parametrize("root", RESULTS, ids=[p.name for p in RESULTS])
def test_the_top_level_best_program_is_the_one_handed_on(root: Path):
    """OUT/best.* is the best (final) run's program, or the final runs' committee where it is handed on."""
    folder = ResultsFolder(root)
    handed_on = folder.committee_folder("all").best.with_suffix(".json") if folder.committee_handed_on() else None
    assert (root / "best.json").read_text() == (handed_on or folder.handed_on().program).read_text()


def test_each_results_folder_is_named_after_the_config_that_made_it(checked_in_results):
    """``brainprog evolve experiments/NAME.toml`` writes ``results/NAME/``: every checked-in experiment and
    sweep folder is its config's name, and every config's name is its file's."""
    from brainprog.protocol.config import read_config_data

    experiments = checkout_root() / "experiments"
    for path in sorted(experiments.glob("*.toml")):
        assert read_config_data(path)["name"] == path.stem, path
    for root in (root for root in RESULTS if root.name in checked_in_results):
        assert json.loads((root / "experiment.json").read_text())["config"]["name"] == root.name
        assert (experiments / f"{root.name}.toml").is_file(), root
    for table in sorted(
        t for t in (checkout_root() / "results").glob("*/sweep.csv") if t.parent.name in checked_in_results
    ):
        assert (experiments / f"{table.parent.name}.toml").is_file(), table.parent
        points = {p.parent.name for p in table.parent.glob("*/experiment.json")}
        labels = [line.split(",")[0] for line in table.read_text().splitlines()[1:]]
        assert points == {plain_name(label) for label in labels} and "default" in points


def test_no_checked_in_name_needs_quoting_in_a_shell():
    import re
    import subprocess

    listed = subprocess.run(["git", "ls-files"], cwd=checkout_root(), capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    odd = [name for name in listed.stdout.splitlines() if not re.fullmatch(r"[A-Za-z0-9._/+-]+", name)]
    assert not odd, odd[:5]
