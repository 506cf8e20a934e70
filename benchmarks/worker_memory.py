"""What two Dask workers hold once a run is over, this checkout against an earlier commit, side by side.

    python benchmarks/worker_memory.py
    python benchmarks/worker_memory.py --reference 2e754c1 --generations 3 --images 196

For each tree in turn (a subprocess run from the scratch folder with that tree on PYTHONPATH): a
``dask scheduler`` and two ``dask worker --nthreads 1 --no-nanny`` processes on 127.0.0.1, then one
cell of horse_5fold (fold 0 run 0, its first ``--images`` training horses at 160x120, population 30,
``--generations`` generations after generation 0) on both workers; once the run's evaluator is closed,
each worker's resident memory (RSS). Both trees must evolve the same best program.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from _common import extract, machine, run_from_tree

from brainprog.paths import checkout_root, shared_data_dir

DEFAULT_REFERENCE = "2e754c1"

CHILD = r"""
import dataclasses, json, os, subprocess, sys, time
from pathlib import Path

import numpy as np
import psutil
from distributed import Client

from brainprog.datasets.folds import assign_folds, train_test
from brainprog.datasets.images import ImageSet
from brainprog.evolution.cluster import WorkerSlice
from brainprog.evolution.engine import evolve
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.stacks import ImageStack
from brainprog.paths import experiments_dir
from brainprog.protocol.config import load_config

generations, count, horses = int(sys.argv[1]), int(sys.argv[2]), Path(sys.argv[3])
folder = Path.cwd()
dask = Path(sys.executable).with_name("dask")
scheduler_file = folder / "scheduler.json"
quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
start = lambda *args: subprocess.Popen([str(dask), *map(str, args)], **quiet)
processes = [start("scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", scheduler_file)]
while not scheduler_file.exists():
    time.sleep(0.05)
for _ in range(2):
    processes.append(start("worker", "--scheduler-file", scheduler_file, "--nthreads", "1", "--no-nanny",
                           "--host", "127.0.0.1"))
client = Client(scheduler_file=str(scheduler_file), set_as_default=False)
try:
    client.wait_for_workers(2, timeout=120)
    config = load_config(experiments_dir() / "horse_5fold.toml")
    dataset = ImageSet.open(horses)
    folds = assign_folds(dataset.stems, k=config.data.folds, seed=config.data.fold_seed)
    images, masks = dataset.subset(train_test(folds, 0)[0]).load_all(resolution=tuple(config.data.resolution))
    stack = ImageStack.write(folder, "train", list(images[:count]), list(masks[:count]))
    gp = dataclasses.replace(config.gp, generations=generations)
    evaluator = Evaluator(stack, config.ads, cluster=WorkerSlice(client))
    started = time.perf_counter()
    state = evolve(gp, np.random.SeedSequence(config.seed, spawn_key=(0, 0)), evaluator)
    seconds = time.perf_counter() - started
    evaluator.close()
    time.sleep(1.0)
    rss = client.run(lambda: psutil.Process().memory_info().rss)
    print(json.dumps({"rss": sorted(rss.values()), "seconds": seconds, "best": state.best.program.key()}))
finally:
    client.close()
    for process in reversed(processes):
        process.kill()
        process.wait(10)
"""


def measure(source: Path, scratch: Path, generations: int, images: int) -> dict:
    """The workers' RSS after the run, the run's seconds and best program, from the tree at ``source``."""
    scratch.mkdir()
    horses = shared_data_dir() / "images" / "weizmann_horse"
    return run_from_tree(source, CHILD, [str(generations), str(images), str(horses)], cwd=scratch, OMP_NUM_THREADS="1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", default=DEFAULT_REFERENCE, help="commit to compare with")
    parser.add_argument("--generations", type=int, default=3)
    parser.add_argument("--images", type=int, default=196)
    args = parser.parse_args()
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="brainprog-workers-") as scratch:
        scratch = Path(scratch)
        sources = {args.reference: extract(args.reference, scratch), "current": checkout_root()}
        found = {
            name: measure(source, scratch / f"run-{name}", args.generations, args.images)
            for name, source in sources.items()
        }
    for name, result in found.items():
        held = ", ".join(f"{rss / 2**20:.0f}" for rss in result["rss"])
        print(f"{name}: after the run the two workers hold {held} MiB (the run: {result['seconds']:.1f} s)")
    same = len({result["best"] for result in found.values()}) == 1
    print(f"the same best program from both: {'yes' if same else 'NO'}")
    print(f"load average at end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
