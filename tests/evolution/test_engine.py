"""The evolutionary engine: determinism, parallel equivalence, worst fitness, resume after SIGKILL."""

import csv
import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from brainprog.ads.saliency import StreamParams
from brainprog.datasets.images import ImageSet
from brainprog.evolution.engine import evolve, load_checkpoint
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.fitness import WORST, score_image
from brainprog.evolution.settings import GPConfig
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.variation import random_program
from brainprog.primitives import PRIMITIVES
from brainprog.programs.json_form import tree_from_nested
from brainprog.programs.trees import Program

TINY_GP = GPConfig(population=6, generations=3, init_max_depth=3)


@pytest.fixture(scope="module")
def stack(tmp_path_factory, sample_dir):
    images, masks = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(48, 36))
    return ImageStack.write(tmp_path_factory.mktemp("stack"), "train", images[:6], masks[:6])


def _run(stack, seed, jobs=1):
    evaluator = Evaluator(stack, StreamParams(), jobs=jobs)
    return evolve(TINY_GP, np.random.SeedSequence(seed), evaluator)


def _without_time(stats):
    return [{k: v for k, v in row.items() if k != "seconds"} for row in stats]


def test_same_seed_gives_same_best_program_and_statistics(stack):
    first, second = _run(stack, 11), _run(stack, 11)
    assert first.best.program.key() == second.best.program.key()
    assert _without_time(first.stats) == _without_time(second.stats)


def test_different_seeds_explore_differently(stack):
    assert _run(stack, 11).best.program.key() != _run(stack, 12).best.program.key()


def test_parallel_evaluation_gives_identical_scores(stack):
    programs = [random_program(np.random.default_rng(i), 1, 4) for i in range(8)]
    serial = Evaluator(stack, StreamParams(), jobs=1).scores(programs)
    parallel = Evaluator(stack, StreamParams(), jobs=2).scores(programs)
    uncached = Evaluator(stack, StreamParams(), jobs=1, cache_bytes=0).scores(programs)
    for a, b, c in zip(serial, parallel, uncached):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)


def _program(efi, evo_c="Ir"):
    trees = [
        tree_from_nested("Ir", "EVO_O"),
        tree_from_nested(evo_c, "EVO_C"),
        tree_from_nested("Ir", "EVO_S"),
        tree_from_nested(efi, "EFI"),
    ]
    return Program(trees)


def test_constant_map_gets_the_worst_fitness(stack):
    images, masks = stack.arrays()
    flat = _program(["sub", "CM_I", "CM_I"])
    assert score_image(flat, images[0], masks[0], StreamParams()) == WORST


def test_failing_primitive_gets_the_worst_fitness_without_stopping(stack, monkeypatch):
    def broken(a):
        raise ValueError("numeric trouble")

    monkeypatch.setitem(PRIMITIVES, "thresh", dataclasses.replace(PRIMITIVES["thresh"], function=broken))
    images, masks = stack.arrays()
    program = _program(["add", "CM_I", "CM_C"], evo_c=["thresh", "Ir"])
    assert score_image(program, images[0], masks[0], StreamParams()) == WORST


def test_checkpoint_holds_the_whole_state(stack, tmp_path):
    evaluator = Evaluator(stack, StreamParams())
    state = evolve(TINY_GP, np.random.SeedSequence(5), evaluator, checkpoint=tmp_path / "ck.json")
    again = load_checkpoint(tmp_path / "ck.json")
    assert again.generation == state.generation == TINY_GP.generations
    assert again.best.program.key() == state.best.program.key()
    assert again.rng.bit_generator.state == state.rng.bit_generator.state


CONFIG = """
name = "tiny"
seed = 3
[data]
path = "{sample}"
resolution = [40, 30]
folds = 3
[protocol]
test_folds = [1]
runs_per_fold = 1
[gp]
population = 8
generations = 6
init_max_depth = 3
"""


def _evolve_cmd(config, out, *extra):
    return [sys.executable, "-m", "brainprog", "evolve", str(config), "--out", str(out), "--quiet", *extra]


def _tiny_config(tmp_path, sample_dir, *, generations: int = 6):
    """CONFIG on the shipped sample with ``generations`` generations, written to ``tmp_path/tiny.toml``."""
    config = tmp_path / "tiny.toml"
    config.write_text(
        CONFIG.replace("{sample}", str(sample_dir / "weizmann_horse")).replace(
            "generations = 6", f"generations = {generations}"
        )
    )
    return config


def _generations(path):
    with open(path) as handle:
        return [{k: v for k, v in row.items() if k != "seconds"} for row in csv.DictReader(handle)]


