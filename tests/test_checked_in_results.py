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
    folder = ResultsFolder(root)
    assert (root / "best.json").read_text() == folder.handed_on().program.read_text()
