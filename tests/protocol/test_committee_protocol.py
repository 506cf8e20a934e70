"""protocol.committee: each fold's committee of its own runs, chosen on its training images, and the
final runs' committee handed on where it beats the best final run."""

import json

import pandas as pd
import pytest

from brainprog.cli import main
from brainprog.datasets.images import ImageSet
from brainprog.errors import ConfigError
from brainprog.evolution.costs import read_cost_model
from brainprog.programs.committee import Committee
from brainprog.programs.files import load_program_file, load_single_program
from brainprog.protocol.committees import candidate_maps, combined_maps, committee_f, mean_f, select_committee
from brainprog.protocol.config import load_config
from brainprog.protocol.picking import pick
from brainprog.protocol.results import ResultsFolder

TINY = """
name = "tiny_committee"
seed = 5
[data]
path = "{horses}"
resolution = [64, 48]
folds = 3
[protocol]
runs_per_fold = 3
final_runs = 2
{committee}
[gp]
population = 10
generations = 3
"""


def _config(tmp_path, sample_dir, committee: str = 'committee = "auto"', name: str = "exp"):
    path = tmp_path / f"{name}.toml"
    path.write_text(TINY.replace("{horses}", str(sample_dir / "weizmann_horse")).replace("{committee}", committee))
    return path


