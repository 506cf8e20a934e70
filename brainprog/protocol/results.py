"""The results folder of an evolution experiment, as one object that knows its layout.

Layout::

    OUT/experiment.json        resolved config, master seed, versions, timings
    OUT/folds.csv              the fold of every item
    OUT/stacks/                training/test images at the evaluation resolution (.npy), made_with.json
    OUT/fold{f}/baselines.json Itti-Koch and the central ellipse on fold f's test set
    OUT/fold{f}/run{r}/        config.json, generations.csv, checkpoint.json, best.{json,txt,py}, summary.json
    OUT/all/run{r}/            the same for runs trained on every item (protocol.final_runs; no test F)
    OUT/results.csv, results.md   papers/001 Tables 5-6: train/test F per fold and run, mean and sigma
    OUT/baselines.csv          the baselines of every test fold
    OUT/usage.csv              papers/001 Fig. 9: primitive use in the best programs
    OUT/best.{json,txt,py}     the program the experiment hands on (see :meth:`ResultsFolder.handed_on`)

With ``protocol.committee`` set (:mod:`brainprog.protocol.committees`) also::

    OUT/fold{f}/committee/     best.{json,txt,py} and summary.json: fold f's committee of its runs, chosen
                               on its training images and scored on its test images
    OUT/all/committee/         the same for the final runs (no test F): the committee OUT/best.* is where it
                               beats the best final run on every item
    OUT/best_single.{json,txt,py}   the best single program (OUT/best.* when no committee is handed on)

With two objectives (``gp.objectives = ["f", "ms"]``) also::

    OUT/cost_model.json        the per-primitive cost model the runs predicted milliseconds with
    OUT/fold{f}/run{r}/front.csv, front/m{i}.{json,txt,py}   the run's Pareto front, fastest first
                               (:mod:`brainprog.protocol.fronts`)
    OUT/front.csv              every run's front in one table
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from brainprog.errors import RunDirError
from brainprog.evolution.stacks import ImageStack
from brainprog.programs.files import RUN_PROGRAM
from brainprog.protocol.fronts import FRONT_CSV, read_front_csv
from brainprog.records import read_json

__all__ = [
    "FINAL",
    "PROGRAM_FORMS",
    "BEST",
    "CONFIG_JSON",
    "SUMMARY_JSON",
    "BASELINES_JSON",
    "UNDECIDED",
    "COMMITTEE_DIR",
    "RunFolder",
    "RunRecord",
    "ResultsFolder",
]

FINAL = "all"
"""The group name of the runs trained on every item."""
PROGRAM_FORMS = (".json", ".txt", ".py")
"""Suffixes of a best program's three forms."""
BEST = Path(RUN_PROGRAM).stem
"""The name of a best program's forms, without their suffix: ``best``."""
CONFIG_JSON = "config.json"
SUMMARY_JSON = "summary.json"
BASELINES_JSON = "baselines.json"
UNDECIDED = ("evolution_seconds", "session_seconds", "caches", "image_evaluations")
"""The keys of a run's summary that the machine decides (timings, cache counters), not the config and seed."""
COMMITTEE_DIR = "committee"
"""A group's committee folder, beside its runs."""


@dataclass(frozen=True)
class RunFolder:
    """The files of one run's folder (``OUT/fold{f}/run{r}/`` or ``OUT/all/run{r}/``)."""

    root: Path

    @property
    def config_json(self) -> Path:
        """The run's config, seed and stamp, written when it starts."""
        return self.root / CONFIG_JSON

    @property
    def checkpoint_json(self) -> Path:
        """The state of an unfinished run, which ``--resume`` continues."""
        return self.root / "checkpoint.json"

    @property
    def generations_csv(self) -> Path:
        return self.root / "generations.csv"

    @property
    def summary_json(self) -> Path:
        """Written last: a run with a summary is finished."""
        return self.root / SUMMARY_JSON

    @property
    def best(self) -> Path:
        """The prefix of the best program's three forms (``best.json`` ...)."""
        return self.root / BEST


@dataclass(frozen=True)
class RunRecord:
    """One finished run: its group (a fold number, or ``"all"``), run number, folder and summary."""

    group: int | str
    run: int
    folder: Path
    summary: dict

    @property
    def train_f(self) -> float:
        return float(self.summary["train_f"])

    @property
    def program(self) -> Path:
        """The run's best program file."""
        return self.folder / RUN_PROGRAM


