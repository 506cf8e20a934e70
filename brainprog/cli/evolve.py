"""``brainprog evolve CONFIG``: run an experiment's folds x runs, resumable."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from brainprog.paths import project_root
from brainprog.protocol.config import load_config
from brainprog.protocol.experiment import Experiment
from brainprog.protocol.sweep import run_sweep


def register(subparsers) -> None:
    parser = subparsers.add_parser("evolve", help="evolve programs under the k-fold protocol of a config")
    parser.add_argument("config", type=Path, help="experiment file (.toml or .yaml)")
    parser.add_argument("--out", type=Path, default=None, help="results folder (default results/<name>)")
    parser.add_argument("--seed", type=int, default=None, help="master seed (overrides the config's)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes for fitness evaluation")
    parser.add_argument("--resume", action="store_true", help="continue an interrupted experiment")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.set_defaults(func=run)


def default_jobs(requested: int) -> int:
    """``--jobs 0`` means one per available core."""
    return requested if requested > 0 else len(os.sched_getaffinity(0))


def run(args) -> int:
    config = load_config(args.config)
    if args.seed is not None:
        config = dataclasses.replace(config, seed=args.seed)
    out = args.out or project_root() / "results" / config.name
    if config.sweep:
        run_sweep(config, out, jobs=default_jobs(args.jobs), quiet=args.quiet, resume=args.resume)
        print((out / "sweep.md").read_text())
        print(f"results in {out}")
        return 0
    experiment = Experiment(config, out, jobs=default_jobs(args.jobs), quiet=args.quiet)
    table = experiment.run(resume=args.resume)
    print((out / "results.md").read_text())
    best = table.loc[table.train_f.idxmax()]
    best_dir = out / f"fold{int(best.fold)}" / f"run{int(best.run)}"
    print(f"best run: fold {int(best.fold)} run {int(best.run)} (train F {best.train_f:.3f}, test F {best.test_f:.3f})")
    print((best_dir / "best.txt").read_text())
    print(f"results in {out}")
    return 0
