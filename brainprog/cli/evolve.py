"""``brainprog evolve CONFIG``: an experiment's folds x runs, checkpointed and resumable."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import (
    add_json,
    add_skip_bad,
    check_json_destination,
    default_out,
    human_output,
    parse_jobs,
    parse_out,
    parse_seed,
    write_json_output,
)


def register(subparsers) -> None:
    parser = subparsers.add_parser("evolve", help="evolve programs under the k-fold protocol of a config")
    parser.add_argument("config", type=Path, help="experiment file (.toml or .yaml)")
    parser.add_argument(
        "--out", type=parse_out, default=None, help="results folder (default: results/<name> in the working directory)"
    )
    parser.add_argument("--seed", type=parse_seed, default=None, help="master seed (overrides the config's)")
    parser.add_argument(
        "--jobs", type=parse_jobs, default=1, help="worker processes for fitness evaluation (0: one per core)"
    )
    parser.add_argument("--resume", action="store_true", help="continue an interrupted experiment in --out")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    add_skip_bad(parser)
    add_json(parser)
    parser.set_defaults(func=run)


def default_jobs(requested: int) -> int:
    """``--jobs 0`` means one per available core."""
    import os

    return requested if requested > 0 else len(os.sched_getaffinity(0))


def run(args) -> int:
    import dataclasses

    from brainprog.protocol.config import load_config
    from brainprog.protocol.experiment import Experiment

    config = load_config(args.config)
    if args.seed is not None:
        config = dataclasses.replace(config, seed=args.seed)
    if args.skip_bad:
        config = dataclasses.replace(config, data=dataclasses.replace(config.data, on_error="skip"))
    out = args.out or default_out(config.name)
    check_json_destination(args.json)
    if config.sweep:
        from brainprog.protocol.sweep import run_sweep

        run_sweep(config, out, jobs=default_jobs(args.jobs), quiet=args.quiet, resume=args.resume)
        print((out / "sweep.md").read_text(), file=human_output(args))
        print(f"results in {out}", file=human_output(args))
        return 0
    experiment = Experiment(config, out, jobs=default_jobs(args.jobs), quiet=args.quiet)
    table = experiment.run(resume=args.resume)
    folder = experiment.folder
    report = human_output(args)
    print((out / "results.md").read_text(), file=report)
    best = folder.best_run()
    print(
        f"best run: fold {best.group} run {best.run} (train F {best.train_f:.3f}, test F {best.summary['test_f']:.3f})",
        file=report,
    )
    handed_on = folder.handed_on()
    where = "trained on every item" if handed_on.group == "all" else f"fold {handed_on.group} run {handed_on.run}"
    print(f"the program handed on ({where}), {out / 'best.txt'}:", file=report)
    print((out / "best.txt").read_text(), file=report)
    print(f"results in {out}", file=report)
    write_json_output(
        args.json,
        {
            "experiment": config.name,
            "out": str(out),
            "seed": experiment.config.seed,
            "runs": table.to_dict(orient="records"),
            "best_run": {
                "fold": best.group,
                "run": best.run,
                "train_f": best.train_f,
                "test_f": best.summary["test_f"],
            },
            "handed_on": str(handed_on.program),
        },
    )
    return 0
