"""``brainprog evolve CONFIG``: an experiment's folds x runs, checkpointed and resumable."""

from __future__ import annotations

from brainprog.cli.options import (
    add_experiment_options,
    add_json,
    add_skip_bad,
    check_json_destination,
    default_out,
    human_output,
    parse_folds,
    parse_numbers,
    write_json_output,
)

__all__ = ["register", "default_jobs", "cluster_config", "selected_cells", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser("evolve", help="evolve programs under the k-fold protocol of a config")
    add_experiment_options(
        parser,
        config_help="experiment file (.toml or .yaml)",
        resume_help="continue an interrupted experiment in --out",
    )
    parser.add_argument(
        "--backend",
        choices=("local", "dask"),
        default=None,
        help="where fitness is evaluated: 'local' (this machine, --jobs) or 'dask' (a cluster; overrides the config)",
    )
    cluster = parser.add_mutually_exclusive_group()
    cluster.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="the Dask scheduler's address")
    cluster.add_argument("--scheduler-file", default=None, metavar="FILE", help="the Dask scheduler's JSON file")
    parser.add_argument(
        "--fold", type=parse_folds, default=None, metavar="F[,F...]|all", help="run only these test folds' cells"
    )
    parser.add_argument("--run", type=parse_numbers, default=None, metavar="R[,R...]", help="run only these runs")
    parser.add_argument(
        "--merge", action="store_true", help="write the tables from the finished cells in --out (run nothing)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    add_skip_bad(parser)
    add_json(parser)
    parser.set_defaults(func=run)


def default_jobs(requested: int) -> int:
    """``--jobs 0`` means one per available core."""
    import os

    return requested if requested > 0 else len(os.sched_getaffinity(0))


def cluster_config(args, config):
    """The config's ``cluster`` table with ``--backend``/``--scheduler``/``--scheduler-file`` applied."""
    from brainprog.errors import ConfigError
    from brainprog.protocol.config import ClusterConfig

    if args.backend is None and args.scheduler is None and args.scheduler_file is None:
        return config.cluster
    backend = args.backend or "dask"
    scheduler, scheduler_file = args.scheduler or "", args.scheduler_file or ""
    if backend == "dask" and not (scheduler or scheduler_file):  # --backend dask: the config's scheduler
        scheduler, scheduler_file = config.cluster.scheduler, config.cluster.scheduler_file
    try:
        return ClusterConfig(backend=backend, scheduler=scheduler, scheduler_file=scheduler_file)
    except ValueError as exc:
        raise ConfigError(f"--backend {backend}: {exc}") from None


def selected_cells(args, experiment) -> list | None:
    """The (group, run) cells of ``--fold``/``--run`` (every fold or run where one is not given), or None."""
    if args.fold is None and args.run is None:
        return None
    grid = experiment.grid()
    groups = args.fold or tuple(dict.fromkeys(group for group, _ in grid if group != "all"))
    runs = args.run
    # a group without runs in the grid yields (group, 0), which the experiment refuses as not a cell
    return [(group, run) for group in groups for run in (runs or sorted({r for g, r in grid if g == group}) or [0])]


def run(args) -> int:
    import dataclasses

    from brainprog.errors import ConfigError
    from brainprog.protocol.config import load_config
    from brainprog.protocol.experiment import Experiment

    config = load_config(args.config)
    if args.seed is not None:
        config = dataclasses.replace(config, seed=args.seed)
    if args.skip_bad:
        config = dataclasses.replace(config, data=dataclasses.replace(config.data, on_error="skip"))
    config = dataclasses.replace(config, cluster=cluster_config(args, config))
    out = args.out or default_out(config.name)
    check_json_destination(args.json)
    if config.sweep and (args.fold or args.run or args.merge):
        raise ConfigError(f"{args.config}: --fold, --run and --merge are for one experiment, not a sweep")
    if args.merge and (args.fold or args.run or args.resume):
        raise ConfigError("--merge runs nothing: give it without --fold, --run or --resume")
    if config.sweep:
        from brainprog.protocol.sweep import run_sweep, sweep_markdown

        table = run_sweep(config, out, jobs=default_jobs(args.jobs), quiet=args.quiet, resume=args.resume)
        print(sweep_markdown(table), file=human_output(args))
        print(f"results in {out}", file=human_output(args))
        return 0
    experiment = Experiment(config, out, jobs=default_jobs(args.jobs), quiet=args.quiet)
    cells = selected_cells(args, experiment)
    report = human_output(args)
    if cells is not None:
        experiment = Experiment(config, out, jobs=default_jobs(args.jobs), quiet=args.quiet, cells=cells)
        experiment.run(resume=args.resume)
        names = [experiment.folder.cell_name(g, r) for g, r in cells]
        print(f"finished cells in {out}: {', '.join(names)}", file=report)
        print(f"once every cell is finished: brainprog evolve {args.config} --out {out} --merge", file=report)
        write_json_output(args.json, {"experiment": config.name, "out": str(out), "cells": names})
        return 0
    table = experiment.merge() if args.merge else experiment.run(resume=args.resume)
    folder = experiment.folder
    print(folder.results_md.read_text(), file=report)
    best = folder.best_run()
    print(
        f"best run: fold {best.group} run {best.run} (train F {best.train_f:.3f}, test F {best.summary['test_f']:.3f})",
        file=report,
    )
    handed_on = folder.handed_on()
    where = "trained on every item" if handed_on.group == "all" else f"fold {handed_on.group} run {handed_on.run}"
    handed_path = handed_on.program
    if folder.committee_handed_on():
        where = f"the final runs' committee; the best single program is {folder.best_single.with_suffix('.txt')}"
        handed_path = folder.committee_folder("all").best.with_suffix(".json")
    print(f"the program handed on ({where}), {folder.best_txt}:", file=report)
    print(folder.best_txt.read_text(), file=report)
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
            "handed_on": str(handed_path),
        },
    )
    return 0
