"""Accuracy and speed as two objectives: the cost model, NSGA-II, the Pareto front, its resume, and pick."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from brainprog.ads.saliency import StreamParams
from brainprog.cli import main
from brainprog.datasets.images import ImageSet
from brainprog.evolution.costs import (
    VALIDATION_PROGRAMS,
    CostModel,
    measure_ms,
    model_error,
    read_cost_model,
    write_cost_model,
)
from brainprog.evolution.engine import Individual, evolve, seed_program
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.selection import nsga2, pareto_front
from brainprog.evolution.settings import GPConfig
from brainprog.evolution.stacks import ImageStack
from brainprog.paths import checkout_root
from brainprog.programs.files import load_program_file
from brainprog.programs.json_form import tree_from_nested
from brainprog.programs.trees import KIND_NAMES, Program
from brainprog.protocol.config import config_from_dict

CONFIG = """
name = "pareto"
seed = 5
[data]
path = "{sample}"
resolution = [48, 36]
folds = 3
[protocol]
test_folds = [1]
runs_per_fold = 1
[gp]
population = 8
generations = 6
init_max_depth = 3
objectives = ["f", "ms"]
"""


@pytest.fixture(scope="module")
def images(sample_dir):
    rgb, masks = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(96, 72))
    return rgb, masks


RECORDED_MODEL = checkout_root() / "results" / "horse_5fold_pareto" / "cost_model.json"
"""A cost model calibrated once at 160x120 and checked in: fixed numbers, whatever the machine's load."""


@pytest.fixture(scope="module")
def model():
    return read_cost_model(RECORDED_MODEL)


def _program(efi, **trees) -> Program:
    default = {"EVO_O": "Iv", "EVO_C": "Iv", "EVO_S": "Iv", "EFI": efi}
    return Program([tree_from_nested(trees.get(kind, default[kind]), kind) for kind in KIND_NAMES])


def test_the_default_objective_is_f_alone_and_two_objectives_refuse_lexicase():
    assert GPConfig().objectives == ("f",) and not GPConfig().multi_objective
    assert GPConfig(objectives=("f", "ms")).multi_objective
    with pytest.raises(ValueError, match="gp.objectives must be"):
        GPConfig(objectives=("ms",))
    with pytest.raises(ValueError, match="NSGA-II"):
        GPConfig(objectives=("f", "ms"), selection="lexicase")


def test_a_config_recorded_before_gp_objectives_existed_still_loads_as_single_objective():
    recorded = json.loads((checkout_root() / "results" / "horse_5fold_better" / "experiment.json").read_text())
    assert "objectives" not in recorded["config"]["gp"]
    assert config_from_dict(recorded["config"]).gp.objectives == ("f",)


def test_the_cost_model_counts_the_nodes_a_program_runs_and_each_derivative_once(model):
    plain = _program("CM_O")
    assert model.predict(_program("CM_O", EVO_S=["skeleton", "Iv"])) == pytest.approx(model.predict(plain))
    extra = model.predict(_program("CM_O", EVO_O=["G2", "Iv"])) - model.predict(plain)
    assert extra == pytest.approx(model.stages["scale"] * model.nodes["image"]["G2"] + model.stages["per_node"])
    once = model.predict(_program("CM_O", EVO_O="Dx_Iv"))
    twice = model.predict(_program("CM_O", EVO_O=["add", "Dx_Iv", "Dx_Iv"]))
    assert twice - once == pytest.approx(
        model.stages["scale"] * model.nodes["image"]["add"] + 2 * model.stages["per_node"]
    )
    with_cm = model.predict(_program(["add", "CM_O", "CM_C"])) - model.predict(plain)
    # one more centre-surround and an add at the CM level; three more nodes run (add, CM_C and EVO_C's Iv)
    assert with_cm == pytest.approx(
        model.stages["scale"] * (model.stages["conspicuity"] + model.nodes["cm"]["add"]) + 3 * model.stages["per_node"]
    )


def test_the_recorded_cost_model_ranked_measured_programs_and_the_error_is_its_arithmetic(model, images):
    # how well a calibration predicts measured times is a benchmark (benchmarks/pareto.py); here, its record
    assert model.validation["programs"] == VALIDATION_PROGRAMS and model.validation["rank_correlation"] > 0.5
    assert model_error([1.0, 2.0, 3.0, 4.0], [2.0, 2.0, 4.0, 3.2]) == {
        "programs": 4,
        "median_relative_error": 0.25,
        "max_relative_error": 0.5,
        "rank_correlation": 0.8,
    }
    assert np.isfinite(measure_ms(seed_program("itti"), images[0][:1], repeats=1))


