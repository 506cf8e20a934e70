"""The report of an evolution results folder: papers/001 Fig. 8, Fig. 9, Tables 5-7, detection
examples, and the run's config, seed, versions and timings."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pandas as pd

from brainprog.errors import BrainprogError
from brainprog.programs.committee import Committee
from brainprog.programs.files import load_program_file
from brainprog.programs.trees import KIND_NAMES
from brainprog.protocol.fronts import nondominated
from brainprog.protocol.results import ResultsFolder, RunFolder, RunRecord
from brainprog.protocol.tables import FOLD_HEADER, fold_rows
from brainprog.records import read_json
from brainprog.reports import figures
from brainprog.reports.detection import example_figure, test_examples
from brainprog.reports.pages import Page, key_value_rows
from brainprog.tracking.plots import save_figure

__all__ = ["evolution_page"]


def _generations(records: list[RunRecord]) -> pd.DataFrame:
    tables = []
    for record in records:
        path = RunFolder(record.folder).generations_csv
        if path.is_file():
            tables.append(pd.read_csv(path).assign(run_label=f"{record.group}/{record.run}"))
    return pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()


def _when(stamp) -> str:
    return "–" if stamp is None else time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(float(stamp)))


def _fig8(page: Page, out: Path, table: pd.DataFrame, config: dict) -> None:
    page.heading("Evolution statistics (papers/001 Fig. 8)")
    if table.empty:
        page.note("No run has a generations.csv yet: nothing to plot.")
        return
    max_depth = int(config.get("gp", {}).get("max_depth", 0)) or int(table["dynamic_max_depth"].max())
    for name, figure, caption in (
        ("fitness", figures.fitness_figure(table), "Fig. 8 a: best, mean and median training F per generation."),
        (
            "diversity",
            figures.diversity_figure(table),
            "Fig. 8 b: unique trees per kind (% of the population) and the mean Euclidean distance between "
            "the individuals' per-image F vectors (fitness space).",
        ),
        (
            "complexity",
            figures.complexity_figure(table, max_depth=max_depth),
            "Fig. 8 c-d: mean nodes and mean depth of each tree kind, with the depth limits.",
        ),
    ):
        save_figure(figure, out / "figures" / f"{name}.png")
        page.figure(f"figures/{name}.png", caption)


def _fig9(page: Page, out: Path, root: Path, runs: list[RunRecord]) -> None:
    page.heading("Functions and terminals of the best programs (papers/001 Fig. 9)")
    path = ResultsFolder(root).usage_csv
    if not path.is_file() or not runs:
        page.note(f"{path.name} is not written yet (it is written when the experiment finishes).")
        return
    usage = pd.read_csv(path)
    readers = {kind: sum(kind in r.summary.get("used_kinds", ()) for r in runs) for kind in KIND_NAMES}
    figure = figures.usage_figure(usage, programs=len(runs), readers=readers)
    save_figure(figure, out / "figures" / "usage.png")
    page.figure(
        "figures/usage.png",
        f"Fig. 9: share of the {len(runs)} best programs (one per cross-validation run) that use each function "
        "and terminal, per tree kind; a visual-map tree is counted only where the EFI reads its map. "
        "n× is the number of nodes.",
    )


def _tables(page: Page, out: Path, root: Path, runs: list[RunRecord]) -> None:
    page.heading("Training and test F (papers/001 Tables 5-6)")
    if not (root / "results.csv").is_file():
        page.note("results.csv is not written yet (it is written when the experiment finishes).")
        return
    results = pd.read_csv(root / "results.csv")
    baselines = pd.read_csv(root / "baselines.csv") if (root / "baselines.csv").is_file() else pd.DataFrame()
    if baselines.empty:
        baselines = pd.DataFrame(columns=["fold", "itti_test_f", "ellipse_test_f"])
    page.table(FOLD_HEADER, fold_rows(results, baselines), caption="Per test fold; σ over the fold's runs.")
    save_figure(figures.test_f_figure(results, baselines), out / "figures" / "test_f.png")
    page.figure("figures/test_f.png", "Training and test F of every run, and the two baselines on each test fold.")
    page.table(
        ["fold", "run", "train F", "test F", "nodes", "evolution (s)"],
        [
            [r.fold, r.run, f"{r.train_f:.3f}", f"{r.test_f:.3f}", r.nodes, f"{r.evolution_seconds:.1f}"]
            for r in results.itertuples()
        ],
        caption="Per run.",
    )


def _front(page: Page, out: Path, folder: ResultsFolder, config: dict) -> None:
    """The Pareto fronts of a two-objective experiment (``gp.objectives = ["f", "ms"]``), if it is one."""
    if "ms" not in config.get("gp", {}).get("objectives", ["f"]):
        return
    page.heading("Accuracy against cost: the Pareto fronts")
    try:
        table = folder.front_table()
    except BrainprogError as exc:
        page.note(f"No front yet ({exc}).")
        return
    column = "test_f" if table["test_f"].notna().all() else "train_f"
    pooled = nondominated(table, column)
    resolution = tuple(config["data"]["resolution"])
    save_figure(
        figures.front_figure(table, pooled, column=column, resolution=resolution), out / "figures" / "front.png"
    )
    label = "test F" if column == "test_f" else "training F"
    validation = read_json(folder.cost_model_json, what="cost model").get("validation", {})
    page.text(
        f"Every run kept the programs no other beat on both training F and predicted milliseconds per frame; "
        f"{len(table)} members in all, {len(pooled)} on the front of all runs by {label}. "
        "The cost model (cost_model.json, timed on the machine that ran the evolution) predicted "
        f"{validation.get('programs', '?')} random programs with median relative error "
        f"{validation.get('median_relative_error', '?')}, max {validation.get('max_relative_error', '?')} and "
        f"rank correlation {validation.get('rank_correlation', '?')} against their measured times. "
        "`brainprog pick RESULTS_DIR --fps N` measures the members here and names the most accurate fast enough."
    )
    page.figure(
        "figures/front.png",
        f"{label[0].upper() + label[1:]} against predicted ms per frame (frames per second on top).",
    )
    page.table(
        ["fold", "run", "member", "train F", "test F", "predicted ms", "predicted fps", "nodes", "program"],
        [
            [
                r.fold,
                r.run,
                r.member,
                f"{r.train_f:.3f}",
                "–" if pd.isna(r.test_f) else f"{r.test_f:.3f}",
                f"{r.predicted_ms:.3f}",
                f"{1000 / r.predicted_ms:.0f}",
                r.nodes,
                r.program,
            ]
            for r in pooled.itertuples()
        ],
        caption="The front of all runs, fastest first (every run's own front: front.csv).",
    )


def _handed_on_committee(folder: ResultsFolder) -> Committee | None:
    """The committee ``best.json`` holds, or None (a single program, or a file that does not load)."""
    try:
        loaded = load_program_file(folder.best.with_suffix(".json"))
    except BrainprogError:
        return None
    return loaded if isinstance(loaded, Committee) else None


def _table7(page: Page, folder: ResultsFolder) -> None:
    best = folder.best_txt
    committee = _handed_on_committee(folder) if best.is_file() else None
    if committee is not None:
        page.heading("The handed-on committee (papers/001 Table 7 form, per member)")
        page.text(f"Handed-on: {committee.summary()}. {'; '.join(committee.member_labels())}.")
        page.code(best.read_text(encoding="utf-8").rstrip())
        return
    page.heading("The best program (papers/001 Table 7 form)")
    if not best.is_file():
        page.note("best.txt is not written yet (it is written when the experiment finishes).")
        return
    record = folder.handed_on()
    where = "a final run trained on every item" if record.group == "all" else f"fold {record.group}"
    test = record.summary.get("test_f")
    page.text(
        f"Handed-on program: {where}, run {record.run}, training F {record.train_f:.3f}"
        + (f", test F {test:.3f} on its held-out fold." if test is not None else " (no test set).")
    )
    page.code(best.read_text(encoding="utf-8").rstrip())


def _detections(page: Page, out: Path, config: dict, folder: ResultsFolder, runs: list[RunRecord]) -> None:
    page.heading("Detection examples")
    scored = [r for r in runs if r.summary.get("test_f_per_image")]
    if not scored:
        page.note("No cross-validation run with per-image test F: no detection examples.")
        return
    record = folder.best_run()
    try:
        examples = test_examples(config, folder, record)
    except BrainprogError as exc:
        page.note(f"Detection examples skipped: the images are not reachable ({exc}).")
        return
    page.text(
        f"The best run by training F (fold {record.group}, run {record.run}) on the best and the worst image "
        f"of its held-out fold, at the evaluation resolution {config['data']['resolution'][0]}×"
        f"{config['data']['resolution'][1]}."
    )
    for label, example, recorded in examples:
        name = "example_" + re.sub(r"[^A-Za-z0-9_.-]", "_", example.stem) + ".png"
        save_figure(example_figure(example, label=label), out / "figures" / name)
        f = example.scores[0]
        caption = f"{label}: {example.stem}, F {f:.3f}. Top: input, |SM| with its peak, proto-object against truth; "
        caption += "bottom: the four conspicuity maps on one colour scale."
        page.figure(f"figures/{name}", caption)
        if abs(f - recorded) > 1e-6:
            page.note(f"{example.stem}: F recomputed here is {f:.4f}, the run recorded {recorded:.4f}.")


def _provenance(page: Page, record: dict, runs: list[RunRecord]) -> None:
    page.heading("Config, seed, versions, timings")
    seconds = [r.summary.get("evolution_seconds") or 0.0 for r in runs]
    page.table(
        ["what", "value"],
        [
            ["seed", record.get("seed")],
            ["source commit", record.get("source_commit") or "–"],
            ["worker processes", record.get("jobs")],
            ["started", _when(record.get("started"))],
            ["finished", _when(record.get("finished"))],
            ["wall time (s)", record.get("wall_seconds") or "–"],
            ["runs finished", len(runs)],
            ["evolution time per run (s, mean)", f"{sum(seconds) / len(seconds):.1f}" if seconds else "–"],
        ],
    )
    page.table(["package", "version"], [[k, v] for k, v in record.get("versions", {}).items()], caption="Versions.")
    page.table(["key", "value"], key_value_rows(record["config"]), caption="Resolved config (experiment.json).")


def evolution_page(root: Path, out: Path) -> Page:
    """The report page of the evolution results folder ``root``; figures go to ``out/figures``."""
    folder = ResultsFolder(root)
    record = read_json(folder.experiment_json, what="experiment record")
    config = record["config"]
    runs = folder.runs()
    every = runs + folder.runs(final=True)
    page = Page(f"Evolution report: {config.get('name', root.name)}")
    gp = config.get("gp", {})
    page.text(
        f"Results folder {root}: {len(runs)} cross-validation run(s) and {len(every) - len(runs)} final run(s) "
        f"finished; population {gp.get('population')}, {gp.get('generations')} generations, evaluation "
        f"resolution {'×'.join(map(str, config['data']['resolution']))}, seed {record.get('seed')}."
    )
    if record.get("finished") is None:
        page.note("The experiment has not finished (or is running): the tables below cover the finished runs.")
    _fig8(page, out, _generations(every), config)
    _fig9(page, out, root, runs)
    _tables(page, out, root, runs)
    _front(page, out, folder, config)
    _table7(page, folder)
    _detections(page, out, config, folder, runs)
    _provenance(page, record, every)
    return page