class ResultsFolder:
    """Paths of an experiment's results folder, its finished runs, and the program it hands on."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    @property
    def experiment_json(self) -> Path:
        return self.root / "experiment.json"

    @property
    def folds_csv(self) -> Path:
        return self.root / "folds.csv"

    @property
    def stacks(self) -> Path:
        return self.root / "stacks"

    @property
    def stacks_stamp(self) -> Path:
        """The record of the config, seed and data the stacks were made with."""
        return self.stacks / "made_with.json"

    def stack(self, group: int | str, part: str | None = None) -> ImageStack:
        """The stack of a fold's ``part`` (``"train"`` or ``"test"``), or of every item (``group`` ``"all"``)."""
        return ImageStack.named(self.stacks, FINAL if group == FINAL else f"{_group_name(group)}_{part}")

    @property
    def best(self) -> Path:
        """The prefix of the three forms of the program the experiment hands on (:meth:`write_best`)."""
        return self.root / BEST

    @property
    def best_txt(self) -> Path:
        return self.best.with_suffix(".txt")

    @property
    def results_csv(self) -> Path:
        return self.root / "results.csv"

    @property
    def results_md(self) -> Path:
        return self.root / "results.md"

    @property
    def baselines_csv(self) -> Path:
        return self.root / "baselines.csv"

    @property
    def usage_csv(self) -> Path:
        return self.root / "usage.csv"

    def group_dir(self, group: int | str) -> Path:
        """``fold{f}`` for a test fold, ``all`` for the final runs."""
        return self.root / _group_name(group)

    def run_folder(self, group: int | str, run: int) -> RunFolder:
        return RunFolder(self.group_dir(group) / f"run{run}")

    @staticmethod
    def cell_name(group: int | str, run: int) -> str:
        """A cell as its folder is named: ``fold2/run0``, ``all/run1``."""
        return f"{_group_name(group)}/run{run}"

    def stamped_files(self) -> list[Path]:
        """Every file that records what it was made with (checkpoints aside): each run's config and
        summary, each fold's baselines, and the stacks' stamp once a stack is written."""
        runs = [
            path
            for group in ("fold*", FINAL)
            for name in (CONFIG_JSON, SUMMARY_JSON)
            for path in self.root.glob(f"{group}/run*/{name}")
        ]
        stacks = [self.stacks_stamp] if any(self.stacks.glob("*.npy")) else []
        return sorted(runs) + sorted(self.root.glob(f"fold*/{BASELINES_JSON}")) + stacks

    @property
    def cost_model_json(self) -> Path:
        return self.root / "cost_model.json"

    @property
    def front_csv(self) -> Path:
        return self.root / FRONT_CSV

    def front_table(self):
        """Every finished run's Pareto front (two-objective runs) as a DataFrame, one row per member, with its
        group and run and the path of its program relative to the folder; then each group's committee
        (``protocol.committee``), its run ``"committee"``."""
        import pandas as pd

        frames = []
        for final in (False, True):
            for record in self.runs(final=final):
                if record.summary.get("front_size") is None:
                    continue  # a run of one objective: no front
                table = read_front_csv(record.folder / FRONT_CSV, final=final)
                table.insert(0, "run", record.run)
                table.insert(0, "fold", record.group)
                table["program"] = [str((record.folder / p).relative_to(self.root)) for p in table["program"]]
                frames.append(table)
        if not frames:
            raise RunDirError(f"{self.root}: no run with a Pareto front (front.csv); evolve with gp.objectives")
        committees = [
            {"fold": FINAL if s["fold"] is None else s["fold"], "run": COMMITTEE_DIR, "member": 0}
            | {key: s[key] for key in ("train_f", "test_f", "predicted_ms", "nodes")}
            | {"program": str(path.parent.relative_to(self.root) / RUN_PROGRAM)}
            for path in sorted(self.root.glob(f"*/{COMMITTEE_DIR}/{SUMMARY_JSON}"))
            if (s := read_json(path, what="committee summary")).get("predicted_ms") is not None
        ]
        return pd.concat([*frames, pd.DataFrame(committees)], ignore_index=True)

    def baselines_json(self, fold: int) -> Path:
        return self.group_dir(fold) / BASELINES_JSON

    def runs(self, *, final: bool = False) -> list[RunRecord]:
        """Finished runs (those with a summary), cross-validation runs or final runs, in order."""
        pattern = f"{FINAL if final else 'fold*'}/run*/{SUMMARY_JSON}"
        records = []
        for path in self.root.glob(pattern):
            summary = read_json(path, what="run summary")
            group = FINAL if final else int(summary["fold"])
            records.append(RunRecord(group, int(summary["run"]), path.parent, summary))
        return sorted(records, key=lambda r: (str(r.group), r.run) if final else (r.group, r.run))

    def decisions(self) -> dict[str, tuple]:
        """What the config and seed decide, per finished run (``fold0/run1``, ``all/run0``): its summary
        without timings and cache counters, its generations without their seconds, its best program's text.
        Two runs of one experiment (other machines, backends, ``--jobs``) compare equal when they evolved
        the same."""
        import pandas as pd

        found = {}
        for record in (*self.runs(), *self.runs(final=True)):
            summary = {key: value for key, value in record.summary.items() if key not in UNDECIDED}
            generations = pd.read_csv(RunFolder(record.folder).generations_csv).drop(columns="seconds")
            found[str(record.folder.relative_to(self.root))] = (
                summary,
                generations.to_dict(orient="list"),
                record.program.read_text(),
            )
        return found

    def best_run(self, *, fold: int | None = None, final: bool = False) -> RunRecord:
        """The run with the highest training F (the first of equals), of one fold or of all."""
        candidates = [r for r in self.runs(final=final) if fold is None or r.group == fold]
        if not candidates:
            where = "final runs" if final else ("runs" if fold is None else f"runs of fold {fold}")
            raise RunDirError(f"{self.root}: no finished {where}")
        return max(candidates, key=lambda r: (r.train_f, -_order(r)))

    def best_per_fold(self) -> dict[int, RunRecord]:
        """The best run (by training F) of every fold with a finished run."""
        return {fold: self.best_run(fold=fold) for fold in sorted({r.group for r in self.runs()})}

    @property
    def best_single(self) -> Path:
        """The prefix of the best single program's forms where a committee may be handed on (:meth:`write_best`)."""
        return self.root / f"{BEST}_single"

    def committee_folder(self, group: int | str) -> RunFolder:
        """``OUT/fold{f}/committee`` or ``OUT/all/committee``: a group's committee forms and summary."""
        return RunFolder(self.group_dir(group) / COMMITTEE_DIR)

    def ranked_runs(self, group: int | str) -> list[RunRecord]:
        """A group's finished runs by training F, best first (the first of equals first, as :meth:`best_run`)."""
        runs = [r for r in self.runs(final=group == FINAL) if r.group == group]
        return sorted(runs, key=lambda r: (-r.train_f, _order(r)))

    def clear_committees(self) -> None:
        """Remove every group's committee folder and OUT/best_single.* (they are chosen afresh from the runs)."""
        for folder in self.root.glob(f"*/{COMMITTEE_DIR}"):
            shutil.rmtree(folder)
        for suffix in PROGRAM_FORMS:
            self.best_single.with_suffix(suffix).unlink(missing_ok=True)

    def committee_handed_on(self) -> bool:
        """Whether OUT/best.* is the final runs' committee (its summary says it beat the best final run)."""
        summary = self.committee_folder(FINAL).summary_json
        return summary.is_file() and bool(read_json(summary, what="committee summary").get("handed_on"))

    def handed_on(self) -> RunRecord:
        """The program to deploy: the best final run (trained on every item) if any, else the best run."""
        return self.best_run(final=True) if self.runs(final=True) else self.best_run()

    def write_best(self, *, committee: bool = False) -> RunRecord:
        """Copy the handed-on program's three forms to OUT/best.*; return the best single run.

        ``committee`` (``protocol.committee`` set): the best single program goes to OUT/best_single.*
        too, and OUT/best.* is the final runs' committee where :meth:`committee_handed_on`.
        """
        record = self.handed_on()
        sources = {self.best: RunFolder(record.folder).best}
        if committee:
            sources[self.best_single] = sources[self.best]
            if self.committee_handed_on():
                sources[self.best] = self.committee_folder(FINAL).best
        for target, source in sources.items():
            for suffix in PROGRAM_FORMS:
                if source.with_suffix(suffix).is_file():
                    shutil.copyfile(source.with_suffix(suffix), target.with_suffix(suffix))
        return record


def _group_name(group: int | str) -> str:
    return FINAL if group == FINAL else f"fold{int(group)}"


def _order(record: RunRecord) -> int:
    group = -1 if record.group == FINAL else int(record.group)
    return group * 100_000 + record.run
