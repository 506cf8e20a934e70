"""Evolution jobs: the k-fold protocol of papers/001 (folds x runs) written into a results folder.

The folder's layout is :class:`brainprog.protocol.results.ResultsFolder`'s.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from brainprog.datasets.folds import folds_for, train_test
from brainprog.datasets.images import ImageSet
from brainprog.errors import ConfigError, RunDirError
from brainprog.evolution.costs import recorded_or_calibrated
from brainprog.evolution.engine import evolve
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.variation import size
from brainprog.programs.export import write_all_forms
from brainprog.programs.files import load_program_file, write_text_atomic
from brainprog.protocol.baselines import baseline_scores
from brainprog.protocol.config import RunConfig, config_from_dict
from brainprog.protocol.locking import RunLock
from brainprog.protocol.provenance import source_commit, versions
from brainprog.protocol.results import FINAL, FRONT_DIR, ResultsFolder
from brainprog.protocol.tables import (
    baselines_markdown,
    metrics_markdown,
    results_markdown,
    usage_table,
    write_generations,
)
from brainprog.records import read_json


def _recorded_config(data) -> RunConfig | None:
    """The config of an experiment record (None if it no longer builds)."""
    try:
        return config_from_dict(data)
    except ConfigError:
        return None


COST_IMAGES = 8
"""Items the cost model of a two-objective experiment is timed on (half calibrate it, half check it)."""


def open_dataset(config: RunConfig) -> ImageSet:
    """The config's data with every item checked (bad ones skipped and recorded, or raised) before folds are made."""
    data = config.data
    if data.kind == "frames":
        return ImageSet.open_frames(data.resolved_path(), every=data.frame_step, on_error=data.on_error).validate()
    return ImageSet.open(data.resolved_path(), on_error=data.on_error).validate()