def test_a_cost_model_file_round_trips_and_a_bad_one_is_one_line(model, tmp_path, capsys):
    path = tmp_path / "cost_model.json"
    write_cost_model(path, model)
    again = read_cost_model(path)
    program = seed_program("itti")
    assert again.predict(program) == model.predict(program)
    data = json.loads(path.read_text())
    data["stages"]["program"] = -0.5  # a fitted overhead may be negative, a timed cost may not
    write_cost_model(path, CostModel.from_dict(data))
    del data["nodes"]["cm"]["skeleton"]
    path.write_text(json.dumps(data))
    from brainprog.errors import RunDirError

    with pytest.raises(RunDirError, match=r"cost_model.json: nodes.cm.skeleton must be a number in \[0, 1e6\)"):
        read_cost_model(path)
    path.write_text("{")
    with pytest.raises(RunDirError, match="unreadable cost model"):
        read_cost_model(path)
    with pytest.raises(ValueError, match="format"):
        CostModel.from_dict({"format": "other", "version": 1})


def _individuals(points):
    program = _program("CM_I")
    return [Individual(program, np.array([f]), None, None, ms) for f, ms in points]


def test_nsga2_and_the_front_agree_with_brute_force_dominance():
    rng = np.random.default_rng(0)
    for _ in range(20):
        points = [(round(f, 2), round(ms, 1)) for f, ms in rng.random((25, 2)) * (1.0, 5.0)]
        population = _individuals(points)
        dominated = [any(g >= f and n <= m and (g, n) != (f, m) for g, n in points) for f, m in points]
        first = {points[i] for i in range(len(points)) if not dominated[i]}
        assert {(ind.fitness, ind.ms) for ind in pareto_front(population, limit=100)} == first
        survivors = nsga2(population, len(first))
        assert {(ind.fitness, ind.ms) for ind in survivors} == first
        more = nsga2(population, len(first) + 3)
        assert len(more) == len(first) + 3 and first <= {(ind.fitness, ind.ms) for ind in more}
    thinned = pareto_front(_individuals([(i / 10, i) for i in range(10)]), limit=4)
    assert len(thinned) == 4 and {ind.ms for ind in thinned} >= {0, 9}


def test_two_objective_evolution_is_reproducible_and_keeps_a_non_dominated_front(sample_dir, tmp_path, model):
    rgb, masks = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(48, 36))
    stack = ImageStack.write(tmp_path, "train", rgb[:6], masks[:6])
    gp = GPConfig(population=8, generations=4, init_max_depth=3, objectives=("f", "ms"))

    def run():
        return evolve(gp, np.random.SeedSequence(4), Evaluator(stack, StreamParams(), cost_model=model))

    first, second = run(), run()
    keys = [(ind.program.key(), ind.fitness, ind.ms) for ind in first.front]
    assert keys == [(ind.program.key(), ind.fitness, ind.ms) for ind in second.front] and keys
    for ind in first.front:
        assert ind.ms == model.predict(ind.program)
        assert not any(o.fitness >= ind.fitness and o.ms < ind.ms for o in first.front)
    assert max(ind.fitness for ind in first.front) == first.best.fitness
    with pytest.raises(ValueError, match="cost model"):
        evolve(gp, np.random.SeedSequence(4), Evaluator(stack, StreamParams()))


def _evolve_cmd(config, out, *extra):
    return [sys.executable, "-m", "brainprog", "evolve", str(config), "--out", str(out), "--quiet", *extra]


