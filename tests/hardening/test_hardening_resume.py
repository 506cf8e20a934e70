"""Hardening catalogue: a resume never mixes two experiments.

Every file a resume relies on records what it was made with (the config's hash, the seed, the
data's fingerprint); a folder whose files disagree is refused with one line, and the README's
advice for a damaged file (delete it and ``--resume``) ends in the same results as before.
"""

from __future__ import annotations

import json
import shutil

import cv2
import pandas as pd
import pytest

from brainprog.cli.main import main


def _two_folds(small_set, tiny_config, root, seed=1):
    config = tiny_config(root / "tiny.toml", small_set(root / "set"))
    config.write_text(
        config.read_text().replace("test_folds = [0]", "test_folds = [0, 1]").replace("seed = 1", f"seed = {seed}")
    )
    return config


@pytest.fixture(scope="module")
def finished(small_set, tiny_config, tmp_path_factory):
    """A finished experiment over folds 0 and 1 (seed 1), copied by each test that changes it."""
    root = tmp_path_factory.mktemp("resume")
    config = _two_folds(small_set, tiny_config, root)
    assert main(["evolve", str(config), "--out", str(root / "out"), "--quiet"]) == 0
    return root


@pytest.fixture(scope="module")
def other(small_set, tiny_config, tmp_path_factory):
    """Another finished experiment on the same images (seed 3), to take files from."""
    root = tmp_path_factory.mktemp("other")
    config = _two_folds(small_set, tiny_config, root, seed=3)
    assert main(["evolve", str(config), "--out", str(root / "out"), "--quiet"]) == 0
    return root / "out"


@pytest.fixture
def copy(finished, tmp_path):
    """The finished experiment copied, with fold 1 removed as if the job had been killed before it.

    Its config is a copy to edit; its images are the experiment's own (a config names them by
    their absolute path), put back as they were after the test.
    """
    out = tmp_path / "out"
    shutil.copytree(finished / "out", out)
    shutil.rmtree(out / "fold1")
    shutil.copytree(finished / "set", tmp_path / "set-backup")
    shutil.copyfile(finished / "tiny.toml", tmp_path / "tiny.toml")
    yield tmp_path / "tiny.toml", out
    shutil.rmtree(finished / "set")
    shutil.copytree(tmp_path / "set-backup", finished / "set")


def _resume(run_cli, config, out, *extra):
    return run_cli("evolve", config, "--out", out, "--resume", "--quiet", *extra)


def _files(out):
    return {p.relative_to(out): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def _results(out):
    """The results table but its timings."""
    return pd.read_csv(out / "results.csv").drop(columns="evolution_seconds").to_csv()


def _flip(image):
    cv2.imwrite(str(image), cv2.flip(cv2.imread(str(image)), 1))  # same name and size, other pixels


def test_changed_images_with_the_stacks_deleted_are_refused(run_cli, expect_one_line, finished, copy, capsys):
    config, out = copy
    _flip(finished / "set" / "images" / "horse001.jpg")
    shutil.rmtree(out / "stacks")
    before = _files(out)
    expect_one_line(_resume(run_cli, config, out), str(out), "data in", "changed")
    assert _files(out) == before


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (("population = 6", "population = 10"), "another config"),
        (("seed = 1", "seed = 99"), "seed 1 (this resume: seed 99)"),
        (("generations = 1", "generations = 2"), "another config"),
        (("resolution = [64, 48]", "resolution = [80, 60]"), "another config"),
        (("folds = 3", "folds = 4"), "another config"),
    ],
    ids=["population", "seed", "generations", "resolution", "folds"],
)
def test_a_resume_without_experiment_json_under_another_config_is_refused(
    run_cli, expect_one_line, copy, capsys, edit, needle
):
    config, out = copy
    (out / "experiment.json").unlink()
    config.write_text(config.read_text().replace(*edit))
    before = _files(out)
    line = expect_one_line(_resume(run_cli, config, out), needle, "mix two experiments")
    assert str(out) in line and not (out / "fold1").exists() and _files(out) == before


def test_a_seed_option_without_experiment_json_is_checked_too(run_cli, expect_one_line, copy, capsys):
    config, out = copy
    (out / "experiment.json").unlink()
    expect_one_line(_resume(run_cli, config, out, "--seed", "99"), "seed 1 (this resume: seed 99)")


def test_changed_images_without_experiment_json_are_refused(run_cli, expect_one_line, finished, copy, capsys):
    config, out = copy
    (out / "experiment.json").unlink()
    _flip(finished / "set" / "images" / "horse011.jpg")
    expect_one_line(_resume(run_cli, config, out), "other data")


