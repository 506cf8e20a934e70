"""Speed of fitness evaluation (issue 6): naive, brainprog's Evaluator, exported standalone modules.

    python benchmarks/evaluation.py [--quick] [--items 1,2,3,4,5] [--seeds 6,7,8]
    python benchmarks/evaluation.py --items 6 [--resolution 320x240]   # uncached image-evaluations per second

1. One generation of population 30 on the horse fold-0 training set at the horse_5fold resolution,
   side by side: (a) naive (every individual from scratch), (b) the Evaluator, warm as in a run
   (and cold), (c) the exported standalone modules of the same 30 programs, one after another.
   Also what a subtree memo inside the generation would save on top (it was not kept).
2. Image-evaluations per second per core at 640x480 (the horse size is item 1's).
3. Cost against the number of images, and 2 workers against 1.
4. Peak resident memory of a 1,000-frame DAVIS job (a subprocess; /proc VmHWM of every process).
5. An estimate of the horse_5fold wall time: one of its 30 runs (fold 0, run 0), 1 and 2 workers.

Populations are real: generation 5 of an engine run (horse_5fold GP settings) on every 8th training
image, one run per seed. Before the timed generation the Evaluator replays every batch that run
asked for (generations 0-4), as in a run. ``--quick`` runs item 1 for one seed on 32 images; its last
line is ``naive_over_engine=<ratio> engine_over_standalone=<ratio>``.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import importlib.util
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from _common import machine  # noqa: E402
from deap import gp  # noqa: E402

from brainprog.ads.saliency import ImageTerminals  # noqa: E402
from brainprog.datasets.folds import assign_folds, train_test  # noqa: E402
from brainprog.datasets.images import ImageSet  # noqa: E402
from brainprog.evolution.engine import evolve  # noqa: E402
from brainprog.evolution.evaluator import Evaluator  # noqa: E402
from brainprog.evolution.fitness import score_image  # noqa: E402
from brainprog.evolution.settings import GPConfig  # noqa: E402
from brainprog.evolution.stacks import ImageStack  # noqa: E402
from brainprog.metrics import f_measure
from brainprog.paths import experiments_dir, shared_data_dir  # noqa: E402
from brainprog.primitives import PRIMITIVES  # noqa: E402
from brainprog.programs.export import export_program  # noqa: E402
from brainprog.programs.run import effective_key  # noqa: E402
from brainprog.programs.trees import evaluate_tree, tree_key  # noqa: E402
from brainprog.protocol.config import load_config  # noqa: E402

GENERATION = 5
"""The timed generation; the Evaluator has scored generations 0 to GENERATION - 1 before."""
EVOLVE_EVERY = 8
"""The populations are evolved on every 8th training image."""
DAVIS_FRAMES = 1000


class RecordingEvaluator(Evaluator):
    """An Evaluator that keeps every batch the engine asks it to score."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.batches = []

    def metrics(self, programs, thresholds=None, images=None):
        self.batches.append(list(programs))
        return super().metrics(programs, thresholds, images)


@dataclasses.dataclass
class Run:
    """The batches an engine run asked for before generation GENERATION, and that generation's population."""

    seed: int
    history: list
    population: list


def horse_train(resolution=None):
    """The horse_5fold config and its fold-0 training images and masks (default: the config's resolution)."""
    config = load_config(experiments_dir() / "horse_5fold.toml")
    dataset = ImageSet.open(config.data.resolved_path())
    folds = assign_folds(dataset.stems, k=config.data.folds, seed=config.data.fold_seed)
    images, masks = dataset.subset(train_test(folds, 0)[0]).load_all(
        resolution=resolution or tuple(config.data.resolution)
    )
    return config, np.stack(images), np.stack(masks)