def test_the_front_and_the_cost_model_survive_sigkill_and_resume_exactly(tmp_path, sample_dir, capsys, run_killed):
    config = tmp_path / "pareto.toml"
    config.write_text(CONFIG.replace("{sample}", str(sample_dir / "weizmann_horse")))
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    for out in (whole, killed):  # the recorded timings: both predict the same, and nothing is timed here
        out.mkdir()
        (out / "cost_model.json").write_text(RECORDED_MODEL.read_text())
    subprocess.run(_evolve_cmd(config, whole, "--resume"), check=True, capture_output=True)
    checkpoint = killed / "fold1" / "run0" / "checkpoint.json"
    run_killed(_evolve_cmd(config, killed, "--resume"), checkpoints=3)
    assert json.loads(checkpoint.read_text())["generation"] == 2
    assert json.loads(checkpoint.read_text())["front"]
    subprocess.run(_evolve_cmd(config, killed, "--resume"), check=True, capture_output=True)
    run_whole, run_killed = whole / "fold1" / "run0", killed / "fold1" / "run0"
    assert (run_killed / "front.csv").read_text() == (run_whole / "front.csv").read_text()
    front = pd.read_csv(run_whole / "front.csv")
    for program in front["program"]:
        for suffix in (".json", ".txt", ".py"):
            path = run_whole / program.replace(".json", suffix)
            assert path.read_text() == (run_killed / program.replace(".json", suffix)).read_text()
    assert front["predicted_ms"].is_monotonic_increasing and front["train_f"].is_monotonic_increasing

    # pick: the most accurate member within any budget; an impossible budget names the fastest and exits 1.
    assert main(["pick", str(whole), "--fps", "0.001", "--json", str(tmp_path / "pick.json")]) == 0
    record = json.loads((tmp_path / "pick.json").read_text())
    assert record["picked"]["test_f"] == front["test_f"].max() and len(record["measured"]) == 1
    capsys.readouterr()
    assert main(["pick", str(whole), "--fps", "1e9"]) == 1
    assert "no front member reaches" in capsys.readouterr().err


def test_teach_with_two_objectives_keeps_both_fronts_and_scores_them(sample_dir):
    from brainprog.datasets.videos import open_video
    from brainprog.protocol.teaching import frames_after, front_members, read_teaching_frames, score_front, teach

    swan = open_video(sample_dir / "davis2016-blackswan")
    model = teach(
        read_teaching_frames(swan, (0, 1)), budget_seconds=1.0, seed=3, jobs=1, population=6, objectives=("f", "ms")
    )
    cost = CostModel.from_dict(model.meta["cost_model"])
    members = front_members(model)
    assert {name for name, *_ in members} == {"bu", "evolved"}
    for _, _, program, record in members:
        assert cost.predict(program) == record["predicted_ms"]
    for name in ("bu", "evolved"):
        assert max(r["train_f"] for n, _, _, r in members if n == name) == model.meta["fitness"][name]["fitness"]
    images, masks = frames_after(swan, 20, resolution=tuple(model.resolution))
    scores = score_front(model, images, masks)
    assert len(images) == 5 and len(scores) == len(members) and all(0.0 <= f <= 1.0 for f in scores)


@pytest.mark.slow
def test_teach_with_two_objectives_exports_its_fronts_scored_on_the_untaught_frames(tmp_path, sample_dir):
    from brainprog.tracking.attention import load_model

    out = tmp_path / "taught"
    video = sample_dir / "davis2016-blackswan"
    argv = ["teach", "--video", str(video), "--frames", "0-4", "--out", str(out), "--budget-seconds", "1"]
    assert main([*argv, "--seed", "5", "--jobs", "1", "--no-references", "--objectives", "f,ms"]) == 0
    front = pd.read_csv(out / "front.csv")
    model = load_model(out / "model.json")
    cost = read_cost_model(out / "cost_model.json")
    assert set(front["evolution"]) == {"bu", "evolved"} and model.meta["objectives"] == ["f", "ms"]
    for row in front.itertuples():
        program = load_program_file(out / row.program).program
        assert cost.predict(program) == pytest.approx(row.predicted_ms) and 0.0 <= row.test_f <= 1.0
        assert (out / row.program.replace(".json", ".py")).is_file()
    best = {name: max(f for n, f in zip(front["evolution"], front["train_f"]) if n == name) for name in ("bu",)}
    assert best["bu"] == pytest.approx(model.meta["fitness"]["bu"]["fitness"])


def test_the_checked_in_fronts_load_through_the_one_reader():
    """The experiment's per-run fronts and the taught models' fronts are read by one reader, whatever their names."""
    from brainprog.protocol.fronts import read_front_csv
    from brainprog.protocol.results import ResultsFolder

    results = checkout_root() / "results"
    runs = ResultsFolder(results / "horse_5fold_pareto").front_table()
    assert len(runs) > 0 and set(runs["fold"]) == set(range(5))
    for path in sorted(results.glob("pareto_teach/*_mo/front.csv")):
        table = read_front_csv(path)
        assert set(table["evolution"]) == {"bu", "evolved"}
        for program in table["program"]:
            assert isinstance(load_program_file(path.parent / program).program, Program)
