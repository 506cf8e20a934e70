"""The levers of the 'better evolved programs' issue: selection, islands, seeding, stops, thresholds, fitness."""

import json
import shutil
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest

from brainprog.ads.saliency import StreamParams
from brainprog.datasets.images import ImageSet
from brainprog.errors import ConfigError, RunDirError
from brainprog.evolution import selection
from brainprog.evolution.engine import (
    ITTI_SEED,
    Individual,
    Island,
    RunState,
    evolve,
    initial_programs,
    load_checkpoint,
    save_checkpoint,
    seed_program,
)
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.fitness import image_metrics, score_image
from brainprog.evolution.settings import GPConfig
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.variation import random_program
from brainprog.programs.files import load_program_file
from brainprog.protocol.baselines import baseline_scores
from brainprog.protocol.config import config_from_dict, sweep_points

TINY = dict(population=6, generations=3, init_max_depth=3)


@pytest.fixture(scope="module")
def stacks(tmp_path_factory, sample_dir):
    images, masks = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(48, 36))
    folder = tmp_path_factory.mktemp("stacks")
    return ImageStack.write(folder, "train", images[:8], masks[:8]), ImageStack.write(
        folder, "test", images[8:16], masks[8:16]
    )


@dataclass
class Scored:
    scores: np.ndarray
    nodes: int = 1

    def rank_key(self):
        return (float(self.scores.mean()), -self.nodes)


def test_lexicase_picks_specialists_that_tournament_never_picks():
    # two specialists (perfect on one image each), a generalist with the best mean, two failures
    rows = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.6, 0.6, 0.6], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    population = [Scored(np.array(row)) for row in rows]
    rng = np.random.default_rng(0)
    picked = selection.lexicase(population, rng, 300)
    counts = [sum(p is ind for p in picked) for ind in population]
    assert all(c > 50 for c in counts[:3]) and counts[3] == counts[4] == 0
    tournament = [selection.tournament(population, rng, 3) for _ in range(300)]
    assert sum(p is population[0] for p in tournament) < sum(p is population[2] for p in tournament)


def test_epsilon_is_the_median_absolute_deviation_and_keeps_near_ties():
    table = np.array([[0.5, 1.0], [0.52, 0.0], [0.9, 0.0], [0.1, 0.0]])
    np.testing.assert_allclose(selection.median_absolute_deviation(table), [0.2, 0.0])
    # on image 0 the epsilon (0.2) keeps 0.9 and... only values >= 0.7, so the third individual wins it
    population = [Scored(row) for row in table]
    picked = selection.lexicase(population, np.random.default_rng(1), 200, cases=np.array([0]))
    assert {id(p) for p in picked} == {id(population[2])}


def test_lexicase_ties_go_to_the_smallest_program():
    population = [Scored(np.array([0.5, 0.5]), nodes=9), Scored(np.array([0.5, 0.5]), nodes=3)]
    assert all(p is population[1] for p in selection.lexicase(population, np.random.default_rng(2), 20))


def test_downsampled_cases_are_a_fresh_share_of_the_images():
    rng = np.random.default_rng(3)
    first, second = selection.downsampled_cases(rng, 50, 0.2), selection.downsampled_cases(rng, 50, 0.2)
    assert len(first) == len(set(first)) == 10 and set(first) != set(second)
    assert len(selection.downsampled_cases(rng, 3, 0.01)) == 1


def _evolve(stack, seed=4, jobs=1, peak_weight=0.0, **gp):
    evaluator = Evaluator(stack, StreamParams(), jobs=jobs, peak_weight=peak_weight)
    return evolve(GPConfig(**(TINY | gp)), np.random.SeedSequence(seed), evaluator)


@pytest.mark.parametrize(
    "gp",
    [
        {"selection": "lexicase"},
        {"selection": "downsampled_lexicase", "lexicase_sample": 0.5},
        {"islands": 3, "migration_interval": 1, "migrants": 2},
        {"evolve_threshold": True},
    ],
    ids=["lexicase", "downsampled", "islands", "threshold"],
)
def test_every_lever_is_deterministic_and_jobs_independent(stacks, gp):
    first, again, parallel = _evolve(stacks[0], **gp), _evolve(stacks[0], **gp), _evolve(stacks[0], jobs=2, **gp)
    assert first.best.program.key() == again.best.program.key() == parallel.best.program.key()
    assert [ind.program.key() for ind in first.population] == [ind.program.key() for ind in parallel.population]
    assert first.best.threshold == parallel.best.threshold