@pytest.mark.parametrize("seeded", [True, False], ids=["seed-in-config", "seed-taken-from-the-runs"])
def test_a_deleted_experiment_json_is_rebuilt_when_everything_agrees(run_cli, finished, copy, capsys, seeded):
    config, out = copy
    (out / "experiment.json").unlink()
    if not seeded:
        config.write_text(config.read_text().replace("seed = 1\n", ""))
    code, lines = _resume(run_cli, config, out)
    assert code == 0, lines
    assert json.loads((out / "experiment.json").read_text())["seed"] == 1
    assert _results(out) == _results(finished / "out")


@pytest.mark.parametrize(
    "taken",
    [
        "fold1/run0",
        "fold1/run0/summary.json",
        "fold1/run0/config.json",
        "fold1/baselines.json",
        "fold0/baselines.json",
        "fold0/run0/summary.json",
        "stacks",
    ],
    ids=["a-whole-run", "a-summary", "a-run-config", "baselines-new-fold", "baselines", "summary-replaced", "stacks"],
)
def test_a_file_of_another_experiment_is_refused(run_cli, expect_one_line, copy, other, capsys, taken):
    config, out = copy
    source, target = other / taken, out / taken
    if target.is_dir():
        shutil.rmtree(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    (shutil.copytree if source.is_dir() else shutil.copyfile)(source, target)
    before = _files(out)
    expect_one_line(_resume(run_cli, config, out), "made with seed 3 (this resume: seed 1)", "mix two experiments")
    assert _files(out) == before


def test_a_checkpoint_of_another_experiment_is_refused(run_cli, expect_one_line, copy, other, capsys):
    config, out = copy
    (out / "fold0" / "run0" / "summary.json").unlink()
    (out / "fold0" / "run0" / "config.json").unlink()
    shutil.copyfile(other / "fold0" / "run0" / "checkpoint.json", out / "fold0" / "run0" / "checkpoint.json")
    line = expect_one_line(_resume(run_cli, config, out), "checkpoint made with another config, seed or data")
    assert str(out / "fold0" / "run0" / "checkpoint.json") in line
    assert not (out / "fold0" / "run0" / "summary.json").exists() and not (out / ".lock").exists()


@pytest.mark.parametrize(
    "relative",
    ["fold0/run0/summary.json", "fold0/run0/config.json", "fold0/baselines.json", "stacks/made_with.json"],
    ids=["summary", "config", "baselines", "stacks"],
)
def test_a_file_that_records_nothing_cannot_prove_one_experiment(run_cli, expect_one_line, copy, capsys, relative):
    config, out = copy
    target = out / relative
    record = json.loads(target.read_text())
    record.pop("made_with")
    target.write_text(json.dumps(record))
    expect_one_line(_resume(run_cli, config, out), str(target), "cannot be proven to hold one experiment")


def test_stacks_without_their_record_cannot_prove_one_experiment(run_cli, expect_one_line, copy, capsys):
    config, out = copy
    (out / "stacks" / "made_with.json").unlink()
    expect_one_line(_resume(run_cli, config, out), str(out / "stacks" / "made_with.json"), "cannot be proven")


@pytest.mark.parametrize(
    "damaged",
    ["experiment.json", "fold0/run0/summary.json", "fold0/run0/checkpoint.json", "stacks", "fold0/baselines.json"],
    ids=["experiment", "summary", "checkpoint", "stacks", "baselines"],
)
def test_the_readme_advice_for_a_damaged_file_ends_in_the_same_results(run_cli, finished, copy, capsys, damaged):
    """Delete the named file (the stacks' folder for a stack) and --resume: that step is redone, nothing mixed."""
    config, out = copy
    if damaged.endswith("checkpoint.json"):
        (out / "fold0" / "run0" / "summary.json").unlink()
    target = out / damaged
    shutil.rmtree(target) if target.is_dir() else target.unlink()
    code, lines = _resume(run_cli, config, out)
    assert code == 0, lines
    assert _results(out) == _results(finished / "out")
    recorded = json.loads((out / "experiment.json").read_text())
    assert recorded["made_with"] == json.loads((out / "fold1" / "run0" / "config.json").read_text())["made_with"]


def test_a_resume_with_changed_images_keeps_the_recorded_fingerprint(run_cli, expect_one_line, finished, copy, capsys):
    config, out = copy
    recorded = json.loads((out / "experiment.json").read_text())["data"]["fingerprint"]
    _flip(finished / "set" / "images" / "horse001.jpg")
    expect_one_line(_resume(run_cli, config, out), "changed")
    assert json.loads((out / "experiment.json").read_text())["data"]["fingerprint"] == recorded
