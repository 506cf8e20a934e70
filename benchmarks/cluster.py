"""The Dask backend against the local pool, and a projection of horse_5fold on a larger cluster.

    python benchmarks/cluster.py [--generations 3] [--repeats 2]

A real cluster on 127.0.0.1: ``dask scheduler`` and ``dask worker --nthreads 1 --no-nanny`` processes.

1. The same job, one cell of horse_5fold (fold 0 run 0: 196 training horses at 160x120, population 30,
   its GP settings, ``--generations`` generations after generation 0), on the local pool with 1 and
   2 processes and on 1 and 2 Dask workers, the four side by side in each of ``--repeats`` rounds
   (the fastest round of each is kept): seconds per generation, Dask over local as a ratio, and
   whether every best program and statistic is the same.
2. The cost of one generation on 2 Dask workers as the images (49, 98, 196) and the population
   (15, 30, 60) grow, with the image evaluations it did.
   1b. The overhead alone: the same cell on 4 images, local and on 1 and 2 workers, 5 rounds.
3. The scheduler's cost per task: 400 no-op tasks on the 2 workers.
4. The projected wall time of horse_5fold (30 cells x 31 generations) on 10 and 100 workers from the
   measured cost per image evaluation ``c``, overhead per generation ``o``, client time per generation
   ``b`` and scheduler time per task ``s`` (the formula is printed with the numbers).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import machine  # noqa: E402
from distributed import Client  # noqa: E402

from brainprog.datasets.folds import assign_folds, train_test  # noqa: E402
from brainprog.datasets.images import ImageSet  # noqa: E402
from brainprog.evolution.cluster import WorkerSlice  # noqa: E402
from brainprog.evolution.engine import evolve  # noqa: E402
from brainprog.evolution.evaluator import Evaluator  # noqa: E402
from brainprog.evolution.stacks import ImageStack  # noqa: E402
from brainprog.paths import experiments_dir  # noqa: E402
from brainprog.protocol.config import load_config  # noqa: E402

DASK = Path(sys.executable).with_name("dask")
CELLS, GENERATIONS = 30, 31
"""horse_5fold: 5 folds x 6 runs, generation 0 and 30 more."""


class Cluster:
    """A scheduler on 127.0.0.1 and worker processes added one at a time."""

    def __init__(self, folder: Path):
        folder.mkdir()
        self.file = folder / "scheduler.json"
        self.processes = [self._start("scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", self.file)]
        while not self.file.exists():
            time.sleep(0.05)
        self.client = Client(scheduler_file=str(self.file), set_as_default=False)

    def _start(self, *args):
        return subprocess.Popen([str(DASK), *map(str, args)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def add_worker(self):
        count = len(self.processes)
        self.processes.append(
            self._start(
                "worker",
                "--scheduler-file",
                self.file,
                "--nthreads",
                "1",
                "--no-nanny",
                "--host",
                "127.0.0.1",
            )  # fmt: skip
        )
        self.client.wait_for_workers(count, timeout=60)

    def stop(self):
        self.client.close()
        for process in reversed(self.processes):
            process.kill()
            process.wait(10)


def horse_stack(folder: Path):
    """The horse_5fold config and its fold-0 training stack."""
    config = load_config(experiments_dir() / "horse_5fold.toml")
    dataset = ImageSet.open(config.data.resolved_path())
    folds = assign_folds(dataset.stems, k=config.data.folds, seed=config.data.fold_seed)
    images, masks = dataset.subset(train_test(folds, 0)[0]).load_all(resolution=tuple(config.data.resolution))
    return config, images, masks


_NUMBERS = iter(range(10**9))


@dataclasses.dataclass
class Cell:
    per_generation: float
    """Seconds per generation (generations 1..)."""
    first: float
    """Seconds of generation 0."""
    evaluations: float
    """Image evaluations per generation (generations 1..)."""
    first_evaluations: int
    evaluating: float
    """Seconds per generation spent in the Evaluator (generations 1..)."""
    outcome: tuple


def one_cell(config, images, masks, folder, *, generations, population=None, jobs=1, client=None):
    """Seconds per generation (generations 1.., and generation 0), image evaluations per generation, outcome."""
    gp = dataclasses.replace(config.gp, generations=generations, population=population or config.gp.population)
    stack = ImageStack.write(folder, f"s{next(_NUMBERS)}", list(images), list(masks))  # a fresh stack: cold caches
    evaluator = Evaluator(stack, config.ads, jobs=jobs, cluster=None if client is None else WorkerSlice(client))
    scoring, counts, spent = evaluator.metrics, [], [0.0]

    def timed(*args, **kwargs):
        started = time.perf_counter()
        try:
            return scoring(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - started

    evaluator.metrics = timed
    state = evolve(gp, np.random.SeedSequence(config.seed, spawn_key=(0, 0)), evaluator,
                   on_generation=lambda state, row: counts.append((evaluator.image_evaluations, spent[0])))  # fmt: skip
    evaluator.close()
    seconds = [row["seconds"] for row in state.stats]
    evaluations, evaluating = (np.diff([0, *column]) for column in zip(*counts))
    outcome = (state.best.program.key(), [{k: v for k, v in r.items() if k != "seconds"} for r in state.stats])
    return Cell(float(np.mean(seconds[1:])), seconds[0], float(np.mean(evaluations[1:])), int(evaluations[0]),
                float(np.mean(evaluating[1:])), outcome)  # fmt: skip


def task_cost(client, count=400) -> float:
    """Seconds per no-op task, submitted and gathered in one batch."""
    client.gather(client.map(abs, range(-10, 0), pure=False))
    started = time.perf_counter()
    client.gather(client.map(abs, range(-count, 0), pure=False))
    return (time.perf_counter() - started) / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    print(f"# {machine()}")
    config, images, masks = horse_stack(Path("."))
    n_images = len(images)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cluster, single = Cluster(tmp / "two"), Cluster(tmp / "one")
        cluster.add_worker()
        cluster.add_worker()
        single.add_worker()
        try:
            print(f"\n## 1. one cell of horse_5fold, {n_images} images, population {config.gp.population}, "
                  f"{args.generations} generations after generation 0")  # fmt: skip
            rows = {}
            clients = {0: None, 1: single.client, 2: cluster.client}
            for round_ in range(args.repeats):  # the four side by side, each round; the fastest round is kept
                for label, jobs, workers in (("local, 1 process", 1, 0), ("local, 2 processes", 2, 0),
                                             ("dask, 1 worker", 1, 1), ("dask, 2 workers", 1, 2)):  # fmt: skip
                    cell = one_cell(config, images, masks, tmp, generations=args.generations, jobs=jobs,
                                    client=clients[workers])  # fmt: skip
                    print(f"round {round_}  {label:20s}  {cell.per_generation:6.3f} s/generation (generation 0: "
                          f"{cell.first:6.3f} s), {cell.evaluating:6.3f} s evaluating, "
                          f"{cell.evaluations:5.0f} image evaluations")  # fmt: skip
                    if label not in rows or cell.per_generation < rows[label].per_generation:
                        rows[label] = cell
            same = len({repr(r.outcome) for r in rows.values()}) == 1
            print(f"same best program and statistics on all four: {same}")
            local1, local2 = rows["local, 1 process"].per_generation, rows["local, 2 processes"].per_generation
            dask1, dask2 = rows["dask, 1 worker"].per_generation, rows["dask, 2 workers"].per_generation
            print(f"dask 1 worker / local 1 process = {dask1 / local1:.3f}; "
                  f"dask 2 workers / local 2 processes = {dask2 / local2:.3f}; "
                  f"dask 2 workers / dask 1 worker = {dask2 / dask1:.3f}")  # fmt: skip

            print("\n## 1b. the overhead alone: the same cell on 4 images (almost no computing), 5 rounds side by side")
            tiny = {}
            for _ in range(5):
                for label, workers in (("local, 1 process", 0), ("dask, 1 worker", 1), ("dask, 2 workers", 2)):
                    cell = one_cell(config, images[:4], masks[:4], tmp, generations=args.generations,
                                    client=clients[workers])  # fmt: skip
                    tiny[label] = min(tiny.get(label, np.inf), cell.per_generation)
            for label, seconds in tiny.items():
                print(f"{label:20s}  {1e3 * seconds:7.1f} ms/generation (fastest of 5)")
            print(f"dask 1 worker - local = {1e3 * (tiny['dask, 1 worker'] - tiny['local, 1 process']):.1f} ms, "
                  f"dask 2 workers - local = {1e3 * (tiny['dask, 2 workers'] - tiny['local, 1 process']):.1f} ms "
                  f"per generation")  # fmt: skip

            print("\n## 2. one generation on 2 dask workers as images and population grow (generations 1..)")
            grid = [(n, config.gp.population) for n in (4, 49, 98, n_images)] + [(n_images, p) for p in (15, 60)]
            growth = []
            for n, population in grid:
                cell = one_cell(config, images[:n], masks[:n], tmp, generations=args.generations,
                                population=population, client=cluster.client)  # fmt: skip
                per_gen, evals = cell.per_generation, cell.evaluations
                growth.append((evals, per_gen))
                print(f"images {n:3d}  population {population:2d}  {per_gen:6.3f} s/generation  "
                      f"{evals:5.0f} image evaluations/generation  {1e3 * per_gen / evals:6.3f} ms each")  # fmt: skip
            slope, intercept = np.polyfit(*zip(*growth), 1)
            print(f"least squares: s/generation = {intercept:.4f} + {1e3 * slope:.4f} ms x image evaluations")

            print("\n## 3. scheduler cost per task")
            s = task_cost(cluster.client)
            print(f"s = {1e3 * s:.3f} ms per no-op task (400 tasks, 2 workers)")
        finally:
            cluster.stop()
            single.stop()

    local = rows["local, 1 process"]
    evals1, evals0 = local.evaluations, local.first_evaluations
    c = local.evaluating / evals1
    b = local.per_generation - local.evaluating
    o = max(0.0, tiny["dask, 2 workers"] - tiny["local, 1 process"])  # item 1b
    per_generation = (evals0 + (GENERATIONS - 1) * evals1) / GENERATIONS
    print("\n## 4. projection of horse_5fold (30 cells x 31 generations)")
    print(f"c = {1e3 * c:.3f} ms per image evaluation (local, 1 process); e = {per_generation:.0f} image evaluations "
          f"per generation (generation 0: {evals0}, then {evals1:.0f})")  # fmt: skip
    print(f"b = {1e3 * b:.1f} ms client time per generation (breeding, selection, checkpoint); "
          f"o = {1e3 * o:.1f} ms Dask overhead per generation (item 1b, 2 workers); "
          f"s = {1e3 * s:.3f} ms per task")  # fmt: skip
    print("W workers: k = min(W, CELLS) cells side by side, each on S = max(1, W // k) shards, ceil(CELLS / k) waves")
    print("T(W) = max( ceil(CELLS/k) * G * (b + o + e*c/S) ,  CELLS*G*b ,  CELLS*G*S*s )")
    for workers in (1, 2, 10, 100):
        side_by_side = min(workers, CELLS)
        shards = max(1, workers // side_by_side)
        waves = int(np.ceil(CELLS / side_by_side)) * GENERATIONS * (b + o + per_generation * c / shards)
        client_bound = CELLS * GENERATIONS * b
        scheduler_bound = CELLS * GENERATIONS * shards * s
        total = max(waves, client_bound, scheduler_bound)
        print(f"W = {workers:3d}: k = {side_by_side:2d}, S = {shards}: {total:7.1f} s = {total / 60:5.1f} min  "
              f"(waves {waves:.1f}, client {client_bound:.1f}, scheduler {scheduler_bound:.1f})")  # fmt: skip


if __name__ == "__main__":
    main()
