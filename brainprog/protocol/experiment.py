"""Evolution jobs: the k-fold protocol of papers/001 (folds x runs), results folders, locking.

Layout of a results folder::

    OUT/experiment.json        resolved config, master seed, versions, timings
    OUT/folds.csv              the fold of every item
    OUT/stacks/                training/test images at the evaluation resolution (.npy)
    OUT/fold{f}/run{r}/        config.json, generations.csv, checkpoint.json, best.{json,txt,py}, summary.json
    OUT/all/run{r}/            the same for runs trained on every item (protocol.final_runs; no test F)
    OUT/results.csv, results.md   papers/001 Tables 5-6: train/test F per fold and run, mean and sigma
    OUT/baselines.csv          Itti-Koch and the central ellipse on the same test folds
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
from deap import gp
from tqdm import tqdm

from brainprog.datasets.folds import assign_folds, train_test, write_folds_csv
from brainprog.datasets.images import ImageSet
from brainprog.errors import RunDirError
from brainprog.evolution.engine import STAT_COLUMNS, evolve
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.variation import size
from brainprog.programs.export import write_all_forms
from brainprog.programs.files import load_program_file
from brainprog.programs.trees import KIND_NAMES, is_constant
from brainprog.protocol.baselines import baseline_scores
from brainprog.protocol.config import RunConfig

PACKAGES = (
    "numpy",
    "opencv-contrib-python-headless",
    "scikit-image",
    "scikit-learn",
    "deap",
    "joblib",
    "pandas",
    "matplotlib",
)


def versions() -> dict:
    """Versions of Python, brainprog and its main dependencies."""
    found = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in ("brainprog",) + PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = None
    return found


def source_commit() -> str | None:
    """The git commit of the running brainprog checkout ('+dirty' if modified), or None."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+dirty" if dirty else "")


