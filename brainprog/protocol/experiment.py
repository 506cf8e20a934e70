"""Evolution jobs: the k-fold protocol of papers/001 (folds x runs) written into a results folder.

The folder's layout is :class:`brainprog.protocol.results.ResultsFolder`'s.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import queue
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from brainprog.datasets.augment import augmented
from brainprog.datasets.folds import folds_for, train_test
from brainprog.datasets.images import ImageSet
from brainprog.datasets.readers import is_sequence
from brainprog.errors import ConfigError, RunDirError
from brainprog.evolution.costs import recorded_or_calibrated
from brainprog.evolution.engine import evolve
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.variation import size
from brainprog.programs.export import RUN_FORMATS, SUFFIXES, export_committee, write_all_forms
from brainprog.programs.files import load_program_file, load_single_program
from brainprog.protocol.baselines import baseline_scores
from brainprog.protocol.committees import THRESHOLDS, committee_f, select_committee
from brainprog.protocol.config import ClusterConfig, RunConfig, config_from_dict
from brainprog.protocol.fronts import FrontMember, write_front
from brainprog.protocol.locking import RunLock
from brainprog.protocol.results import FINAL, ResultsFolder
from brainprog.protocol.tables import (
    baselines_markdown,
    committees_markdown,
    metrics_markdown,
    results_markdown,
    usage_table,
    write_generations,
)
from brainprog.provenance import source_commit, versions
from brainprog.records import read_json
from brainprog.safety import write_atomic

__all__ = [
    "made_with",
    "COST_IMAGES",
    "config_dataset",
    "open_dataset",
    "Experiment",
    "AUGMENT_SPAWN",
    "CellStopped",
    "METRIC_COLUMNS",
    "scored_baselines",
    "run_metrics",
    "COMMITTEE_COLUMNS",
]


def _recorded_config(data) -> RunConfig | None:
    """The config of an experiment record (None if it no longer builds)."""
    try:
        return config_from_dict(data)
    except ConfigError:
        return None


def _as_compared(config: RunConfig) -> RunConfig:
    """``config`` as two runs of one experiment are compared: where the job runs (the cluster table) is no
    difference, nor where its split is written down (``data.folds_file``; the split itself must be the
    folder's folds.csv, which :func:`~brainprog.datasets.folds.folds_for` checks), nor ``protocol.committee``
    (chosen from the finished runs each time the tables are written)."""
    return dataclasses.replace(
        config,
        cluster=ClusterConfig(),
        data=dataclasses.replace(config.data, folds_file=""),
        protocol=dataclasses.replace(config.protocol, committee=None),
    )


def made_with(config: RunConfig, fingerprint: str | None) -> dict:
    """The stamp of every file an experiment reuses: its config's hash (seed and cluster aside), seed and data.

    Parameters
    ----------
    config : RunConfig
        The experiment's config, its seed set.
    fingerprint : str or None
        The data's :meth:`ImageSet.fingerprint`.
    """
    settings = _as_compared(dataclasses.replace(config, seed=None)).as_dict()
    del settings["data"]["folds_file"]  # a key added since: the stamps of earlier experiments stay valid
    del settings["protocol"]["committee"]  # likewise; and a committee is chosen from finished runs, changing none
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()
    return {"config_sha256": digest, "seed": config.seed, "data": fingerprint}


def _stamp_difference(found: dict, expected: dict) -> str:
    """What a stamp differs in from the expected one, in words."""
    if found.get("seed") != expected["seed"]:
        return f"seed {found.get('seed')} (this resume: seed {expected['seed']})"
    if found.get("config_sha256") != expected["config_sha256"]:
        return "another config"
    return "other data (images or masks added, removed or rewritten)"


COST_IMAGES = 8
"""Items the cost model of a two-objective experiment is timed on (half calibrate it, half check it)."""


def config_dataset(config: RunConfig) -> ImageSet:
    """The config's data as an image set (an image folder, or every ``frame_step``-th frame of videos), unchecked."""
    data = config.data
    if data.kind == "frames":
        root = data.resolved_path()
        missing = [name for name in data.sequences if not is_sequence(root / name)]
        if missing:
            raise ConfigError(f"data.sequences: {missing[0]!r} is not a sequence folder (with frames/) in {root}")
        sequences = list(data.sequences) or None
        return ImageSet.open_frames(root, sequences=sequences, every=data.frame_step, on_error=data.on_error)
    return ImageSet.open(data.resolved_path(), on_error=data.on_error)


def open_dataset(config: RunConfig) -> ImageSet:
    """The config's data with every item checked (bad ones skipped and recorded, or raised) before folds are made."""
    return config_dataset(config).validate()


class Experiment:
    """One configured experiment writing into one results folder.

    ``cells``: run only these (group, run) cells of the grid (a group is a fold number or
    ``"all"``), without writing the tables; :meth:`merge` writes them once every cell is finished.
    A cell's result depends only on the seed, its fold and its run, wherever and however it runs.
    """

    def __init__(self, config: RunConfig, out: Path, *, jobs: int = 1, quiet: bool = False, cells=None):
        self.seed_given = config.seed is not None
        if config.seed is None:
            config = dataclasses.replace(config, seed=int(np.random.SeedSequence().entropy % 2**32))
        self.config = config
        self.out = Path(out)
        self.folder = ResultsFolder(self.out)
        self.jobs = jobs
        self.quiet = quiet
        self.cells = None if cells is None else tuple(cells)

    def grid(self) -> list[tuple]:
        """Every (group, run) cell of the protocol: test folds x runs, then the final runs."""
        protocol = self.config.protocol
        folds = protocol.test_folds or tuple(range(self.config.data.folds))
        cells = [(fold, run) for fold in folds for run in range(protocol.runs_per_fold)]
        return cells + [(FINAL, run) for run in range(protocol.final_runs)]

    def run(self, *, resume: bool = False) -> pd.DataFrame | None:
        """Run every cell not yet finished (or only ``cells``); return the results table (None for ``cells``)."""
        selected = self._selected()
        if self.folder.experiment_json.exists() and not resume and self.cells is None:
            raise RunDirError(
                f"{self.out}: holds an earlier experiment; pass --resume to continue it or choose another --out"
            )
        self.config.data.resolved_path()  # a config without data is refused before the folder is made
        if self.cells is not None and not self.seed_given and not self.folder.experiment_json.exists():
            raise ConfigError("--fold/--run: give the seed (in the config or --seed), so that cells run apart share it")
        with contextlib.ExitStack() as held:
            # the scheduler is reached before the folder is made, so an unreachable one leaves nothing behind
            client = held.enter_context(self._client()) if self.config.cluster.backend == "dask" else None
            if self.cells is None:
                held.enter_context(RunLock(self.out))
            earlier = 0.0  # the wall seconds of the sessions before this one that ended
            if self.folder.experiment_json.exists():
                earlier = float(self._check_same_config().get("wall_seconds") or 0.0)
            started = time.time()
            dataset = open_dataset(self.config)
            self._check_one_experiment(dataset)
            data = self.config.data
            folds = folds_for(
                dataset, k=data.folds, seed=data.fold_seed, path=self.folder.folds_csv, split=data.resolved_folds_file()
            )
            if self.cells is None or not self.folder.experiment_json.exists():
                self._write_experiment_json(started, finished=None, earlier=earlier)
            self.cost_model = self._cost_model(dataset) if self.config.gp.multi_objective else None
            stacks = {}
            for group in dict.fromkeys(group for group, _ in selected):
                if group == FINAL:
                    stacks[group] = (self._stack(self.folder.stack(FINAL), dataset, dataset.stems, augment=FINAL), None)
                else:
                    stacks[group] = self._stacks(dataset, folds, group)
                    self._baselines(group, stacks[group][1], stacks[group][0])
            self._run_cells([(group, run, *stacks[group]) for group, run in selected], resume, client)
            if self.cells is not None:
                return None
            return self._finish(started, earlier)

    def merge(self) -> pd.DataFrame:
        """Write the tables and the handed-on program from the finished cells (all of the grid must be)."""
        with RunLock(self.out):
            if not self.folder.experiment_json.exists():
                raise RunDirError(f"{self.out}: no experiment here to merge (no {self.folder.experiment_json.name})")
            recorded = self._check_same_config()
            self.data_record = recorded.get("data")
            self.stamp = made_with(self.config, (self.data_record or {}).get("fingerprint"))
            self._check_stamps()
            missing = [cell for cell in self.grid() if not self._finished(*cell)]
            if missing:
                names = ", ".join(self.folder.cell_name(g, r) for g, r in missing[:6])
                more = f" and {len(missing) - 6} more" if len(missing) > 6 else ""
                raise RunDirError(f"{self.out}: {len(missing)} cells not finished ({names}{more}); run them first")
            return self._finish(recorded.get("started") or time.time())

    def _finish(self, started: float, earlier: float = 0.0) -> pd.DataFrame:
        committee = self.config.protocol.committee is not None
        self.folder.clear_committees()  # those of an earlier session, perhaps with another protocol.committee
        table = self._tables(self._committees() if committee else {})
        self.folder.write_best(committee=committee)
        self._write_experiment_json(started, finished=time.time(), earlier=earlier)
        return table

    def _selected(self) -> list[tuple]:
        """The cells to run: ``cells`` (each checked against the grid), else the whole grid."""
        grid = self.grid()
        if self.cells is None:
            return grid
        unknown = [cell for cell in self.cells if cell not in grid]
        if unknown:
            group, run = unknown[0]
            raise ConfigError(
                f"--fold {group} --run {run}: not a cell of this experiment (test folds "
                f"{sorted({g for g, _ in grid if g != FINAL})}, runs 0..{self.config.protocol.runs_per_fold - 1}"
                f"{', final runs: --fold all' if self.config.protocol.final_runs else ''})"
            )
        return [cell for cell in grid if cell in self.cells]

    def _finished(self, group, run) -> bool:
        return self.folder.run_folder(group, run).summary_json.exists()

    @contextlib.contextmanager
    def _client(self):
        """The ``distributed.Client`` of the config's Dask scheduler (its line, with the dashboard, printed)."""
        from brainprog.evolution.cluster import connect, describe, disconnect, lost

        cluster = self.config.cluster
        client = connect(scheduler=cluster.scheduler, scheduler_file=cluster.scheduler_file)
        try:
            print(f"brainprog: {describe(client)}", file=sys.stderr, flush=True)
        except BaseException as exc:
            client.close()
            raise lost(client, exc) from None
        try:
            yield client
        finally:
            disconnect(client)

    def _run_cells(self, cells: list, resume: bool, client) -> None:
        """Run the cells: one after another on the local backend, side by side on a Dask ``client``'s cluster."""
        cells = [cell for cell in cells if not self._finished(*cell[:2])]
        if client is None:
            for group, run, train, test in cells:
                self._run_one(group, run, train, test, resume)
            return
        if not cells:
            return
        from brainprog.evolution.cluster import worker_slices

        where = worker_slices(client, len(cells))
        side_by_side = len(where)
        slots = queue.SimpleQueue()  # slot i: the i-th slice of the workers, and the i-th progress bar
        for slot in range(side_by_side):
            slots.put(slot)

        stop = threading.Event()  # set when one cell fails or the job is interrupted: the others stop after
        # their current generation (checkpointed), so that --resume continues exactly

        def run_in_a_slot(group, run, train, test):
            slot = slots.get()
            try:
                self._run_one(group, run, train, test, resume, cluster=where[slot], position=slot, stop=stop)
            finally:
                slots.put(slot)

        with ThreadPoolExecutor(side_by_side, thread_name_prefix="brainprog-cell") as pool:
            futures = [pool.submit(run_in_a_slot, *cell) for cell in cells]
            try:
                for future in as_completed(futures):
                    future.result()
            finally:
                stop.set()
                pool.shutdown(wait=True, cancel_futures=True)

    def _check_same_config(self) -> dict:
        """On resume: the config must be the recorded one; a seed drawn afresh yields to the recorded.

        Returns the experiment record it read.
        """
        earlier = read_json(self.folder.experiment_json, what="experiment record")
        recorded_seed = earlier.get("config", {}).get("seed")
        if self.seed_given and self.config.seed != recorded_seed:
            raise RunDirError(
                f"{self.out}: --resume with seed {self.config.seed}, but the experiment was "
                f"started with seed {recorded_seed}"
            )
        # Compared as configs, so that a key added since with its default (gp.objectives) is no difference;
        # nor is where the job runs or where its split is written down (_as_compared). An unset
        # protocol.pixel_classifier yields to the recorded one (experiments from when it defaulted to true).
        recorded = _recorded_config({key: value for key, value in earlier["config"].items() if key != "cluster"})
        config = dataclasses.replace(self.config, seed=recorded_seed)
        if config.protocol.pixel_classifier is None and recorded is not None:
            protocol = dataclasses.replace(config.protocol, pixel_classifier=recorded.protocol.pixel_classifier)
            config = dataclasses.replace(config, protocol=protocol)
        if recorded is None or _as_compared(recorded) != _as_compared(config):
            raise RunDirError(f"{self.out}: --resume with a different config than the one recorded")
        self.config = config
        return earlier

    def _check_one_experiment(self, dataset: ImageSet) -> None:
        """Refuse a folder whose files were not all made with this config, seed and data.

        The data must be the recorded one (``experiment.json``); without that record (deleted) a
        seed not given is taken from the files. Every file of :meth:`ResultsFolder.stamped_files`
        must carry this stamp (:func:`made_with`), and a
        checkpoint is checked when it is resumed, so that a resume never mixes two experiments.
        """
        self.data_record = {
            "path": str(dataset.root),
            "items": len(dataset),
            "fingerprint": dataset.fingerprint(),
            "skipped": dataset.skipped_record(),
        }
        if self.folder.experiment_json.exists():
            recorded = read_json(self.folder.experiment_json, what="experiment record").get("data") or {}
            if recorded.get("fingerprint") != self.data_record["fingerprint"]:
                raise RunDirError(
                    f"{self.out}: the data in {dataset.root} changed since this experiment started (items added, "
                    "removed or rewritten); resuming would mix old and new images: restore them, or start afresh "
                    "in another --out"
                )
        elif not self.seed_given:
            for path in self.folder.stamped_files():
                seed = (read_json(path, what="run record").get("made_with") or {}).get("seed")
                if isinstance(seed, int):
                    self.config = dataclasses.replace(self.config, seed=seed)
                    break
        self.stamp = made_with(self.config, self.data_record["fingerprint"])
        self._check_stamps()

    def _check_stamps(self) -> None:
        """RunDirError naming the first file not stamped with :attr:`stamp`."""
        for path in self.folder.stamped_files():
            found = read_json(path, what="record of the experiment").get("made_with") if path.exists() else None
            if not isinstance(found, dict):
                raise RunDirError(
                    f"{path}: does not record the config, seed and data it was made with, so {self.out} cannot "
                    "be proven to hold one experiment; start afresh in another --out"
                )
            if found != self.stamp:
                raise RunDirError(
                    f"{path}: made with {_stamp_difference(found, self.stamp)}; resuming would mix two experiments "
                    f"in {self.out}: resume with the config, seed and data it was made with, or use another --out"
                )

    def _write_experiment_json(self, started, finished, earlier: float = 0.0):
        """``wall_seconds`` adds ``earlier``, the sessions before a resume that ended (a killed one's is not known)."""
        record = {
            "config": self.config.as_dict(),
            "seed": self.config.seed,
            "versions": versions(),
            "source_commit": source_commit(),
            "data": self.data_record,
            "made_with": self.stamp,
            "jobs": self.jobs,
            "started": started,
            "finished": finished,
            "wall_seconds": None if finished is None else round(earlier + finished - started, 2),
        }
        write_atomic(self.folder.experiment_json, json.dumps(record, indent=1) + "\n")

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
        return (
            self._stack(self.folder.stack(fold, "train"), dataset, train, augment=fold),
            self._stack(self.folder.stack(fold, "test"), dataset, test),
        )

    def _stack(self, stack: ImageStack, dataset, keys, *, augment=None) -> ImageStack:
        """The items ``keys`` at the evaluation resolution in ``stack`` (under OUT/stacks), written once; a
        training stack (``augment``: its group, a fold or ``"all"``) with the config's altered copies after them."""
        if stack.images_path.exists() and stack.masks_path.exists():
            stack.arrays()  # a damaged stack is one line here, not in a worker
            return stack
        images, masks = dataset.subset(keys).load_all(resolution=tuple(self.config.data.resolution))
        if augment is not None and self.config.augment.copies:
            group = self.config.data.folds if augment == FINAL else int(augment)
            seed = np.random.SeedSequence(self.config.seed, spawn_key=(AUGMENT_SPAWN, group))
            images, masks = augmented(images, masks, self.config.augment, rng=np.random.default_rng(seed))
        if not self.folder.stacks_stamp.exists():
            write_atomic(self.folder.stacks_stamp, json.dumps({"made_with": self.stamp}, indent=1) + "\n")
        return stack.save(images, masks)

    def _baselines(self, fold, test, train):
        path = self.folder.baselines_json(fold)
        if not path.exists():
            scores = baseline_scores(
                test,
                self.config.ads,
                train=train if self.config.pixel_classifier() else None,
                seed=self.config.seed,
                jobs=self.jobs,
            )
            write_atomic(path, json.dumps({"fold": fold, **scores, "made_with": self.stamp}, indent=1))

    def run_seed(self, group: int | str, run: int) -> np.random.SeedSequence:
        """The child seed of one run; ``group`` is a fold or ``"all"`` (seeded as fold number k = folds)."""
        fold = self.config.data.folds if group == FINAL else int(group)
        return np.random.SeedSequence(self.config.seed, spawn_key=(fold, run))

    def _evaluator(self, stack: ImageStack, jobs: int, cluster=None) -> Evaluator:
        return Evaluator(
            stack,
            self.config.ads,
            jobs=jobs,
            cluster=cluster,
            cache_bytes=self.config.cache_mb * 2**20,
            map_cache_bytes=self.config.map_cache_mb * 2**20,
            peak_weight=self.config.fitness.peak_weight,
            centroid_weight=self.config.fitness.centroid_weight,
            cost_model=self.cost_model,
        )

    def _run_one(self, group, run, train, test, resume, *, cluster=None, position=None, stop=None):
        """One cell (``cluster``: its evaluation on those Dask workers), locked while it runs."""
        folder = self.folder.run_folder(group, run)
        with RunLock(folder.root):
            if folder.summary_json.exists():
                return
            if not resume and folder.checkpoint_json.exists():
                raise RunDirError(f"{folder.root}: holds an interrupted run; pass --resume to continue it")
            self._evolve_one(group, run, folder, train, test, resume, cluster, position, stop)

    def _evolve_one(self, group, run, folder, train, test, resume, cluster, position, stop):
        gp = self.config.gp
        seed = self.run_seed(group, run)
        fold = None if group == FINAL else int(group)
        record = {
            "config": self.config.as_dict(),
            "fold": fold,
            "run": run,
            "seed": {"entropy": seed.entropy, "spawn_key": list(seed.spawn_key)},
            "made_with": self.stamp,
            "versions": versions(),
        }
        write_atomic(folder.config_json, json.dumps(record, indent=1) + "\n")
        evaluator = self._evaluator(train, self.jobs, cluster)
        bar = tqdm(
            position=position,
            total=gp.generations + 1,
            desc=f"{self.folder.group_dir(group).name} run {run}",
            disable=self.quiet,
            unit="gen",
            leave=True,
            dynamic_ncols=True,
        )

        def progress(state, row):
            bar.n = state.generation + 1
            bar.set_postfix(best=f"{state.best.fitness:.3f}", refresh=False)
            bar.refresh()
            if stop is not None and stop.is_set():
                raise CellStopped(f"{folder.root}: stopped after generation {state.generation} (checkpointed)")

        started = time.perf_counter()
        try:
            state = evolve(
                gp,
                seed,
                evaluator,
                checkpoint=folder.checkpoint_json,
                resume=resume,
                on_generation=progress,
                made_with=self.stamp,
            )
        finally:
            evaluator.close()
            bar.close()
        write_generations(folder.generations_csv, state.stats)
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
            "made_with": self.stamp,
        }
        params = self.config.ads
        if best.threshold is not None:
            params = dataclasses.replace(params, proto_threshold=best.threshold)
        write_all_forms(
            folder.best,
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
            self._write_front(folder.root, state.front, test, summary)
        write_atomic(folder.summary_json, json.dumps(summary, indent=1) + "\n")

    def _write_front(self, folder: Path, front: list, test, summary: dict) -> None:
        """A run's Pareto front (:func:`~brainprog.protocol.fronts.write_front`), each member tested on ``test``."""
        tested = (
            [None] * len(front)
            if test is None
            else self._evaluator(test, 1).metrics([m.program for m in front], [m.threshold for m in front])
        )
        members = [
            FrontMember(
                program=member.program,
                params=self.config.ads
                if member.threshold is None
                else dataclasses.replace(self.config.ads, proto_threshold=member.threshold),
                train_f=float(member.metrics[:, 0].mean()),
                test_f=None if metrics is None else float(metrics[:, 0].mean()),
                predicted_ms=member.ms,
            )
            for member, metrics in zip(front, tested)
        ]
        meta = {"experiment": self.config.name, "fold": summary["fold"], "run": summary["run"]}
        write_front(folder, members, meta=meta | {"resolution": summary["resolution"]})

    def _committees(self) -> dict:
        """Each group's committee of its own runs, chosen on its training images (:func:`select_committee`),
        scored on its test images, written to OUT/{group}/committee/; the summaries by group."""
        dataset = open_dataset(self.config)
        stacks = self._committee_stacks(dataset)
        costs = self._cost_model(dataset) if self.config.gp.multi_objective else None
        summaries = {}
        for group, (train, test) in stacks.items():
            ranked = self.folder.ranked_runs(group)
            candidates = [load_single_program(r.program, use="as a committee member") for r in ranked]
            images, masks = train.arrays()
            additions = self.config.protocol.committee
            selection = select_committee(candidates, images, masks, size=additions, thresholds=THRESHOLDS)
            fold = None if group == FINAL else int(group)
            summary = {
                "fold": fold,
                "members": [r.run for r, n in zip(ranked, selection.counts) if n],
                "weights": [n for n in selection.counts if n],
                "train_f": selection.train_f,
                "single_run": ranked[0].run,
                "single_train_f": selection.single_f,
                "test_f": None if test is None else committee_f(selection.committee, *test.arrays()),
                "single_test_f": ranked[0].summary.get("test_f"),
                "proto_threshold": selection.committee.proto_threshold,
                "handed_on": group == FINAL and selection.beats_single,
                "made_with": self.stamp,
            }
            if costs is not None:  # the committee joins the Pareto front (ResultsFolder.front_table)
                summary["predicted_ms"] = costs.predict_committee(selection.committee)
                summary["nodes"] = sum(size(member.program) for member in selection.committee.members)
            meta = {"experiment": self.config.name, "fold": fold, "train_f": summary["train_f"]}
            meta |= {"test_f": summary["test_f"], "resolution": list(self.config.data.resolution)}
            committee = dataclasses.replace(selection.committee, meta=meta)
            target = self.folder.committee_folder(group)
            target.root.mkdir(parents=True, exist_ok=True)
            for fmt in RUN_FORMATS:
                export_committee(committee, fmt, target.best.with_suffix(SUFFIXES[fmt]))
            write_atomic(target.summary_json, json.dumps(summary, indent=1) + "\n")
            summaries[group] = summary
        return summaries

    def _committee_stacks(self, dataset: ImageSet) -> dict:
        """The (training, test) stacks of every test fold and, with two final runs or more, the final runs'
        (training, None), made if missing."""
        data = self.config.data
        folds = folds_for(
            dataset, k=data.folds, seed=data.fold_seed, path=self.folder.folds_csv, split=data.resolved_folds_file()
        )
        stacks = {group: self._stacks(dataset, folds, group) for group in sorted({r.group for r in self.folder.runs()})}
        if len(self.folder.runs(final=True)) >= 2:  # a committee of one final run is that run
            stacks[FINAL] = (self._stack(self.folder.stack(FINAL), dataset, dataset.stems, augment=FINAL), None)
        return stacks

    def _tables(self, committees: dict) -> pd.DataFrame:
        columns = ("fold", "run", "train_f", "test_f", "nodes", "evolution_seconds")
        runs = self.folder.runs()
        rows = [{k: r.summary.get(k) for k in columns + METRIC_COLUMNS} for r in runs]
        table = pd.DataFrame(rows).sort_values(["fold", "run"])
        baselines = self._baseline_table()
        table["baselines"] = table["fold"].map(baselines.set_index("fold").apply(scored_baselines, axis=1))
        for key in COMMITTEE_COLUMNS if committees else ():
            table[f"committee_{key}"] = table["fold"].map({c["fold"]: c[key] for c in committees.values()})
        write_atomic(self.folder.results_csv, table.to_csv(index=False))
        final = [r.summary for r in self.folder.runs(final=True)]
        text = results_markdown(table, baselines) + metrics_markdown(table, baselines) + baselines_markdown(baselines)
        if committees:
            text += committees_markdown(committees, baselines)
        if final:
            text += (
                "\nFinal runs, trained on every item (no test set):\n\n| run | train F | nodes |\n|---|---|---|\n"
                + "".join(f"| {s['run']} | {s['train_f']:.3f} | {s['nodes']} |\n" for s in final)
            )
        write_atomic(self.folder.results_md, text)
        programs = [load_program_file(r.program).program for r in runs]
        write_atomic(self.folder.usage_csv, usage_table(programs).to_csv(index=False))
        if self.config.gp.multi_objective:
            write_atomic(self.folder.front_csv, self.folder.front_table().to_csv(index=False))
        return table

    def _baseline_table(self) -> pd.DataFrame:
        folds = sorted({r.group for r in self.folder.runs()})
        rows = [read_json(self.folder.baselines_json(f), what="baselines record") for f in folds]
        for row in rows:
            row.pop("made_with", None)
        table = pd.DataFrame(rows)
        write_atomic(self.folder.baselines_csv, table.to_csv(index=False))
        return table


COMMITTEE_COLUMNS = ("train_f", "test_f")
"""results.csv's ``committee_train_f`` and ``committee_test_f``: each row's fold's committee (protocol.committee)."""

AUGMENT_SPAWN = 1 << 20
"""First spawn key of the seeds that alter a group's training images (runs' seeds start with their fold, below it)."""


class CellStopped(Exception):
    """A cell running beside others stops at a generation's end because another failed or the job ends."""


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


def scored_baselines(record: pd.Series) -> str:
    """The baselines a fold's record scored, named as in its columns: ``"itti ellipse pixel_classifier"``."""
    return " ".join(
        key.removesuffix("_test_f") for key, value in record.items() if key.endswith("_test_f") and pd.notna(value)
    )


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