def realistic_run(config, images, masks, folder: Path, seed: int) -> Run:
    stack = fresh_stack(folder, images[::EVOLVE_EVERY], masks[::EVOLVE_EVERY])
    recorder = RecordingEvaluator(stack, config.ads)
    state = evolve(dataclasses.replace(config.gp, generations=GENERATION), np.random.SeedSequence(seed), recorder)
    return Run(seed, recorder.batches[:-1], [ind.program for ind in state.population])


_NUMBERS = iter(range(10**9))


def fresh_stack(folder: Path, images, masks) -> ImageStack:
    """A new stack file, so no process has cached anything of it."""
    return ImageStack.write(folder, f"s{next(_NUMBERS)}", list(images), list(masks))


def timed(fn) -> float:
    started = time.perf_counter()
    fn()
    return time.perf_counter() - started


def engine_generation(stack, params, run: Run, **options):
    """Seconds of generations 0..G-1 and of generation G for an Evaluator(**options) replaying ``run``;
    the Evaluator; the image-evaluations it actually ran in generation G."""
    evaluator = Evaluator(stack, params, **options)
    before = timed(lambda: [evaluator.scores(batch) for batch in run.history])
    ran = evaluator.image_evaluations
    warm = timed(lambda: evaluator.scores(run.population))
    return before, warm, evaluator, evaluator.image_evaluations - ran


def naive(population, images, masks, params) -> float:
    return timed(lambda: [score_image(p, images[i], masks[i], params) for p in population for i in range(len(masks))])