def test_islands_evolve_apart_and_migrate(stacks):
    state = _evolve(stacks[0], islands=3, migration_interval=2, migrants=1)
    assert len(state.islands) == 3 and len(state.population) == 3 * TINY["population"]
    assert len({island.rng.bit_generator.state["state"]["state"] for island in state.islands}) == 3
    keys = [{ind.program.key() for ind in island.population} for island in state.islands]
    assert keys[0] != keys[1]
    bests = [island.best for island in state.islands]
    assert state.best.rank_key() == max(b.rank_key() for b in bests)


def test_evolved_thresholds_stay_in_range_and_change_the_scores(stacks):
    first = {ind.threshold for ind in _evolve(stacks[0], evolve_threshold=True, generations=0).population}
    assert len(first) > 1 and all(0.25 <= t <= 0.35 for t in first)
    state = _evolve(stacks[0], evolve_threshold=True, generations=4)
    assert all(0.05 <= ind.threshold <= 0.95 for ind in state.population)
    itti = seed_program("itti")
    low, high = Evaluator(stacks[0], StreamParams()).metrics([itti, itti], [0.1, 0.9])
    assert not np.array_equal(low[:, 0], high[:, 0])


def test_seeding_puts_the_itti_program_and_small_programs_in_generation_0():
    gp = GPConfig(population=10, seed_programs=("itti",), seed_share=0.2, small_share=0.5)
    programs = initial_programs(gp, np.random.default_rng(5))
    itti = seed_program("itti")
    assert programs[0].key() == itti.key() and programs[1].key() != itti.key()
    assert all(max(t.height for t in p.trees) <= 2 for p in programs[2:7])
    assert ITTI_SEED["EFI"][0] == "add" and set(itti.used_kinds()) == {"EVO_O", "EVO_C"}


def test_a_program_file_can_be_a_seed(tmp_path):
    from brainprog.programs.files import save_program_file

    program = random_program(np.random.default_rng(6), 1, 3)
    save_program_file(tmp_path / "p.json", program)
    assert seed_program(str(tmp_path / "p.json")).key() == program.key()


def test_stall_and_budget_stop_early(stacks):
    stalled = _evolve(stacks[0], generations=30, stall_generations=1)
    assert stalled.stopped == "stall" and stalled.generation < 30
    assert stalled.generation - stalled.improved_at == 1
    budget = _evolve(stacks[0], generations=30, budget_seconds=1e-6)
    assert budget.stopped == "budget" and budget.generation == 1


def test_peak_weight_mixes_f_with_the_peak_inside_share(stacks):
    programs = [random_program(np.random.default_rng(i), 1, 3) for i in range(6)]
    metrics = Evaluator(stacks[0], StreamParams()).metrics(programs)
    peak_only = Evaluator(stacks[0], StreamParams(), peak_weight=1.0).scores(programs)
    half = Evaluator(stacks[0], StreamParams(), peak_weight=0.5).scores(programs)
    for m, p, h in zip(metrics, peak_only, half):
        np.testing.assert_array_equal(p, m[:, 1])
        np.testing.assert_allclose(h, 0.5 * m[:, 0] + 0.5 * m[:, 1])
    assert any(m[:, 1].any() for m in metrics) and set(np.unique(np.concatenate(metrics)[:, 1:])) <= {0.0, 1.0}


def test_image_metrics_peak_and_centroid_inside(stacks):
    images, masks = stacks[0].arrays()
    itti = seed_program("itti")
    for image, mask in zip(images, masks):
        f, peak, centroid = image_metrics(itti, image, mask, StreamParams())
        assert f == score_image(itti, image, mask, StreamParams())
        # a mask the size of the whole image holds every peak and centroid
        assert image_metrics(itti, image, np.ones_like(mask), StreamParams())[1:] == (1.0, 1.0)
        assert image_metrics(itti, image, np.zeros_like(mask), StreamParams())[1:] == (0.0, 0.0)


def test_checkpoint_with_islands_and_thresholds_resumes_exactly(stacks, tmp_path):
    gp = GPConfig(**(TINY | {"generations": 5, "islands": 2, "migration_interval": 2, "evolve_threshold": True}))
    gp = GPConfig(**{**gp.__dict__, "selection": "lexicase"})
    seed = np.random.SeedSequence(8)
    checkpoint, copy = tmp_path / "ck.json", tmp_path / "at2.json"

    def keep(state, row):
        if state.generation == 2:
            shutil.copy(checkpoint, copy)

    whole = evolve(gp, seed, Evaluator(stacks[0], StreamParams()), checkpoint=checkpoint, on_generation=keep)
    assert load_checkpoint(copy).generation == 2
    resumed = evolve(gp, np.random.SeedSequence(8), Evaluator(stacks[0], StreamParams()), checkpoint=copy, resume=True)
    assert resumed.best.program.key() == whole.best.program.key()
    assert [r | {"seconds": 0} for r in resumed.stats] == [r | {"seconds": 0} for r in whole.stats]
    assert [i.threshold for i in resumed.population] == [i.threshold for i in whole.population]