class Experiment:
    """One configured experiment writing into one results folder."""

    def __init__(self, config: RunConfig, out: Path, *, jobs: int = 1, quiet: bool = False):
        self.seed_given = config.seed is not None
        if config.seed is None:
            config = dataclasses.replace(config, seed=int(np.random.SeedSequence().entropy % 2**32))
        self.config = config
        self.out = Path(out)
        self.folder = ResultsFolder(self.out)
        self.jobs = jobs
        self.quiet = quiet

    def run(self, *, resume: bool = False) -> pd.DataFrame:
        """Run every (test fold, run) pair not yet finished; return the results table."""
        if not resume and self.folder.experiment_json.exists():
            raise RunDirError(
                f"{self.out}: holds an earlier experiment; pass --resume to continue it or choose another --out"
            )
        self.config.data.resolved_path()  # a config without data is refused before the folder is made
        with RunLock(self.out):
            if resume and self.folder.experiment_json.exists():
                self._check_same_config()
            started = time.time()
            dataset = open_dataset(self.config)
            self._check_same_data(dataset)
            folds = folds_for(
                dataset, k=self.config.data.folds, seed=self.config.data.fold_seed, path=self.folder.folds_csv
            )
            self._write_experiment_json(started, finished=None)
            self.cost_model = self._cost_model(dataset) if self.config.gp.multi_objective else None
            test_folds = self.config.protocol.test_folds or tuple(range(self.config.data.folds))
            for fold in test_folds:
                train, test = self._stacks(dataset, folds, fold)
                self._baselines(fold, test, train)
                for run in range(self.config.protocol.runs_per_fold):
                    self._run_one(fold, run, train, test, resume)
            if self.config.protocol.final_runs:
                everything = self._stack(FINAL, dataset, dataset.stems)
                for run in range(self.config.protocol.final_runs):
                    self._run_one(FINAL, run, everything, None, resume)
            table = self._tables()
            self.folder.write_best()
            self._write_experiment_json(started, finished=time.time())
            return table

    def _check_same_config(self):
        """On resume: the config must be the recorded one; a seed drawn afresh yields to the recorded."""
        earlier = read_json(self.folder.experiment_json, what="experiment record")
        recorded_seed = earlier.get("config", {}).get("seed")
        if self.seed_given and self.config.seed != recorded_seed:
            raise RunDirError(
                f"{self.out}: --resume with seed {self.config.seed}, but the experiment was "
                f"started with seed {recorded_seed}"
            )
        # Compared as configs, so that a key added since with its default (gp.objectives) is no difference.
        if _recorded_config(earlier["config"]) != dataclasses.replace(self.config, seed=recorded_seed):
            raise RunDirError(f"{self.out}: --resume with a different config than the one recorded")
        self.config = dataclasses.replace(self.config, seed=earlier["config"]["seed"])

    def _check_same_data(self, dataset: ImageSet) -> None:
        """Record the data's fingerprint and skipped items; on resume, data already used must be unchanged."""
        self.data_record = {
            "path": str(dataset.root),
            "items": len(dataset),
            "fingerprint": dataset.fingerprint(),
            "skipped": dataset.skipped_record(),
        }
        if not self.folder.experiment_json.exists() or not self.folder.stacks.exists():
            return
        recorded = read_json(self.folder.experiment_json, what="experiment record").get("data") or {}
        if recorded.get("fingerprint") not in (None, self.data_record["fingerprint"]):
            raise RunDirError(
                f"{self.out}: the data in {dataset.root} changed since this experiment started (items added, removed "
                "or rewritten); resuming would mix old and new images: restore them, or start afresh in another --out"
            )

    def _write_experiment_json(self, started, finished):
        record = {
            "config": self.config.as_dict(),
            "seed": self.config.seed,
            "versions": versions(),
            "source_commit": source_commit(),
            "data": self.data_record,
            "jobs": self.jobs,
            "started": started,
            "finished": finished,
            "wall_seconds": None if finished is None else round(finished - started, 2),
        }
        write_text_atomic(self.folder.experiment_json, json.dumps(record, indent=1) + "\n")

    def _cost_model(self, dataset: ImageSet):
        """The per-primitive cost model of this experiment: OUT/cost_model.json, calibrated there on first use
        on :data:`COST_IMAGES` items spread over the data (half calibrate, half validate)."""
        picked = np.linspace(0, len(dataset) - 1, min(COST_IMAGES, len(dataset))).astype(int)
        images, _ = dataset.subset([dataset.stems[i] for i in picked]).load_all(
            resolution=tuple(self.config.data.resolution)
        )
        return recorded_or_calibrated(self.folder.cost_model_json, images, self.config.ads)

    def _stacks(self, dataset, folds, fold):
        train, test = train_test(folds, fold)
        return self._stack(f"fold{fold}_train", dataset, train), self._stack(f"fold{fold}_test", dataset, test)

    def _stack(self, prefix: str, dataset, keys) -> ImageStack:
        """The items ``keys`` at the evaluation resolution, written once under OUT/stacks."""
        stacks = self.folder.stacks
        stack = ImageStack(stacks / f"{prefix}_images.npy", stacks / f"{prefix}_masks.npy")
        if stack.images_path.exists() and stack.masks_path.exists():
            stack.arrays()  # a damaged stack is one line here, not in a worker
            return stack
        images, masks = dataset.subset(keys).load_all(resolution=tuple(self.config.data.resolution))
        return ImageStack.write(stacks, prefix, images, masks)

    def _baselines(self, fold, test, train):
        path = self.folder.baselines_json(fold)
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            scores = baseline_scores(test, self.config.ads, train=train, seed=self.config.seed)
            path.write_text(json.dumps({"fold": fold, **scores}, indent=1))

    def run_seed(self, group: int | str, run: int) -> np.random.SeedSequence:
        """The child seed of one run; ``group`` is a fold or ``"all"`` (seeded as fold number k = folds)."""
        fold = self.config.data.folds if group == FINAL else int(group)
        return np.random.SeedSequence(self.config.seed, spawn_key=(fold, run))

    def _evaluator(self, stack: ImageStack, jobs: int) -> Evaluator:
        return Evaluator(
            stack,
            self.config.ads,
            jobs=jobs,
            cache_bytes=self.config.cache_mb * 2**20,
            map_cache_bytes=self.config.map_cache_mb * 2**20,
            peak_weight=self.config.fitness.peak_weight,
            cost_model=self.cost_model,
        )

    def _run_one(self, group, run, train, test, resume):
        folder = self.folder.run_dir(group, run)
        if (folder / "summary.json").exists():
            return
        folder.mkdir(parents=True, exist_ok=True)
        gp = self.config.gp
        seed = self.run_seed(group, run)
        fold = None if group == FINAL else int(group)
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
            desc=f"{'all' if fold is None else f'fold{fold}'} run {run}",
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
        write_generations(folder / "generations.csv", state.stats)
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
        if gp.multi_objective:
            summary["predicted_ms"] = best.ms
            summary["front_size"] = len(state.front)
            self._write_front(folder, state.front, test, summary)
        write_text_atomic(folder / "summary.json", json.dumps(summary, indent=1) + "\n")

    def _write_front(self, folder: Path, front: list, test, summary: dict) -> None:
        """A run's Pareto front: every member's three forms in ``front/`` and one row each in ``front.csv``."""
        target = folder / FRONT_DIR
        target.mkdir(exist_ok=True)
        tested = (
            [None] * len(front)
            if test is None
            else self._evaluator(test, 1).metrics([m.program for m in front], [m.threshold for m in front])
        )
        rows = []
        for index, (member, metrics) in enumerate(zip(front, tested)):
            params = self.config.ads
            if member.threshold is not None:
                params = dataclasses.replace(params, proto_threshold=member.threshold)
            row = {
                "member": index,
                "train_f": float(member.metrics[:, 0].mean()),
                "test_f": None if metrics is None else float(metrics[:, 0].mean()),
                "predicted_ms": member.ms,
                "nodes": size(member.program),
                "program": f"{FRONT_DIR}/m{index:02d}.json",
            }
            meta = {"experiment": self.config.name, "fold": summary["fold"], "run": summary["run"]}
            meta |= {k: row[k] for k in ("member", "train_f", "test_f", "predicted_ms")}
            write_all_forms(
                target / f"m{index:02d}", member.program, params, meta | {"resolution": summary["resolution"]}
            )
            rows.append(row)
        pd.DataFrame(rows).to_csv(folder / "front.csv", index=False)

    def _tables(self) -> pd.DataFrame:
        columns = ("fold", "run", "train_f", "test_f", "nodes", "evolution_seconds")
        runs = self.folder.runs()
        rows = [{k: r.summary.get(k) for k in columns + METRIC_COLUMNS} for r in runs]
        table = pd.DataFrame(rows).sort_values(["fold", "run"])
        table.to_csv(self.out / "results.csv", index=False)
        final = [r.summary for r in self.folder.runs(final=True)]
        baselines = self._baseline_table()
        text = results_markdown(table, baselines) + metrics_markdown(table, baselines) + baselines_markdown(baselines)
        if final:
            text += (
                "\nFinal runs, trained on every item (no test set):\n\n| run | train F | nodes |\n|---|---|---|\n"
                + "".join(f"| {s['run']} | {s['train_f']:.3f} | {s['nodes']} |\n" for s in final)
            )
        (self.out / "results.md").write_text(text)
        programs = [load_program_file(r.program).program for r in runs]
        usage_table(programs).to_csv(self.out / "usage.csv", index=False)
        if self.config.gp.multi_objective:
            self.folder.front_table().to_csv(self.folder.front_csv, index=False)
        return table

    def _baseline_table(self) -> pd.DataFrame:
        folds = sorted({r.group for r in self.folder.runs()})
        rows = [read_json(self.folder.baselines_json(f), what="baselines record") for f in folds]
        table = pd.DataFrame(rows)
        table.to_csv(self.out / "baselines.csv", index=False)
        return table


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
