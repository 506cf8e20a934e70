"""Screen the levers of the "better evolved programs" issue on a reduced horse_5fold protocol.

Each variant is a set of overrides of ``experiments/horse_5fold.toml`` (gp, ads, fitness);
it is run on every fold with the protocol's own run seeds (runs 0..RUNS-1), and its
train/test F, peak-inside and centroid-inside shares and wall time are appended as one
JSON line per run to ``--out``. Run two of these side by side to compare in one time window.

    python benchmarks/levers.py --variants base lexicase --runs 1 --out /tmp/levers.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from brainprog.datasets.folds import assign_folds, train_test  # noqa: E402
from brainprog.evolution.engine import evolve  # noqa: E402
from brainprog.evolution.evaluator import Evaluator  # noqa: E402
from brainprog.evolution.stacks import ImageStack  # noqa: E402
from brainprog.protocol.config import config_from_dict, load_config  # noqa: E402
from brainprog.protocol.experiment import open_dataset  # noqa: E402

VARIANTS = {
    "base": {},
    "lexicase": {"gp": {"selection": "lexicase"}},
    "downsampled": {"gp": {"selection": "downsampled_lexicase"}},
    "ds120": {"gp": {"selection": "downsampled_lexicase", "generations": 120}},
    "ds120_s01": {"gp": {"selection": "downsampled_lexicase", "generations": 120, "lexicase_sample": 0.1}},
    "ds120_thr": {"gp": {"selection": "downsampled_lexicase", "generations": 120, "evolve_threshold": True}},
    "threshold": {"gp": {"evolve_threshold": True}},
    "seeded": {"gp": {"seed_programs": ["itti"], "seed_share": 0.1, "small_share": 0.3}},
    "peak": {"fitness": {"peak_weight": 0.3}},
    "prior": {"gp": {"centre_prior": True}},
    "islands": {"gp": {"islands": 4, "migration_interval": 5, "migrants": 2}},
    "pop120": {"gp": {"population": 120}},
    "t05": {"ads": {"proto_threshold": 0.5}},
    "t04": {"ads": {"proto_threshold": 0.4}},
    "cm1": {"ads": {"cm_level": 1}},
    "cm3": {"ads": {"cm_level": 3}},
    "c345": {"ads": {"centres": [3, 4, 5]}},
    "lex_thr": {"gp": {"selection": "lexicase", "evolve_threshold": True}},
    "lex_thr_seed": {
        "gp": {
            "selection": "lexicase",
            "evolve_threshold": True,
            "seed_programs": ["itti"],
            "seed_share": 0.1,
            "small_share": 0.3,
        }
    },
}


def variant_config(base, overrides: dict):
    data = base.as_dict()
    for section, values in overrides.items():
        data[section] = data[section] | values
    return config_from_dict(data)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "experiments" / "horse_5fold.toml")
    parser.add_argument("--variants", nargs="+", default=["base"], choices=sorted(VARIANTS))
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--folds", type=int, nargs="+", default=None)
    parser.add_argument("--generations", type=int, default=None, help="override gp.generations")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--stacks", type=Path, default=Path("/tmp/brainprog_levers_stacks"))
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    base = load_config(args.config)
    if args.generations is not None:
        base = dataclasses.replace(base, gp=dataclasses.replace(base.gp, generations=args.generations))
    dataset = open_dataset(base)
    folds = assign_folds(dataset.stems, k=base.data.folds, seed=base.data.fold_seed)
    for fold in args.folds or range(base.data.folds):
        train_keys, test_keys = train_test(folds, fold)
        stacks = []
        for name, keys in ((f"fold{fold}_train", train_keys), (f"fold{fold}_test", test_keys)):
            stack = ImageStack(args.stacks / f"{name}_images.npy", args.stacks / f"{name}_masks.npy")
            if not stack.images_path.exists():
                images, masks = dataset.subset(keys).load_all(resolution=tuple(base.data.resolution))
                stack = ImageStack.write(args.stacks, name, images, masks)
            stacks.append(stack)
        for variant in args.variants:
            config = variant_config(base, VARIANTS[variant])
            for run in range(args.runs):
                seed = np.random.SeedSequence(config.seed, spawn_key=(fold, run))
                evaluator = Evaluator(stacks[0], config.ads, jobs=args.jobs, peak_weight=config.fitness.peak_weight)
                started = time.perf_counter()
                state = evolve(config.gp, seed, evaluator)
                seconds = time.perf_counter() - started
                best = state.best
                test = Evaluator(stacks[1], config.ads).metrics([best.program], [best.threshold])[0].mean(axis=0)
                train = best.metrics.mean(axis=0)
                row = {
                    "variant": variant,
                    "fold": fold,
                    "run": run,
                    "train_f": train[0],
                    "test_f": test[0],
                    "test_peak_inside": test[1],
                    "test_centroid_inside": test[2],
                    "threshold": best.threshold,
                    "seconds": round(seconds, 1),
                    "program": " | ".join(best.program.text_lines()),
                }
                with open(args.out, "a") as handle:
                    handle.write(
                        json.dumps({k: (float(v) if isinstance(v, np.floating) else v) for k, v in row.items()}) + "\n"
                    )
                print(
                    variant,
                    fold,
                    run,
                    f"train {train[0]:.3f} test {test[0]:.3f} peak {test[1]:.2f} {seconds:.0f}s",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
