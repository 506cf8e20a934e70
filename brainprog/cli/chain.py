"""``brainprog chain CONFIG``: evolve on a class's sequences leaving one out, then track each left-out one, no box."""

from __future__ import annotations

from brainprog.cli.options import add_experiment_options, default_out, human_output

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "chain",
        help="evolve on all but one sequence of a class, then track the left-out one with no box (every way round)",
    )
    add_experiment_options(
        parser,
        config_help="chain config (.toml or .yaml) with data.sequences and [chain]",
        resume_help="keep the finished runs in --out, track afresh",
    )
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