class RunLock:
    """An exclusive lock on a results folder (a file holding the owner's PID)."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / ".lock"

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            owner = self._owner()
            if owner is not None and _alive(owner):
                raise RunDirError(f"{self.path.parent}: in use by a live run (pid {owner})") from None
            self.path.unlink(missing_ok=True)
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        with os.fdopen(fd, "w") as handle:
            handle.write(str(os.getpid()))
        return self

    def __exit__(self, *exc):
        self.path.unlink(missing_ok=True)

    def _owner(self) -> int | None:
        try:
            return int(self.path.read_text().strip())
        except (OSError, ValueError):
            return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def open_dataset(config: RunConfig) -> ImageSet:
    data = config.data
    if data.kind == "frames":
        return ImageSet.open_frames(data.resolved_path(), every=data.frame_step, on_error=data.on_error)
    return ImageSet.open(data.resolved_path(), on_error=data.on_error)


class Experiment:
    """One configured experiment writing into one results folder."""

    def __init__(self, config: RunConfig, out: Path, *, jobs: int = 1, quiet: bool = False):
        self.seed_given = config.seed is not None
        if config.seed is None:
            config = dataclasses.replace(config, seed=int(np.random.SeedSequence().entropy % 2**32))
        self.config = config
        self.out = Path(out)
        self.jobs = jobs
        self.quiet = quiet

    def run(self, *, resume: bool = False) -> pd.DataFrame:
        """Run every (test fold, run) pair not yet finished; return the results table."""
        if not resume and (self.out / "experiment.json").exists():
            raise RunDirError(
                f"{self.out}: holds an earlier experiment; pass --resume to continue it or choose another --out"
            )
        with RunLock(self.out):
            if resume and (self.out / "experiment.json").exists():
                self._check_same_config()
            started = time.time()
            dataset = open_dataset(self.config)
            folds = assign_folds(
                dataset.stems,
                k=self.config.data.folds,
                seed=self.config.data.fold_seed,
                groups=dataset.groups if self.config.data.kind == "frames" else None,
            )
            write_folds_csv(self.out / "folds.csv", folds, dataset.groups)
            self._write_experiment_json(started, finished=None)
            test_folds = self.config.protocol.test_folds or tuple(range(self.config.data.folds))
            for fold in test_folds:
                train, test = self._stacks(dataset, folds, fold)
                self._baselines(fold, test, train)
                for run in range(self.config.protocol.runs_per_fold):
                    self._run_one(f"fold{fold}", run, train, test, resume)
            if self.config.protocol.final_runs:
                everything = self._stack("all", dataset, dataset.stems)
                for run in range(self.config.protocol.final_runs):
                    self._run_one("all", run, everything, None, resume)
                hand_on(self.out)
            table = self._tables()
            self._write_experiment_json(started, finished=time.time())
            return table

    def _check_same_config(self):
        """On resume: the config must be the recorded one; a seed drawn afresh yields to the recorded."""
        earlier = json.loads((self.out / "experiment.json").read_text())
        recorded_seed = earlier["config"]["seed"]
        if self.seed_given and self.config.seed != recorded_seed:
            raise RunDirError(
                f"{self.out}: --resume with seed {self.config.seed}, but the experiment was "
                f"started with seed {recorded_seed}"
            )
        if earlier["config"] != self.config.as_dict() | {"seed": recorded_seed}:
            raise RunDirError(f"{self.out}: --resume with a different config than the one recorded")
        self.config = dataclasses.replace(self.config, seed=earlier["config"]["seed"])

    def _write_experiment_json(self, started, finished):
        record = {
            "config": self.config.as_dict(),
            "seed": self.config.seed,
            "versions": versions(),
            "source_commit": source_commit(),
            "jobs": self.jobs,
            "started": started,
            "finished": finished,
            "wall_seconds": None if finished is None else round(finished - started, 2),
        }
        (self.out / "experiment.json").write_text(json.dumps(record, indent=1) + "\n")

    def _stacks(self, dataset, folds, fold):
        train, test = train_test(folds, fold)
        return self._stack(f"fold{fold}_train", dataset, train), self._stack(f"fold{fold}_test", dataset, test)

    def _stack(self, prefix: str, dataset, keys) -> ImageStack:
        """The items ``keys`` at the evaluation resolution, written once under OUT/stacks."""
        stack = ImageStack(self.out / "stacks" / f"{prefix}_images.npy", self.out / "stacks" / f"{prefix}_masks.npy")
        if stack.images_path.exists() and stack.masks_path.exists():
            return stack
        images, masks = dataset.subset(keys).load_all(resolution=tuple(self.config.data.resolution))
        return ImageStack.write(self.out / "stacks", prefix, images, masks)

    def _baselines(self, fold, test, train):
        path = self.out / f"fold{fold}" / "baselines.json"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            scores = baseline_scores(test, self.config.ads, train=train, seed=self.config.seed)
            path.write_text(json.dumps({"fold": fold, **scores}, indent=1))

    def run_seed(self, group: str, run: int) -> np.random.SeedSequence:
        """The child seed of one run; ``group`` is 'fold<k>' or 'all' (seeded as fold number k = folds)."""
        fold = self.config.data.folds if group == "all" else int(group.removeprefix("fold"))
        return np.random.SeedSequence(self.config.seed, spawn_key=(fold, run))

    def _evaluator(self, stack: ImageStack, jobs: int) -> Evaluator:
        return Evaluator(
            stack,
            self.config.ads,
            jobs=jobs,
            cache_bytes=self.config.cache_mb * 2**20,
            map_cache_bytes=self.config.map_cache_mb * 2**20,
            peak_weight=self.config.fitness.peak_weight,
        )

    def _run_one(self, group, run, train, test, resume):
        folder = self.out / group / f"run{run}"
        if (folder / "summary.json").exists():
            return
        folder.mkdir(parents=True, exist_ok=True)
        gp = self.config.gp
        seed = self.run_seed(group, run)
        fold = None if group == "all" else int(group.removeprefix("fold"))
        (folder / "config.json").write_text(
            json.dumps(
                {
                    "config": self.config.as_dict(),
                    "fold": fold,
                    "run": run,
                    "seed": {"entropy": seed.entropy, "spawn_key": list(seed.spawn_key)},
                    "versions": versions(),
                },
                indent=1,
            )
            + "\n"
        )
        evaluator = self._evaluator(train, self.jobs)
        bar = tqdm(
            total=gp.generations + 1,
            desc=f"{group} run {run}",
            disable=self.quiet,
            unit="gen",
            leave=True,
            dynamic_ncols=True,
        )
        checkpoint = folder / "checkpoint.json"

        def progress(state, row):
            bar.n = state.generation + 1
            bar.set_postfix(best=f"{state.best.fitness:.3f}", refresh=False)
            bar.refresh()

        started = time.perf_counter()
        state = evolve(gp, seed, evaluator, checkpoint=checkpoint, resume=resume, on_generation=progress)
        bar.close()
        _write_generations(folder / "generations.csv", state.stats)
        best = state.best
        test_metrics = None if test is None else self._evaluator(test, 1).metrics([best.program], [best.threshold])[0]
        summary = {
            "fold": fold,
            "run": run,
            "train_f": float(best.metrics[:, 0].mean()),
            "test_f": None if test_metrics is None else float(test_metrics[:, 0].mean()),
            "test_f_per_image": None if test_metrics is None else test_metrics[:, 0].tolist(),
            **run_metrics(best, test_metrics),
            "nodes": size(state.best.program),
            "used_kinds": state.best.program.used_kinds(),
            "evolution_seconds": round(state.seconds, 2),
            "session_seconds": round(time.perf_counter() - started, 2),
            "image_evaluations": evaluator.image_evaluations,
            "caches": evaluator.cache_stats(),
            "resolution": list(self.config.data.resolution),
            "generations_run": state.generation,
            "stopped": state.stopped,
        }
        params = self.config.ads
        if best.threshold is not None:
            params = dataclasses.replace(params, proto_threshold=best.threshold)
        write_all_forms(
            folder / "best",
            best.program,
            params,
            {
                "experiment": self.config.name,
                "fold": fold,
                "run": run,
                "train_f": summary["train_f"],
                "test_f": summary["test_f"],
                "resolution": summary["resolution"],
            },
        )
        (folder / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")

    def _tables(self) -> pd.DataFrame:
        rows = []
        for path in sorted(self.out.glob("fold*/run*/summary.json")):
            s = json.loads(path.read_text())
            rows.append({k: s.get(k) for k in ("fold", "run", "train_f", "test_f", "nodes", "evolution_seconds")})
            rows[-1].update({k: s.get(k) for k in METRIC_COLUMNS})
        table = pd.DataFrame(rows).sort_values(["fold", "run"])
        table.to_csv(self.out / "results.csv", index=False)
        final = [json.loads(p.read_text()) for p in sorted(self.out.glob("all/run*/summary.json"))]
        baselines = self._baseline_table()
        text = results_markdown(table, baselines) + metrics_markdown(table, baselines) + baselines_markdown(baselines)
        if final:
            text += (
                "\nFinal runs, trained on every item (no test set):\n\n| run | train F | nodes |\n|---|---|---|\n"
                + "".join(f"| {s['run']} | {s['train_f']:.3f} | {s['nodes']} |\n" for s in final)
            )
        (self.out / "results.md").write_text(text)
        programs = [load_program_file(p).program for p in sorted(self.out.glob("fold*/run*/best.json"))]
        usage_table(programs).to_csv(self.out / "usage.csv", index=False)
        return table

    def _baseline_table(self) -> pd.DataFrame:
        rows = [json.loads(p.read_text()) for p in sorted(self.out.glob("fold*/baselines.json"))]
        table = pd.DataFrame(rows)
        table.to_csv(self.out / "baselines.csv", index=False)
        return table


def usage_table(programs: list) -> pd.DataFrame:
    """papers/001 Fig. 9: how often each function and terminal appears in the best programs.

    A visual-map tree is counted only where the EFI reads its conspicuity map. ``programs`` is
    the share of best programs using the name at least once in that tree kind.
    """
    counts: dict = {}
    for program in programs:
        used = set(program.used_kinds()) | {"EFI"}
        for kind, tree in zip(KIND_NAMES, program.trees):
            if kind not in used:
                continue
            seen = set()
            for node in tree:
                if is_constant(node):
                    continue
                role = "terminal" if isinstance(node, gp.Terminal) else "function"
                entry = counts.setdefault((kind, role, node.name), [0, 0])
                entry[0] += 1
                if node.name not in seen:
                    entry[1] += 1
                    seen.add(node.name)
    rows = [
        {"kind": k, "role": r, "name": n, "count": c, "programs": u / max(1, len(programs))}
        for (k, r, n), (c, u) in counts.items()
    ]
    columns = ["kind", "role", "name", "count", "programs"]
    return pd.DataFrame(rows, columns=columns).sort_values(["kind", "role", "count"], ascending=[True, True, False])


def results_markdown(table: pd.DataFrame, baselines: pd.DataFrame) -> str:
    """papers/001 Tables 5-6: per fold and run, train and test F; mean and sigma per fold."""
    lines = [
        "| fold | runs | train F (mean ± σ) | test F (mean ± σ) | best run test F | Itti-Koch test F | "
        "central ellipse test F |",
        "|---|---|---|---|---|---|---|",
    ]
    for fold, group in table.groupby("fold"):
        base = baselines[baselines["fold"] == fold]
        itti = f"{base['itti_test_f'].iloc[0]:.3f}" if len(base) else "–"
        ellipse = f"{base['ellipse_test_f'].iloc[0]:.3f}" if len(base) else "–"
        lines.append(
            f"| {fold} | {len(group)} | {group.train_f.mean():.3f} ± {group.train_f.std(ddof=0):.3f} | "
            f"{group.test_f.mean():.3f} ± {group.test_f.std(ddof=0):.3f} | "
            f"{group.loc[group.train_f.idxmax(), 'test_f']:.3f} | {itti} | {ellipse} |"
        )
    lines.append(
        f"| all | {len(table)} | {table.train_f.mean():.3f} ± {table.train_f.std(ddof=0):.3f} | "
        f"{table.test_f.mean():.3f} ± {table.test_f.std(ddof=0):.3f} | | "
        + (
            f"{baselines.itti_test_f.mean():.3f} | {baselines.ellipse_test_f.mean():.3f} |"
            if len(baselines)
            else "– | – |"
        )
    )
    lines += ["", "Per run:", "", "| fold | run | train F | test F | nodes |", "|---|---|---|---|---|"]
    lines += [f"| {r.fold} | {r.run} | {r.train_f:.3f} | {r.test_f:.3f} | {r.nodes} |" for r in table.itertuples()]
    return "\n".join(lines) + "\n"


METRIC_COLUMNS = (
    "train_fitness",
    "train_peak_inside",
    "train_centroid_inside",
    "test_peak_inside",
    "test_centroid_inside",
    "proto_threshold",
    "generations_run",
    "stopped",
)
"""Per-run columns of results.csv beyond papers/001's (see :func:`run_metrics`)."""


