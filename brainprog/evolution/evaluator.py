"""The :class:`Evaluator` is the single mapping hook of evolution: it scores a batch
of programs on an image stack, serially or with worker processes (``jobs``), with
or on workers of a Dask cluster (``cluster``, :mod:`brainprog.evolution.cluster`),
with the same result whatever the number of workers. Images live in one ``.npy`` file
that every local process memory-maps (a cluster worker holds its shard in memory for
the run), so they are never pickled per task. Each process always gets the same shard
of the images, so its per-image caches stay warm:

* the colour terminals and their derivatives of each image (:class:`ImageTerminals`),
* the conspicuity maps of visual-map trees and their EFI derivatives, by tree key,
  for a whole run (offspring share most trees with their parents),

both under byte budgets, with hits and misses counted. Programs already scored, or
differing from one already scored only in trees their EFI does not read, are not run.
"""

from __future__ import annotations

import numpy as np

from brainprog.ads.saliency import StreamParams
from brainprog.evolution.fitness import METRICS, score_shard
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.workers import drop_pool, shared_pool
from brainprog.programs.json_form import program_to_dict
from brainprog.programs.run import effective_key
from brainprog.programs.trees import Program

__all__ = ["Evaluator"]


class Evaluator:
    """Scores programs on an image stack: per-image metrics and fitness, memoised by program.

    ``jobs`` processes (the caller and ``jobs - 1`` workers) each score every program on
    one contiguous shard of the images; with ``cluster`` (a
    :class:`~brainprog.evolution.cluster.WorkerSlice`) the shards go to those Dask workers instead
    (``jobs`` is then their number when the first batch is scored).
    ``cache_bytes`` and ``map_cache_bytes`` are the budgets of all processes together for
    the terminal and conspicuity-map caches.
    The per-image fitness is ``(1 - peak_weight - centroid_weight) * F + peak_weight * [peak inside]
    + centroid_weight * [proto-object's centroid inside]``.
    ``cost_model`` (a :class:`~brainprog.evolution.costs.CostModel`) predicts each program's
    milliseconds per frame, for the ``ms`` objective.
    """

    def __init__(
        self,
        stack: ImageStack,
        params: StreamParams,
        *,
        jobs: int = 1,
        cache_bytes: int = 1024 * 2**20,
        map_cache_bytes: int = 256 * 2**20,
        peak_weight: float = 0.0,
        centroid_weight: float = 0.0,
        cluster=None,
        cost_model=None,
    ):
        self.stack = stack
        self.cluster = cluster
        self._cluster_shards = None
        self.params = params
        self.jobs = max(1, min(int(jobs), len(stack)))
        self.cache_bytes = cache_bytes
        self.map_cache_bytes = map_cache_bytes
        self.peak_weight = float(peak_weight)
        self.centroid_weight = float(centroid_weight)
        self.cost_model = cost_model
        self._memo: dict[str, np.ndarray] = {}
        self._effective: dict[str, np.ndarray] = {}
        self.image_evaluations = 0
        self.counts = dict.fromkeys(
            (
                "programs",
                "memo_hits",
                "effective_hits",
                "terminal_hits",
                "terminal_misses",
                "image_hits",
                "image_misses",
                "map_hits",
                "map_misses",
            ),
            0,
        )

    def cache_stats(self) -> dict:
        """Counters of every cache, with hit rates (for a run's summary)."""
        c = self.counts

        def rate(hits, misses):
            return round(hits / (hits + misses), 4) if hits + misses else None

        return {
            "programs": c["programs"],
            "program_memo_hits": c["memo_hits"],
            "same_used_trees_hits": c["effective_hits"],
            "image_evaluations": self.image_evaluations,
            "terminals": {
                "hits": c["terminal_hits"],
                "misses": c["terminal_misses"],
                "hit_rate": rate(c["terminal_hits"], c["terminal_misses"]),
            },
            "images_kept": {
                "hits": c["image_hits"],
                "misses": c["image_misses"],
                "hit_rate": rate(c["image_hits"], c["image_misses"]),
            },
            "conspicuity_maps": {
                "hits": c["map_hits"],
                "misses": c["map_misses"],
                "hit_rate": rate(c["map_hits"], c["map_misses"]),
            },
        }

    def remember(self, program: Program, metrics: np.ndarray, threshold: float | None = None, images=None) -> None:
        """Record known per-image metrics (from a checkpoint; on ``images`` if given) so they are not recomputed."""
        known = self._entry(program, threshold)
        known[self._rows(images)] = metrics

    def scores(self, programs: list[Program], thresholds: list | None = None, images=None) -> list[np.ndarray]:
        """Per-image fitness vectors of ``programs`` (see the class); F alone when both weights are 0."""
        return [self.fitness(m) for m in self.metrics(programs, thresholds, images)]

    def fitness(self, metrics: np.ndarray) -> np.ndarray:
        """The per-image fitness of one program's metrics (images x 3)."""
        peak, centroid = self.peak_weight, self.centroid_weight
        if peak == 0 and centroid == 0:
            return metrics[:, 0]
        return (1.0 - peak - centroid) * metrics[:, 0] + peak * metrics[:, 1] + centroid * metrics[:, 2]

    def metrics(self, programs: list[Program], thresholds: list | None = None, images=None) -> list[np.ndarray]:
        """Per-image (F, peak inside, centroid inside) arrays, images x 3; nothing already computed is recomputed.

        ``thresholds``: one proto-object threshold per program (None: the stream's).
        ``images``: indices of the images wanted (default all), in increasing order.
        """
        thresholds = [None] * len(programs) if thresholds is None else list(thresholds)
        rows = self._rows(images)
        entries, todo = [], {}
        for program, threshold in zip(programs, thresholds):
            self.counts["programs"] += 1
            key = _keyed(program.key(), threshold)
            fresh = key not in self._memo
            entry = self._entry(program, threshold)
            entries.append(entry)
            if id(entry) in todo:
                self.counts["memo_hits" if not fresh else "effective_hits"] += 1
            elif np.isnan(entry[rows, 0]).any():
                todo[id(entry)] = (program, threshold, entry)
            else:
                self.counts["effective_hits" if fresh else "memo_hits"] += 1
        if todo:
            batch = list(todo.values())
            missing = np.unique(np.concatenate([rows[np.isnan(entry[rows, 0])] for _, _, entry in batch]))
            results = self._run([p for p, _, _ in batch], [t for _, t, _ in batch], missing)
            for (_, _, entry), result in zip(batch, results):
                entry[missing] = result
            self.image_evaluations += len(batch) * len(missing)
        return [entry[rows] for entry in entries]

    def _rows(self, images) -> np.ndarray:
        return np.arange(len(self.stack)) if images is None else np.asarray(images, dtype=np.intp)

    def _entry(self, program: Program, threshold: float | None) -> np.ndarray:
        """The memo array (images x 3, NaN where not computed) of a program, shared by programs with the same
        used trees."""
        key = _keyed(program.key(), threshold)
        entry = self._memo.get(key)
        if entry is None:
            effective = _keyed(effective_key(program), threshold)
            entry = self._effective.get(effective)
            if entry is None:
                entry = self._effective[effective] = np.full((len(self.stack), len(METRICS)), np.nan)
            self._memo[key] = entry
        return entry

    def close(self) -> None:
        """Free what the evaluator holds on a cluster (its images on the workers, their cache entries)."""
        if self._cluster_shards is not None:
            self._cluster_shards.release(self._budgets())
            self._cluster_shards = None

    def _budgets(self) -> tuple[int, int]:
        """Each process's terminal and map cache budgets: the evaluator's shared by its processes (on a cluster,
        times the runs side by side whose shards share each worker's caches)."""
        runs = 1 if self.cluster is None else self.cluster.runs
        return self.cache_bytes * runs // self.jobs, self.map_cache_bytes * runs // self.jobs

    def _run(self, programs: list[Program], thresholds: list, rows: np.ndarray) -> list[np.ndarray]:
        if self.cluster is not None:
            return self._run_on_cluster(programs, thresholds, rows)
        bounds = np.linspace(0, len(self.stack), self.jobs + 1).astype(int)
        budgets = self._budgets()
        shards = [([int(i) for i in rows if a <= i < b],) for a, b in zip(bounds[:-1], bounds[1:])]
        workers = shared_pool(self.jobs - 1) if self.jobs > 1 else None
        try:
            if workers is not None:
                dicts = [program_to_dict(p) for p in programs]
                workers.send([(dicts, self.stack, self.params, *shard, budgets, thresholds) for shard in shards[1:]])
            outputs = [score_shard(programs, self.stack, self.params, *shards[0], budgets, thresholds)]
            if workers is not None:
                outputs += workers.receive(len(shards) - 1)
        except BaseException:
            if workers is not None:
                drop_pool(self.jobs - 1)
            raise
        return self._merge(outputs)

    def _run_on_cluster(self, programs: list[Program], thresholds: list, rows: np.ndarray) -> list[np.ndarray]:
        from brainprog.evolution.cluster import ClusterShards

        if self._cluster_shards is None:
            self._cluster_shards = ClusterShards(self.cluster, self.stack)
            self.jobs = len(self._cluster_shards)
        budgets = self._budgets()
        dicts = [program_to_dict(p) for p in programs]
        return self._merge(self._cluster_shards.score(dicts, self.params, rows, budgets, thresholds))

    def _merge(self, outputs: list) -> list[np.ndarray]:
        """Per-program metrics over every shard's images (in image order), counting the shards' cache use."""
        for _, counts in outputs:
            for name, value in counts.items():
                self.counts[name] += value
        table = np.concatenate([scores for scores, _ in outputs], axis=1)
        return list(table)


def _keyed(key: str, threshold: float | None) -> str:
    """A memo key: the program's, plus its evolved proto-object threshold if it has one."""
    return key if threshold is None else f"{key} @ {threshold!r}"