@pytest.mark.parametrize(
    "line, message",
    [
        ('committee = "all"', 'protocol.committee must be "auto" or a number of additions from 2 to 64'),
        ("committee = 1", "from 2 to 64, got 1"),
        ("committee = 65", "got 65"),
        ("committee = true", "got True"),
        ("committee = 2.5", "got 2.5"),
    ],
)
def test_bad_committee_settings_are_one_line_with_exit_2_and_nothing_written(
    tmp_path, sample_dir, capsys, line, message
):
    path = _config(tmp_path, sample_dir, line, name="bad")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert main(["evolve", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(path) in err and "protocol.committee" in err
    assert not (tmp_path / "out").exists()


def test_the_committee_is_off_by_default_and_auto_or_a_count_loads(tmp_path, sample_dir):
    assert load_config(_config(tmp_path, sample_dir, "")).protocol.committee is None
    assert load_config(_config(tmp_path, sample_dir, "committee = 4")).protocol.committee == 4
    assert load_config(_config(tmp_path, sample_dir)).protocol.committee == "auto"


def test_greedy_selection_starts_from_the_best_single_run_and_scores_as_the_committee_detects(sample_dir):
    """The first addition is the best candidate alone; the committee's F on the selection images is
    what Committee.detect gives, and never below the single best's."""
    runs = ImageSet.open(sample_dir / "weizmann_horse")
    images, truths = runs.load_all(resolution=(64, 48))
    candidates = [load_single_program(sample_dir / "table7_dinosaur.json", use="as a test")]
    candidates.append(load_program_file(sample_dir / "table7_dinosaur.json"))
    maps = candidate_maps(candidates, images)
    alone = mean_f(combined_maps(maps, [1, 0]), images, truths, candidates[0].params.proto_threshold)
    selection = select_committee(candidates, images, truths, size=2, maps=maps)
    assert selection.path[0] == ((1, 0), alone) and selection.single_f == alone
    assert selection.train_f >= alone and not selection.beats_single  # two equal members add nothing
    assert committee_f(selection.committee, images, truths) == selection.train_f


def test_the_committee_threshold_is_chosen_on_the_selection_images(sample_dir):
    images, truths = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(64, 48))
    candidates = [load_single_program(sample_dir / "table7_dinosaur.json", use="as a test")]
    maps = candidate_maps(candidates, images)
    scores = {t: mean_f(combined_maps(maps, [1]), images, truths, t) for t in (0.2, 0.3, 0.5)}
    best = max(scores, key=lambda t: (scores[t], -abs(t - 0.3), -t))
    selection = select_committee(candidates, images, truths, size=1, thresholds=(0.2, 0.5), maps=maps)
    assert selection.committee.proto_threshold == best and selection.train_f == scores[best]
    assert selection.single_f == scores[0.3] and selection.beats_single == (best != 0.3)
    assert committee_f(selection.committee, images, truths) == selection.train_f


@pytest.fixture(scope="module")
def committee_run(tmp_path_factory, sample_dir):
    """A tiny experiment with the committee off, then resumed with it on (the runs are not run again)."""
    tmp_path = tmp_path_factory.mktemp("committee")
    out = tmp_path / "out"
    off = _config(tmp_path, sample_dir, "", name="off")
    assert main(["evolve", str(off), "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    summaries = {p: p.read_text() for p in out.glob("*/run*/summary.json")}
    on = _config(tmp_path, sample_dir, name="on")
    assert main(["evolve", str(on), "--out", str(out), "--resume", "--quiet"]) == 0
    assert {p: p.read_text() for p in out.glob("*/run*/summary.json")} == summaries
    return ResultsFolder(out), on


def test_each_fold_has_a_committee_of_its_own_runs_scored_on_its_test_images(committee_run, sample_dir, tmp_path):
    folder, _ = committee_run
    table = pd.read_csv(folder.results_csv)
    for fold in (0, 1, 2):
        summary = json.loads(folder.committee_folder(fold).summary_json.read_text())
        committee = load_program_file(folder.committee_folder(fold).best.with_suffix(".json"))
        assert isinstance(committee, Committee) and len(committee.members) == len(summary["members"])
        ranked = folder.ranked_runs(fold)
        assert set(summary["members"]) <= {r.run for r in ranked} and summary["single_run"] == ranked[0].run
        assert (
            summary["train_f"] >= summary["single_train_f"] and summary["single_test_f"] == ranked[0].summary["test_f"]
        )
        result = tmp_path / f"fold{fold}.json"
        argv = ["score", "--program", str(folder.committee_folder(fold).best.with_suffix(".json"))]
        argv += ["--images", str(sample_dir / "weizmann_horse"), "--folds", str(folder.folds_csv)]
        argv += ["--fold", str(fold), "--resolution", "64x48", "--json", str(result)]
        assert main(argv) == 0
        assert json.loads(result.read_text())["mean_f"] == summary["test_f"]
        rows = table[table.fold == fold]
        assert set(rows.committee_test_f) == {summary["test_f"]} and set(rows.committee_train_f) == {summary["train_f"]}
    text = folder.results_md.read_text()
    assert "Committees (protocol.committee)" in text and "The final runs' committee" in text


def test_best_is_the_final_committee_where_it_beats_the_best_final_run(committee_run):
    folder, _ = committee_run
    final = json.loads(folder.committee_folder("all").summary_json.read_text())
    assert final["handed_on"] == (final["train_f"] > final["single_train_f"]) and final["test_f"] is None
    single = folder.best_run(final=True).program.read_text()
    assert folder.best_single.with_suffix(".json").read_text() == single
    handed = folder.committee_folder("all").best if final["handed_on"] else folder.best_run(final=True).folder / "best"
    for suffix in (".json", ".txt", ".py"):
        assert folder.best.with_suffix(suffix).read_text() == handed.with_suffix(suffix).read_text()
    assert folder.committee_handed_on() == final["handed_on"]


def test_resuming_again_chooses_the_same_committees(committee_run):
    folder, on = committee_run
    before = {p: p.read_bytes() for p in folder.root.glob("*/committee/*")}
    assert main(["evolve", str(on), "--out", str(folder.root), "--resume", "--quiet"]) == 0
    assert {p: p.read_bytes() for p in folder.root.glob("*/committee/*")} == before


def test_resuming_with_the_committee_unset_removes_the_committees(committee_run, tmp_path, sample_dir):
    folder, _ = committee_run
    off = _config(tmp_path, sample_dir, "", name="off_again")
    assert main(["evolve", str(off), "--out", str(folder.root), "--resume", "--quiet"]) == 0
    assert not list(folder.root.glob("*/committee")) and not folder.best_single.with_suffix(".json").exists()
    assert (folder.root / "best.json").read_text() == folder.handed_on().program.read_text()
    assert "committee_test_f" not in pd.read_csv(folder.results_csv) and not folder.committee_handed_on()


def test_with_two_objectives_each_committee_joins_the_front_and_pick_times_it(tmp_path, sample_dir):
    """A committee's predicted ms (its members' summed) is on the front table beside the runs' members, and
    ``pick`` measures it as ``detect`` runs it, so a frame budget may get a committee."""
    config = _config(tmp_path, sample_dir, name="pareto")
    text = config.read_text().replace("runs_per_fold = 3", "runs_per_fold = 2").replace("[64, 48]", "[48, 36]")
    config.write_text(text.replace("generations = 3", 'generations = 3\nobjectives = ["f", "ms"]'))
    out = tmp_path / "out"
    assert main(["evolve", str(config), "--out", str(out), "--quiet"]) == 0
    folder = ResultsFolder(out)
    table = folder.front_table()
    rows = table[table.run == "committee"]
    assert sorted(map(str, rows.fold)) == ["0", "1", "2", "all"]
    model = read_cost_model(folder.cost_model_json)
    for row in rows.itertuples():
        committee = load_program_file(out / row.program)
        assert isinstance(committee, Committee) and row.predicted_ms == model.predict_committee(committee)
        assert row.predicted_ms == pytest.approx(sum(model.predict(m.program) for m in committee.members))
    assert set(pd.read_csv(folder.front_csv).program) >= set(rows.program)
    record = pick(out, fps=1e6)  # no member is that fast: every final row is measured, the committee too
    measured = {row["program"]: row for row in record["measured"]}
    assert record["picked"] is None and measured["all/committee/best.json"]["measured_ms"] > 0
    record = pick(out, fps=0.001)
    first = table[table.fold.astype(str) == "all"].sort_values(["train_f", "predicted_ms"], ascending=[False, True])
    assert record["picked"]["program"] == first.iloc[0].program


def test_with_fewer_than_two_final_runs_the_folds_have_committees_and_the_single_run_is_handed_on(tmp_path, sample_dir):
    config = _config(tmp_path, sample_dir, name="one_final")
    config.write_text(
        config.read_text().replace("final_runs = 2", "final_runs = 1").replace("runs_per_fold = 3", "runs_per_fold = 2")
    )
    out = tmp_path / "out"
    assert main(["evolve", str(config), "--out", str(out), "--quiet"]) == 0
    folder = ResultsFolder(out)
    assert all(folder.committee_folder(fold).summary_json.is_file() for fold in (0, 1, 2))
    assert not folder.committee_folder("all").root.exists() and not folder.committee_handed_on()
    assert (
        (out / "best.json").read_text()
        == folder.handed_on().program.read_text()
        == (out / "best_single.json").read_text()
    )
    assert "No committee is handed on" in folder.results_md.read_text()