def run_metrics(best, test_metrics) -> dict:
    """A run's best program: its fitness, the shares of images whose |SM| peak and proto-object centroid
    lie inside the object (train and test), its threshold (evolved or the stream's: None)."""
    train = best.metrics.mean(axis=0)
    test = None if test_metrics is None else test_metrics.mean(axis=0)
    return {
        "train_fitness": best.fitness,
        "train_peak_inside": float(train[1]),
        "train_centroid_inside": float(train[2]),
        "test_peak_inside": None if test is None else float(test[1]),
        "test_centroid_inside": None if test is None else float(test[2]),
        "proto_threshold": best.threshold,
    }


def metrics_markdown(table: pd.DataFrame, baselines: pd.DataFrame) -> str:
    """Per fold (mean over runs): F, peak-inside and centroid-inside shares, train and test; baselines' too."""
    lines = [
        "",
        "Peak and centroid inside the object (share of images; mean over the runs of a fold):",
        "",
        "| fold | train F | train peak in | train centroid in | test F | test peak in | test centroid in | "
        "Itti-Koch peak in | ellipse centroid in |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    columns = ("train_f", "train_peak_inside", "train_centroid_inside", "test_f", "test_peak_inside")
    columns += ("test_centroid_inside",)
    base_columns = ("itti_peak_inside", "ellipse_centroid_inside")

    def cell(frame, column):
        values = frame[column].dropna() if column in frame else []
        return f"{values.mean():.3f}" if len(values) else "–"

    for fold, group in list(table.groupby("fold")) + [("all", table)]:
        base = baselines if fold == "all" else baselines[baselines["fold"] == fold]
        cells = [cell(group, c) for c in columns] + [cell(base, c) for c in base_columns]
        lines.append(f"| {fold} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def baselines_markdown(baselines: pd.DataFrame) -> str:
    """Per test fold: the three baselines' test F (the pixel classifier's as a plain mask F) and its ms/image."""
    if "pixel_classifier_test_f" not in baselines:
        return ""
    lines = [
        "",
        "Baselines on the test folds (pixel classifier: scikit-image multiscale features + random forest trained "
        "on the training folds, its mask scored as a plain mask F):",
        "",
        "| fold | Itti-Koch F | central ellipse F | pixel classifier F | pixel classifier ms/image | training s |",
        "|---|---|---|---|---|---|",
    ]
    for r in baselines.itertuples():
        lines.append(
            f"| {r.fold} | {r.itti_test_f:.3f} | {r.ellipse_test_f:.3f} | {r.pixel_classifier_test_f:.3f} | "
            f"{r.pixel_classifier_ms_per_image:.1f} | {r.pixel_classifier_training_seconds:.1f} |"
        )
    means = baselines.mean(numeric_only=True)
    lines.append(
        f"| all | {means.itti_test_f:.3f} | {means.ellipse_test_f:.3f} | {means.pixel_classifier_test_f:.3f} | "
        f"{means.pixel_classifier_ms_per_image:.1f} | {means.pixel_classifier_training_seconds:.1f} |"
    )
    return "\n".join(lines) + "\n"


def hand_on(out: Path) -> None:
    """Copy the program the protocol hands on (the best final run by training F) to OUT/best.{json,txt,py}."""
    summaries = [json.loads(p.read_text()) for p in sorted(out.glob("all/run*/summary.json"))]
    if not summaries:
        return
    chosen = max(summaries, key=lambda s: s["train_fitness"])
    for suffix in (".json", ".txt", ".py"):
        source = out / "all" / f"run{chosen['run']}" / f"best{suffix}"
        (out / f"best{suffix}").write_bytes(source.read_bytes())


def _write_generations(path: Path, stats: list) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=STAT_COLUMNS)
        writer.writeheader()
        for row in stats:
            writer.writerow({k: row[k] for k in STAT_COLUMNS})
