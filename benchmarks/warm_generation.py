"""Warm generations of one horse_5fold run, this checkout against an earlier commit, side by side.

    python benchmarks/warm_generation.py                        # against e6a2e4c, 15 generations, 3 repeats
    python benchmarks/warm_generation.py --reference e6a2e4c --generations 30 --repeats 5
    python benchmarks/warm_generation.py --current fa23526     # a commit instead of this working tree

Each side runs, in a fresh process started with its tree on PYTHONPATH (the reference is extracted with
``git archive``), the evolution of fold 0, run 0 of ``experiments/horse_5fold.toml`` (population 30, the 196
training horses at 160x120, the run's own seed) for ``--generations`` generations with one process
(``--jobs 1``), an Evaluator made as the experiment makes it and OpenCV on one thread, as in a run. Generation
0 is cold (no terminal or map is cached yet); every later one is warm: its programs' parents filled the caches.
The two sides alternate, repeat after repeat, so that both see the same load.

Per generation the driver takes the CPU seconds of the process (``time.process_time``) and the wall seconds
between two calls of the engine's ``on_generation``. Both sides must give identical results: the metrics of
every program on every image that the evaluator returns (F, peak inside, centroid inside, bit for bit, in the
order asked), every generation's statistics row (but its seconds) and the best program. The last line is
``warm_generation_speedup=<reference / this checkout>``, of the CPU seconds of the warm generations, best of
the repeats of each side.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from _common import extract, machine, run_from_tree
from protocol_speed import protocol_config

from brainprog.paths import checkout_root

DEFAULT_REFERENCE = "e6a2e4c"
"""main before the third round of speed work."""

DRIVER = r"""
import dataclasses, hashlib, json, sys, time
from pathlib import Path
import numpy as np
import brainprog
from brainprog.datasets.folds import split_folds, train_test
from brainprog.evolution.engine import evolve
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.stacks import ImageStack
from brainprog.protocol.config import load_config
from brainprog.protocol.experiment import open_dataset

config_path, scratch, generations, fold, run = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3]), 0, 0
config = load_config(Path(config_path))
dataset = open_dataset(config)
folds = split_folds(dataset, config.data.resolved_folds_file(), k=config.data.folds)
train, _ = train_test(folds, fold)
images, masks = dataset.subset(train).load_all(resolution=tuple(config.data.resolution))
stack = ImageStack.write(scratch, "train", images, masks)
evaluator = Evaluator(
    stack,
    config.ads,
    cache_bytes=config.cache_mb * 2**20,
    map_cache_bytes=config.map_cache_mb * 2**20,
    peak_weight=config.fitness.peak_weight,
    centroid_weight=config.fitness.centroid_weight,
)
digest = hashlib.sha256()
metrics = evaluator.metrics

def hashed_metrics(*args, **kwargs):
    found = metrics(*args, **kwargs)
    for one in found:
        digest.update(np.ascontiguousarray(one).tobytes())
    return found

evaluator.metrics = hashed_metrics
cpu, wall, clock = [], [], [time.process_time(), time.perf_counter()]

def on_generation(state, row):
    now = (time.process_time(), time.perf_counter())
    cpu.append(now[0] - clock[0])
    wall.append(now[1] - clock[1])
    digest.update(json.dumps({k: v for k, v in row.items() if "second" not in k}, sort_keys=True).encode())
    clock[:] = time.process_time(), time.perf_counter()

seed = np.random.SeedSequence(config.seed, spawn_key=(fold, run))
state = evolve(dataclasses.replace(config.gp, generations=generations), seed, evaluator, on_generation=on_generation)
print(json.dumps({
    "source": str(Path(brainprog.__file__).parent),
    "images": len(images),
    "cpu": cpu,
    "wall": wall,
    "digest": digest.hexdigest(),
    "best": state.best.program.key(),
    "best_f": float(state.best.fitness),
}))
"""


def run_side(source: Path, config: Path, scratch: Path, generations: int) -> dict:
    """One run of the driver from ``source``: per-generation CPU and wall seconds, the results' digest and the
    best program."""
    scratch.mkdir(parents=True)
    found = run_from_tree(source, DRIVER, [str(config), str(scratch), str(generations)], cwd=scratch)
    if Path(found["source"]).resolve() != (source / "brainprog").resolve():
        sys.exit(f"{source}: the driver imported brainprog from {found['source']}")
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", default=DEFAULT_REFERENCE, help="commit to compare with")
    parser.add_argument("--current", help="a commit to measure instead of this working tree")
    parser.add_argument("--generations", type=int, default=15, help="generations after the cold generation 0")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.1f}")
    experiment = checkout_root() / "experiments" / "horse_5fold.toml"
    with tempfile.TemporaryDirectory(prefix="brainprog-warm-generation-") as scratch:
        scratch = Path(scratch)
        current = checkout_root() if args.current is None else extract(args.current, scratch)
        sources = {args.reference: extract(args.reference, scratch), "current": current}
        config = protocol_config(experiment, full=False, out=scratch, name="warm.toml")
        print(f"fold 0, run 0 of {experiment.name}, generations 0-{args.generations}, --jobs 1")
        print("\n| repeat | code | cold generation CPU s | warm generations CPU s (mean) | warm wall s (mean) |")
        print("|---|---|---|---|---|")
        results: dict[str, list[dict]] = {name: [] for name in sources}
        for repeat in range(args.repeats):
            for name, source in sources.items():
                found = run_side(source, config, scratch / f"{name}-{repeat}", args.generations)
                results[name].append(found)
                warm_cpu, warm_wall = sum(found["cpu"][1:]), sum(found["wall"][1:])
                print(
                    f"| {repeat} | {name} | {found['cpu'][0]:.2f} | {warm_cpu:.2f} ({warm_cpu / args.generations:.3f}) "
                    f"| {warm_wall:.2f} ({warm_wall / args.generations:.3f}) |",
                    flush=True,
                )
    runs = [found for side in results.values() for found in side]
    same = all((found["digest"], found["best"]) == (runs[0]["digest"], runs[0]["best"]) for found in runs)
    print(f"\nimages: {runs[0]['images']}; best training F {runs[0]['best_f']:.6f}")
    print(f"identical metrics of every program on every image, statistics and best program: {'yes' if same else 'NO'}")
    best = {name: min(sum(found["cpu"][1:]) for found in side) for name, side in results.items()}
    wall = {name: min(sum(found["wall"][1:]) for found in side) for name, side in results.items()}
    print(f"warm generations, wall seconds, best of each: {wall[args.reference] / wall['current']:.2f}x")
    print(f"load average at end {os.getloadavg()[0]:.1f}")
    print(f"warm_generation_speedup={best[args.reference] / best['current']:.2f}")


if __name__ == "__main__":
    main()