def test_old_and_damaged_checkpoints_are_one_line_errors(tmp_path):
    (tmp_path / "ck.json").write_text(json.dumps({"version": 2}))
    with pytest.raises(RunDirError, match="checkpoint version 2, this brainprog reads 3"):
        load_checkpoint(tmp_path / "ck.json")
    (tmp_path / "ck.json").write_text(json.dumps({"version": 3, "islands": [{"rng": None}]}))
    with pytest.raises(RunDirError, match="unreadable checkpoint .a field is missing or malformed"):
        load_checkpoint(tmp_path / "ck.json")
    rng = np.random.default_rng(0)
    best = Individual(random_program(rng, 1, 3), np.zeros(4), np.zeros((4, 3)), None)
    save_checkpoint(tmp_path / "ck.json", RunState(1, [Island([best], rng, 6, best)], best))
    assert load_checkpoint(tmp_path / "ck.json").best.metrics.shape == (4, 3)
    data = json.loads((tmp_path / "ck.json").read_text())
    data["best"]["metrics"] = "@@" + data["best"]["metrics"]
    (tmp_path / "ck.json").write_text(json.dumps(data))
    with pytest.raises(RunDirError, match="unreadable checkpoint .an array is not base64"):
        load_checkpoint(tmp_path / "ck.json")


@pytest.mark.parametrize(
    "data, message",
    [
        ({"gp": {"selection": "roulette"}}, "gp.selection must be one of"),
        ({"gp": {"seed_share": 0.2}}, "needs gp.seed_programs"),
        ({"gp": {"seed_programs": "itti"}}, "gp.seed_programs must be a list of strings"),
        ({"gp": {"islandz": 2}}, "unknown key 'gp.islandz'"),
        ({"fitness": {"peak_weight": 1.5}}, "fitness.peak_weight must lie in"),
        ({"fitness": {"weight": 0.5}}, "unknown key 'fitness.weight'"),
        ({"sweep": {"ads.cm_level": [2, 12]}}, "sweep.ads.cm_level = 12: cm_level must lie in"),
        ({"sweep": {"ads.cm_levl": [2]}}, "sweep.ads.cm_levl = 2: unknown key 'ads.cm_levl'"),
        ({"sweep": {"cm_level": [2]}}, "a sweep key is 'section.key'"),
        ({"sweep": {"ads.cm_level": 3}}, "sweep.ads.cm_level must be a non-empty list"),
    ],
)
def test_bad_lever_configs_name_the_key(data, message):
    with pytest.raises(ConfigError, match=message):
        config_from_dict(data)


def test_sweep_points_depart_from_the_config_one_value_at_a_time():
    config = config_from_dict(
        {"name": "s", "gp": {"population": 5}, "sweep": {"ads.proto_threshold": [0.4, 0.5], "ads.centres": [[2, 3]]}}
    )
    points = sweep_points(config)
    assert [label for label, _ in points] == ["ads.proto_threshold=0.4", "ads.proto_threshold=0.5", "ads.centres=2-3"]
    assert points[1][1].ads.proto_threshold == 0.5 and points[1][1].ads.cm_level == config.ads.cm_level
    assert points[2][1].ads.centres == (2, 3) and all(c.gp.population == 5 and not c.sweep for _, c in points)


