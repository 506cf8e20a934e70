"""``brainprog demo``: the main job on the shipped sample -- evolve, export, then teach and track a video."""

from __future__ import annotations

from brainprog.cli.options import default_out, parse_jobs, parse_out

__all__ = ["DEMO_BUDGET", "QUICK_BUDGET", "register", "quick", "run"]

DEMO_BUDGET = 6.0
"""Seconds of evolution the demo's teaching step gets (``--quick``: :data:`QUICK_BUDGET`)."""
QUICK_BUDGET = 2.0
"""Seconds of teaching evolution in ``demo --quick``."""


def register(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="short evolution, export, tracking and scoring on the shipped sample")
    parser.add_argument(
        "--out",
        type=parse_out,
        default=None,
        help="results folder (default: results/demo in the working directory; a finished demo there is shown again)",
    )
    parser.add_argument("--jobs", type=parse_jobs, default=2, help="worker processes (default 2)")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a seconds-long version (3 folds, 10 programs x 3 generations at 64x48; 2 s of teaching)",
    )
    parser.set_defaults(func=run)


def quick(config):
    """The demo's config shrunk to seconds: 3 folds, 10 programs x 3 generations at 64x48."""
    import dataclasses

    return dataclasses.replace(
        config,
        name="demo-quick",
        data=dataclasses.replace(config.data, folds=3, resolution=(64, 48)),
        gp=dataclasses.replace(config.gp, population=10, generations=3),
    )


def _banner(text: str) -> None:
    print(f"\n== {text} " + "=" * max(0, 70 - len(text)))


def run(args) -> int:
    from brainprog.cli.main import main as cli_main
    from brainprog.datasets.videos import read_box_file
    from brainprog.paths import demo_box_file, demo_config, sample_dir
    from brainprog.protocol.config import load_config
    from brainprog.protocol.experiment import Experiment
    from brainprog.protocol.results import RunFolder
    from brainprog.records import read_json

    config = load_config(demo_config())
    if args.quick:
        config = quick(config)
    out = args.out or default_out("demo-quick" if args.quick else "demo")
    budget = QUICK_BUDGET if args.quick else DEMO_BUDGET
    folds = len(config.protocol.test_folds) or config.data.folds
    _banner(
        f"1/3 evolve: {config.gp.population} programs x {config.gp.generations} generations, "
        f"{folds} fold(s) x {config.protocol.runs_per_fold} run(s), sample horses at "
        f"{config.data.resolution[0]}x{config.data.resolution[1]}"
    )
    experiment = Experiment(config, out, jobs=args.jobs)
    if experiment.folder.experiment_json.exists():
        print(f"(continuing, or showing again, the demo in {out}; delete that folder to run it afresh)")
    experiment.run(resume=True)
    print("\n" + experiment.folder.results_md.read_text().split("\n\n")[0])
    best = experiment.folder.best_run()
    baselines = read_json(experiment.folder.baselines_json(best.group), what="baselines record")
    print(f"\nbest program (fold {best.group}, run {best.run}):")
    forms = RunFolder(best.folder).best
    print(forms.with_suffix(".txt").read_text())
    print(
        f"its test F on its held-out fold:  evolved {best.summary['test_f']:.3f}   Itti-Koch "
        f"{baselines['itti_test_f']:.3f}   central ellipse {baselines['ellipse_test_f']:.3f}"
    )

    _banner("2/3 export: the three forms of the best program")
    for suffix, what in (
        (".txt", "readable text"),
        (".py", "standalone numpy/OpenCV module"),
        (".json", "program file (loaded back by brainprog)"),
    ):
        print(f"  {forms.with_suffix(suffix)}   {what}")

    video = sample_dir() / "davis2016-blackswan"
    count = len(list((video / "frames").iterdir()))
    # the box drawn around the swan on frame 0, by hand: the demo teaches from it alone, as a tracker user starts
    boxes = demo_box_file()
    drawn = ",".join(f"{v:g}" for v in read_box_file(boxes)[0])
    _banner(
        f"3/3 teach, then track: one box drawn on frame 0 of {video.name} ({drawn}, {boxes.name}), {budget:g} s "
        f"of evolution; frames 1-{count - 1} tracked and scored"
    )
    status = cli_main(
        [
            "teach",
            "--video",
            str(video),
            "--boxes",
            str(boxes),
            "--frames",
            "0",
            "--budget-seconds",
            str(budget),
            "--seed",
            str(config.seed if config.seed is not None else 0),
            "--jobs",
            str(args.jobs),
            "--out",
            str(out / "teach"),
        ]
    )
    from brainprog.reports.build import write_report

    print(f"\nall demo output in {out}\nreport: {write_report(out, out / 'report')[1]}")
    if status == 0:
        print(f"teach-and-track report: {write_report(out / 'teach', out / 'teach' / 'report')[1]}")
    return status