def test_resume_after_sigkill_matches_an_uninterrupted_run(tmp_path, sample_dir, run_killed):
    config = _tiny_config(tmp_path, sample_dir)
    whole = tmp_path / "whole"
    subprocess.run(_evolve_cmd(config, whole), check=True, capture_output=True)

    killed = tmp_path / "killed"
    run_killed(_evolve_cmd(config, killed), checkpoints=3)  # generations 0, 1 and 2 are checkpointed
    assert json.loads((killed / "fold1" / "run0" / "checkpoint.json").read_text())["generation"] == 2
    assert not (killed / "fold1" / "run0" / "summary.json").exists()

    refused = subprocess.run(_evolve_cmd(config, killed), capture_output=True, text=True)
    assert refused.returncode == 2 and "--resume" in refused.stderr

    subprocess.run(_evolve_cmd(config, killed, "--resume"), check=True, capture_output=True)
    run_whole, run_killed = whole / "fold1" / "run0", killed / "fold1" / "run0"
    assert (
        json.loads((run_killed / "best.json").read_text())["trees"]
        == json.loads((run_whole / "best.json").read_text())["trees"]
    )
    assert _generations(run_killed / "generations.csv") == _generations(run_whole / "generations.csv")
    summary = json.loads((run_killed / "summary.json").read_text())
    assert summary["test_f"] == json.loads((run_whole / "summary.json").read_text())["test_f"]


def test_a_live_run_locks_its_results_folder(tmp_path):
    from brainprog.errors import RunDirError
    from brainprog.protocol.locking import RunLock

    with RunLock(tmp_path):
        with pytest.raises(RunDirError, match="in use by a live run"):
            with RunLock(tmp_path):
                pass
    (tmp_path / ".lock").write_text("999999999")  # a dead owner: the stale lock is taken over
    with RunLock(tmp_path):
        assert (tmp_path / ".lock").read_text().split()[0] == str(os.getpid())


def test_usage_table_counts_only_trees_the_efi_reads():
    from brainprog.protocol.tables import usage_table

    program = _program(["add", "CM_I", "CM_C"], evo_c=["sqrt", "Ig"])
    table = usage_table([program, program])
    names = set(zip(table.kind, table.name))
    assert ("EVO_C", "sqrt") in names and ("EVO_C", "Ig") in names and ("EFI", "add") in names
    assert not any(kind in ("EVO_O", "EVO_S") for kind in table.kind)
    row = table[(table.kind == "EFI") & (table.name == "add")].iloc[0]
    assert row["count"] == 2 and row["programs"] == 1.0


def test_resuming_a_finished_experiment_adds_to_its_wall_time(tmp_path, sample_dir):
    from brainprog.cli import main

    config = _tiny_config(tmp_path, sample_dir, generations=1)
    out = tmp_path / "out"
    assert main(_evolve_cmd(config, out)[3:]) == 0
    first = json.loads((out / "experiment.json").read_text())
    assert main(_evolve_cmd(config, out, "--resume")[3:]) == 0
    again = json.loads((out / "experiment.json").read_text())
    resumed = again["finished"] - again["started"]
    assert first["wall_seconds"] > 0  # so that the sum below holds only if that session is counted
    assert again["wall_seconds"] == pytest.approx(first["wall_seconds"] + resumed, abs=0.02)


def test_resume_refuses_another_seed_or_config_and_an_unset_pixel_classifier_yields(tmp_path, sample_dir, capsys):
    from brainprog.cli import main

    config = _tiny_config(tmp_path, sample_dir, generations=1)
    unset = config.read_text()
    config.write_text(unset.replace("[protocol]", "[protocol]\npixel_classifier = true"))
    out = tmp_path / "out"
    argv = ["evolve", str(config), "--out", str(out), "--quiet"]
    assert main(argv) == 0
    assert main([*argv, "--resume", "--seed", "4"]) == 2 and "started with seed 3" in capsys.readouterr().err
    record = json.loads((out / "experiment.json").read_text())
    assert record["config"]["protocol"]["pixel_classifier"] is True
    config.write_text(unset)  # the key left out: unset yields to the recorded value
    assert main([*argv, "--resume"]) == 0, capsys.readouterr().err
    text = config.read_text()
    for changed in (text.replace("[protocol]", "[protocol]\npixel_classifier = false"), text.replace("= 8", "= 9")):
        config.write_text(changed)
        assert main([*argv, "--resume"]) == 2 and "different config" in capsys.readouterr().err