def test_pixel_classifier_baseline_learns_the_horses(stacks):
    scores = baseline_scores(stacks[1], StreamParams(), train=stacks[0], seed=0)
    assert scores["pixel_classifier_test_f"] > 0.4 and scores["pixel_classifier_ms_per_image"] > 0
    assert 0.0 <= scores["itti_peak_inside"] <= 1.0 and 0.0 <= scores["ellipse_centroid_inside"] <= 1.0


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
final_runs = 1
[gp]
population = 8
generations = 6
init_max_depth = 3
selection = "lexicase"
islands = 2
migration_interval = 2
evolve_threshold = true
[fitness]
peak_weight = 0.3
"""


def _evolve_cmd(config, out, *extra):
    return [sys.executable, "-m", "brainprog", "evolve", str(config), "--out", str(out), "--quiet", *extra]


def test_an_experiment_with_every_lever_reports_metrics_and_hands_on_its_program(tmp_path, sample_dir):
    config = tmp_path / "tiny.toml"
    config.write_text(CONFIG.replace("{sample}", str(sample_dir / "weizmann_horse")))
    out = tmp_path / "out"
    subprocess.run(_evolve_cmd(config, out, "--jobs", "2"), check=True, capture_output=True)
    summary = json.loads((out / "fold1" / "run0" / "summary.json").read_text())
    assert 0.0 <= summary["test_peak_inside"] <= 1.0 and summary["proto_threshold"] is not None
    expected = 0.7 * summary["train_f"] + 0.3 * summary["train_peak_inside"]  # peak_weight = 0.3
    assert summary["train_fitness"] == pytest.approx(expected, abs=1e-12)
    table = pd.read_csv(out / "results.csv")
    assert {"test_peak_inside", "test_centroid_inside", "train_peak_inside"} <= set(table.columns)
    assert "peak in" in (out / "results.md").read_text()
    final = json.loads((out / "all" / "run0" / "summary.json").read_text())
    handed = load_program_file(out / "best.json")
    assert handed.params.proto_threshold == final["proto_threshold"]
    assert (out / "best.txt").exists() and (out / "best.py").exists()
    assert set(table.baselines) == {"itti ellipse"}  # too small a job for the pixel classifier


def test_resume_after_sigkill_with_islands_lexicase_and_thresholds(tmp_path, sample_dir, run_killed):
    config = tmp_path / "tiny.toml"
    config.write_text(CONFIG.replace("{sample}", str(sample_dir / "weizmann_horse")).replace("final_runs = 1", ""))
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    subprocess.run(_evolve_cmd(config, whole), check=True, capture_output=True)
    run_killed(_evolve_cmd(config, killed), checkpoints=3)
    assert json.loads((killed / "fold1" / "run0" / "checkpoint.json").read_text())["generation"] == 2
    subprocess.run(_evolve_cmd(config, killed, "--resume"), check=True, capture_output=True)
    a, b = (json.loads((d / "fold1" / "run0" / "summary.json").read_text()) for d in (whole, killed))
    assert a["test_f"] == b["test_f"] and a["proto_threshold"] == b["proto_threshold"]
    assert (killed / "fold1" / "run0" / "best.json").read_text() == (whole / "fold1" / "run0" / "best.json").read_text()


def test_a_sweep_runs_each_point_and_compares_them(tmp_path, sample_dir):
    config = tmp_path / "tiny.toml"
    text = CONFIG.replace("{sample}", str(sample_dir / "weizmann_horse")).replace("final_runs = 1", "")
    config.write_text(text.replace("generations = 6", "generations = 1") + '\n[sweep]\n"ads.cm_level" = [3]\n')
    out = tmp_path / "out"
    done = subprocess.run(_evolve_cmd(config, out), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(out / "sweep.csv")
    assert list(table.point) == ["default", "ads.cm_level=3"]
    assert json.loads((out / "ads.cm_level_3" / "experiment.json").read_text())["config"]["ads"]["cm_level"] == 3
    assert "Δ test F" in (out / "sweep.md").read_text()
    config.write_text(text + '\n[sweep]\n"ads.cm_level" = [30]\n')
    bad = subprocess.run(_evolve_cmd(config, tmp_path / "bad"), capture_output=True, text=True)
    assert bad.returncode == 2 and "sweep.ads.cm_level = 30" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_downsampled_lexicase_scores_the_population_on_its_sample_only(stacks):
    full = Evaluator(stacks[0], StreamParams())
    evolve(GPConfig(**TINY), np.random.SeedSequence(9), full)
    cheap = Evaluator(stacks[0], StreamParams())
    gp = GPConfig(**(TINY | {"selection": "downsampled_lexicase", "lexicase_sample": 0.25}))
    state = evolve(gp, np.random.SeedSequence(9), cheap)
    assert all(ind.scores.size == 2 for ind in state.population) and state.best.scores.size == len(stacks[0])
    assert all(len(set(island.cases)) == 2 for island in state.islands)
    assert cheap.image_evaluations < full.image_evaluations
    # the best's full-set fitness is the real one
    np.testing.assert_array_equal(
        Evaluator(stacks[0], StreamParams()).scores([state.best.program])[0], state.best.scores
    )


def test_partially_known_programs_compute_only_the_missing_images(stacks):
    program = seed_program("itti")
    evaluator = Evaluator(stacks[0], StreamParams())
    first = evaluator.metrics([program], images=[1, 3])[0]
    assert evaluator.image_evaluations == 2
    whole = evaluator.metrics([program])[0]
    assert evaluator.image_evaluations == 2 + len(stacks[0]) - 2
    np.testing.assert_array_equal(whole[[1, 3]], first)
    np.testing.assert_array_equal(whole, Evaluator(stacks[0], StreamParams(), jobs=2).metrics([program])[0])