def load_modules(population, params, folder: Path) -> list:
    """Every program exported as a standalone Python module (brainprog.programs.export) and imported."""
    modules = []
    for program in population:
        number = next(_NUMBERS)
        path = export_program(program, params, "python", folder / f"program{number}.py")
        spec = importlib.util.spec_from_file_location(f"exported_program{number}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        modules.append(module)
    return modules


def standalone(modules, images, masks) -> float:
    return timed(lambda: [f_measure(m.proto_object(images[i]), masks[i]) for m in modules for i in range(len(masks))])


def item1(config, images, masks, runs: list, folder: Path, blocks: int) -> dict:
    """Naive, warm and cold Evaluator, standalone: per seed, interleaved over blocks of images."""
    params = config.ads
    size = f"{images.shape[2]}x{images.shape[1]}"
    print(
        f"### Item 1: one generation (generation {GENERATION}), population 30, {len(masks)} images at {size}, "
        f"1 core, {blocks} interleaved block(s) per seed, best of 2 per block\n"
    )
    print(
        "| seed | programs run | (a) naive s | (b) Evaluator warm s | (b') Evaluator cold s | "
        "(c) standalone s | (a)/(b) | (b)/(c) | (b')/(c) |\n|---|---|---|---|---|---|---|---|---|"
    )
    totals = Counter()
    for run in runs:
        modules = load_modules(run.population, params, folder)
        times = Counter()
        for block in np.array_split(np.arange(len(masks)), blocks):
            imgs, msks = images[block], masks[block]
            best = dict.fromkeys(("naive", "warm", "standalone", "cold"), np.inf)
            for _ in range(2):  # best of 2: the first calls of a process pay for growing its heap
                best["naive"] = min(best["naive"], naive(run.population, imgs, msks, params))
                _, warm, _, ran = engine_generation(fresh_stack(folder, imgs, msks), params, run)
                best["warm"] = min(best["warm"], warm)
                best["standalone"] = min(best["standalone"], standalone(modules, imgs, msks))
                cold = Evaluator(fresh_stack(folder, imgs, msks), params)
                best["cold"] = min(best["cold"], timed(lambda: cold.scores(run.population)))
            times.update(best)
            times["ran"] += ran
        totals.update(times)
        print(
            f"| {run.seed} | {times['ran'] // len(masks)} | {times['naive']:.2f} | {times['warm']:.2f} | "
            f"{times['cold']:.2f} | {times['standalone']:.2f} | {times['naive'] / times['warm']:.2f} | "
            f"{times['warm'] / times['standalone']:.2f} | {times['cold'] / times['standalone']:.2f} |"
        )
    n = len(masks) * 30 * len(runs)
    print(
        f"| all | {totals['ran'] // len(masks)} | {totals['naive']:.2f} | {totals['warm']:.2f} | "
        f"{totals['cold']:.2f} | {totals['standalone']:.2f} | {totals['naive'] / totals['warm']:.2f} | "
        f"{totals['warm'] / totals['standalone']:.2f} | {totals['cold'] / totals['standalone']:.2f} |\n"
    )
    print(
        f"Image-evaluations per second at {size}, 1 core (population x images / seconds): naive "
        f"{n / totals['naive']:.0f}, Evaluator warm {n / totals['warm']:.0f} (programs actually run: "
        f"{totals['ran'] / totals['warm']:.0f}), Evaluator cold {n / totals['cold']:.0f}, "
        f"standalone {n / totals['standalone']:.0f}.\n"
    )
    return totals


def item1_profile(config, images, masks, runs: list, folder: Path) -> None:
    """Where the warm generation's time goes (cProfile, cumulative seconds of the main parts)."""
    profile = cProfile.Profile()
    total = 0.0
    for run in runs:
        evaluator = Evaluator(fresh_stack(folder, images, masks), config.ads)
        for batch in run.history:
            evaluator.scores(batch)
        started = time.perf_counter()
        profile.runcall(evaluator.scores, run.population)
        total += time.perf_counter() - started
    stats = pstats.Stats(profile).stats
    parts = {
        "conspicuity (pyramid, centre-surround, N(.))": ("skeleton.py", "conspicuity"),
        "proto-object (upsample, threshold, components)": ("skeleton.py", "proto_object"),
        "all primitives (kernel + output protection)": ("registry.py", "__call__"),
        "output protection (kernels.finite, in primitives and the ADS)": ("kernels.py", "finite"),
        "EFI derivative terminals (skeleton.derived)": ("skeleton.py", "derived"),
        "degeneracy checks": ("skeleton.py", "is_degenerate"),
        "F-measure": ("metrics.py", "f_measure"),
    }
    kernels = {}
    for (path, _, name), (_, _, _, cumulative, _) in stats.items():
        if path.endswith("kernels.py") and name != "finite":
            kernels[name] = kernels.get(name, 0.0) + cumulative
    print(f"Where generation 5's time goes (all seeds, cProfile, {total:.2f} s profiled; calls overlap):\n")
    print("| part | share |\n|---|---|")
    for label, (file, function) in parts.items():
        seconds = sum(v[3] for (path, _, name), v in stats.items() if path.endswith(file) and name == function)
        print(f"| {label} | {seconds / total:.0%} |")
    top = sorted(kernels.items(), key=lambda kv: -kv[1])[:6]
    print("| costliest kernels: " + ", ".join(f"{name} {seconds / total:.1%}" for name, seconds in top) + " | |\n")


def _subtree_keys(tree) -> list:
    return [
        tree_key(tree[tree.searchSubtree(i)]) if isinstance(tree[i], gp.Primitive) else None for i in range(len(tree))
    ]


def _evaluate_with_memo(tree, environment, memo: dict, keys: list):
    """evaluate_tree, but subtrees whose key is in ``keys`` come from / go to ``memo``."""

    def run(i):
        key = keys[i]
        if key in memo:
            return memo[key], tree.searchSubtree(i).stop
        node = tree[i]
        if isinstance(node, gp.Terminal):
            return evaluate_tree([node], environment), i + 1
        args, after = [], i + 1
        for _ in range(node.arity):
            value, after = run(after)
            args.append(value)
        value = PRIMITIVES[node.name](*args)
        if key is not None:
            memo[key] = value
        return value, after

    return run(0)[0]


def item1_subtrees(images, runs: list) -> None:
    """Visual-map trees new in each generation, evaluated plainly and with a per-image subtree memo."""
    print(
        "Subtree memo inside a generation (not kept): the visual-map trees each generation adds (whole "
        "trees seen before are served by the CM cache), on 40 images, plain vs sharing every subtree "
        "that occurs in two of them:\n"
    )
    print(
        "| seed | new trees (gens 0-5) | shared subtrees | plain ms/image "
        "| memoised ms/image (best of 3, interleaved) |"
        "\n|---|---|---|---|---|"
    )
    terminals = [ImageTerminals(image) for image in images[:40]]
    for run in runs:
        seen_programs, seen_trees, plain, memoised, new_trees, shared = set(), set(), 0.0, 0.0, 0, 0
        for batch in run.history + [run.population]:
            trees = {}
            for program in batch:
                if effective_key(program) not in seen_programs:
                    seen_programs.add(effective_key(program))
                    trees.update({tree_key(program.tree(k)): program.tree(k) for k in program.used_kinds()})
            trees = [t for k, t in trees.items() if k not in seen_trees]
            seen_trees.update(tree_key(t) for t in trees)
            counts = Counter(k for t in trees for k in set(_subtree_keys(t)) if k)
            plans = [[k if counts[k] > 1 else None for k in _subtree_keys(t)] for t in trees]
            new_trees += len(trees)
            shared += sum(c > 1 for c in counts.values())
            with np.errstate(all="ignore"):
                for environment in terminals:
                    [evaluate_tree(t, environment) for t in trees]
                best = [np.inf, np.inf]
                for _ in range(3):
                    best[0] = min(best[0], timed(lambda: [evaluate_tree(t, e) for e in terminals for t in trees]))
                    best[1] = min(
                        best[1],
                        timed(
                            lambda: [
                                [_evaluate_with_memo(t, e, memo, p) for t, p in zip(trees, plans)]
                                for e, memo in ((e, {}) for e in terminals)
                            ]
                        ),
                    )
                plain += best[0]
                memoised += best[1]
        print(
            f"| {run.seed} | {new_trees} | {shared} | {plain * 1e3 / len(terminals):.2f} | "
            f"{memoised * 1e3 / len(terminals):.2f} |"
        )
    print()


def item1_ablation(config, images, masks, runs: list, folder: Path) -> None:
    """The warm generation with the terminal cache and/or the CM cache switched off (budget 0)."""
    variants = {
        "both caches (default)": {},
        "no terminal cache": {"cache_bytes": 0},
        "no CM cache": {"map_cache_bytes": 0},
        "neither": {"cache_bytes": 0, "map_cache_bytes": 0},
    }
    times = Counter()
    for run in runs:
        for name, options in variants.items():
            times[name] += engine_generation(fresh_stack(folder, images, masks), config.ads, run, **options)[1]
    print(
        "Which caches pay: generation 5 of every seed, all images, each cache switched off (the memo of "
        "programs and of used trees stays):\n"
    )
    print("| Evaluator | seconds | ratio to default |\n|---|---|---|")
    for name in variants:
        print(f"| {name} | {times[name]:.2f} | {times[name] / times['both caches (default)']:.2f} |")
    print()


def item2(runs: list, folder: Path) -> None:
    config, images, masks = horse_train((640, 480))
    images, masks = images[:24], masks[:24]
    print("### Item 2: image-evaluations per second per core at 640x480 (first 24 training images, upscaled)\n")
    print(
        "| seed | naive | Evaluator warm | programs actually run | warm, no terminal cache | standalone |"
        "\n|---|---|---|---|---|---|"
    )
    for run in runs[:1]:
        n = len(masks) * len(run.population)
        t_naive = naive(run.population, images, masks, config.ads)
        _, warm, _, ran = engine_generation(fresh_stack(folder, images, masks), config.ads, run)
        _, uncached, _, _ = engine_generation(fresh_stack(folder, images, masks), config.ads, run, cache_bytes=0)
        t_alone = standalone(load_modules(run.population, config.ads, folder), images, masks)
        print(
            f"| {run.seed} | {n / t_naive:.0f} | {n / warm:.0f} | {ran / warm:.0f} | {n / uncached:.0f} | "
            f"{n / t_alone:.0f} |"
        )
    print()


def item3(config, images, masks, run: Run, folder: Path) -> None:
    print("### Item 3: scaling (one seed; whole replay = generations 0-5 from cold caches; best of 2, interleaved)\n")
    print("| images | whole replay s | per image ms | generation 5 s | per image ms |\n|---|---|---|---|---|")
    best = {}
    for count in (49, 98, 196) * 2:
        before, warm, _, _ = engine_generation(fresh_stack(folder, images[:count], masks[:count]), config.ads, run)
        best[count] = min(best.get(count, (np.inf,)), (before + warm, warm))
    for count, (whole, warm) in best.items():
        print(f"| {count} | {whole:.2f} | {whole * 1e3 / count:.2f} | {warm:.3f} | {warm * 1e3 / count:.2f} |")
    Evaluator(fresh_stack(folder, images[:4], masks[:4]), config.ads, jobs=2).scores(run.population[:1])
    best = {}
    for jobs in (1, 2, 1, 2):
        before, warm, _, _ = engine_generation(fresh_stack(folder, images, masks), config.ads, run, jobs=jobs)
        best[jobs] = min(best.get(jobs, (np.inf,)), (before + warm, warm))
    print("\n| workers | whole replay s (best of 2) | generation 5 s |\n|---|---|---|")
    for jobs, (whole, warm) in best.items():
        print(f"| {jobs} | {whole:.2f} | {warm:.3f} |")
    print(
        f"\n2 workers over 1: whole replay {best[1][0] / best[2][0]:.2f}x, generation 5 "
        f"{best[1][1] / best[2][1]:.2f}x\n"
    )


def item5(config, images, masks, folder: Path) -> None:
    """One run of the horse_5fold protocol (fold 0, run 0, its seed) with 1 and 2 workers."""
    print("### Item 5 (estimate): one horse_5fold run, fold 0 run 0 (population 30, 30 generations)\n")
    print("| workers | evolution s | x 30 runs, min | best train F |\n|---|---|---|---|")
    for jobs in (1, 2):
        evaluator = Evaluator(
            fresh_stack(folder, images, masks), config.ads, jobs=jobs, cache_bytes=config.cache_mb * 2**20
        )
        started = time.perf_counter()
        state = evolve(config.gp, np.random.SeedSequence(config.seed, spawn_key=(0, 0)), evaluator)
        seconds = time.perf_counter() - started
        print(f"| {jobs} | {seconds:.1f} | {seconds * 30 / 60:.1f} | {state.best.fitness!r} |")
    print()


def item6(config, runs: list, folder: Path, resolution: tuple[int, int]) -> float:
    """Image-evaluations per second with every cache off (each program on each image from scratch), 1 core."""
    _, images, masks = horse_train(resolution)
    images, masks = images[:24], masks[:24]
    population = list({p.key(): p for run in runs for p in run.population}.values())
    best = best_cpu = 0.0
    for _ in range(3):
        evaluator = Evaluator(fresh_stack(folder, images, masks), config.ads, cache_bytes=0, map_cache_bytes=0)
        cpu = time.process_time()
        seconds = timed(lambda: evaluator.scores(population))
        best = max(best, evaluator.image_evaluations / seconds)
        best_cpu = max(best_cpu, evaluator.image_evaluations / (time.process_time() - cpu))
    print(f"### Item 6: uncached image-evaluations per second at {resolution[0]}x{resolution[1]}, 1 core\n")
    seeds = [r.seed for r in runs]
    print(f"{len(population)} distinct programs (generation 5 of seeds {seeds}) x 24 images, best of 3:")
    print(f"{best:.0f} per wall second, {best_cpu:.0f} per CPU second\n")
    return best


def _peak_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status") as handle:
        return next(int(line.split()[1]) for line in handle if line.startswith("VmHWM:"))


def _children(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as handle:
                    if int(handle.read().rsplit(")", 1)[1].split()[1]) == pid:
                        found.append(int(entry))
            except (FileNotFoundError, ProcessLookupError):
                continue
    return found


def memory_job() -> None:
    """Item 4's subprocess: a 1,000-frame DAVIS job at the davis_frames resolution, 2 workers."""
    config = load_config(experiments_dir() / "davis_frames.toml")
    frames = ImageSet.open_frames(shared_data_dir() / "videos")
    frames = frames.subset(frames.stems[:DAVIS_FRAMES])
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        images, masks = frames.load_all(resolution=tuple(config.data.resolution))
        stack = ImageStack.write(Path(tmp), "frames", images, masks)
        del images, masks
        evaluator = Evaluator(stack, config.ads, jobs=2, cache_bytes=config.cache_mb * 2**20)
        evolve(GPConfig(population=30, generations=3), np.random.SeedSequence(1), evaluator)
        peaks = {"parent": _peak_kib(os.getpid())}
        peaks.update({f"child {pid}": _peak_kib(pid) for pid in _children(os.getpid())})
    print(
        json.dumps(
            {
                "frames": len(frames),
                "resolution": list(config.data.resolution),
                "seconds": round(time.perf_counter() - started, 1),
                "peak_kib": peaks,
                "caches": evaluator.cache_stats(),
            }
        )
    )


def item4() -> None:
    out = subprocess.run([sys.executable, __file__, "--memory-job"], check=True, capture_output=True, text=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    total = sum(result["peak_kib"].values()) / 2**20
    print(
        f"### Item 4: peak resident memory, {result['frames']} DAVIS frames at "
        f"{result['resolution'][0]}x{result['resolution'][1]}, population 30, generations 0-3, 2 workers "
        f"(davis_frames cache_mb)\n"
    )
    print("| process | peak RSS (VmHWM) MiB |\n|---|---|")
    for name, kib in result["peak_kib"].items():
        print(f"| {name} | {kib / 1024:.0f} |")
    print(f"| sum (upper bound of the job's peak) | {total * 1024:.0f} |\n")
    print(f"Job wall time {result['seconds']} s; caches: {json.dumps(result['caches'])}\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="item 1, one seed, 32 images (under a minute)")
    parser.add_argument("--items", default="1,2,3,4,5")
    parser.add_argument("--seeds", default="6,7,8")
    parser.add_argument("--resolution", default="320x240", help="item 6's image size, WxH")
    parser.add_argument("--memory-job", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    if args.memory_job:
        memory_job()
        return
    items = {"1"} if args.quick else set(args.items.split(","))
    seeds = [int(s) for s in args.seeds.split(",")][: 1 if args.quick else None]
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.2f}\n")
    config, images, masks = horse_train()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        runs = [realistic_run(config, images, masks, folder, seed) for seed in seeds]
        if args.quick:
            images, masks = images[:32], masks[:32]
        totals = item1(config, images, masks, runs, folder, blocks=1 if args.quick else 4) if "1" in items else None
        if "1" in items and not args.quick:
            item1_ablation(config, images, masks, runs, folder)
            item1_profile(config, images, masks, runs, folder)
            item1_subtrees(images, runs)
        if "2" in items:
            item2(runs, folder)
        if "3" in items:
            item3(config, images, masks, runs[0], folder)
        if "5" in items:
            item5(config, images, masks, folder)
        uncached = None
        if "6" in items:
            width, height = (int(v) for v in args.resolution.lower().split("x"))
            uncached = item6(config, runs, folder, (width, height))
    if "4" in items:
        item4()
    print(f"load average at end {os.getloadavg()[0]:.2f}")
    if uncached is not None:
        print(f"uncached_evals_per_s={uncached:.0f}")
    if totals is not None:
        print(
            f"naive_over_engine={totals['naive'] / totals['warm']:.2f} "
            f"engine_over_standalone={totals['warm'] / totals['standalone']:.2f}"
        )


if __name__ == "__main__":
    main()
