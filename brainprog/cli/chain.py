"""``brainprog chain CONFIG``: evolve on a class's sequences leaving one out, then track each left-out one, no box."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import default_out, human_output, parse_jobs, parse_out, parse_seed

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "chain",
        help="evolve on all but one sequence of a class, then track the left-out one with no box (every way round)",
    )
    parser.add_argument("config", type=Path, help="chain config (.toml or .yaml) with data.sequences and [chain]")
    parser.add_argument(
        "--out", type=parse_out, default=None, help="results folder (default: results/<name> in the working directory)"
    )
    parser.add_argument("--seed", type=parse_seed, default=None, help="master seed (overrides the config's)")
    parser.add_argument(
        "--jobs", type=parse_jobs, default=1, help="worker processes for fitness evaluation (0: one per core)"
    )
    parser.add_argument("--resume", action="store_true", help="keep the finished runs in --out, track afresh")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.set_defaults(func=run)


def run(args) -> int:
    import dataclasses

    from brainprog.cli.evolve import default_jobs
    from brainprog.protocol.chain import load_chain_config, run_chain

    config, tracking = load_chain_config(args.config)
    if args.seed is not None:
        config = dataclasses.replace(config, seed=args.seed)
    out = args.out or default_out(config.name)
    run_chain(config, tracking, out, jobs=default_jobs(args.jobs), quiet=args.quiet, resume=args.resume)
    report = human_output(args)
    print((out / "chain.md").read_text(), file=report)
    print(f"results in {out}", file=report)
    return 0
