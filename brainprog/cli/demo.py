"""``brainprog demo``: the main job on the shipped sample -- evolve, export, then teach and track a video."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from brainprog.paths import experiments_dir, project_root, sample_dir
from brainprog.protocol.config import load_config
from brainprog.protocol.experiment import Experiment

DEMO_TEACHING_FRAMES = 10
"""The demo teaches on the sample sequence's first frames and scores the rest."""
DEMO_BUDGET = 6.0
"""Seconds of evolution the demo's teaching step gets."""


def register(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="short evolution, export, tracking and scoring on the sample")
    parser.add_argument("--out", type=Path, default=None, help="results folder (default results/demo, replaced)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.set_defaults(func=run)


def _banner(text: str) -> None:
    print(f"\n== {text} " + "=" * max(0, 70 - len(text)))


def run(args) -> int:
    from brainprog.cli import main as cli_main

    config = load_config(experiments_dir() / "demo.toml")
    out = args.out or project_root() / "results" / "demo"
    if (out / "experiment.json").exists():
        shutil.rmtree(out)
    folds = len(config.protocol.test_folds) or config.data.folds
    _banner(
        f"1/3 evolve: {config.gp.population} programs x {config.gp.generations} generations, "
        f"{folds} fold(s) x {config.protocol.runs_per_fold} run(s), sample horses at "
        f"{config.data.resolution[0]}x{config.data.resolution[1]}"
    )
    experiment = Experiment(config, out, jobs=args.jobs)
    experiment.run()
    print("\n" + (out / "results.md").read_text().split("\n\n")[0])
    best = experiment.folder.best_run()
    run_dir = best.folder
    baselines = json.loads(experiment.folder.baselines_json(best.group).read_text())
    print(f"\nbest program (fold {best.group}, run {best.run}):")
    print((run_dir / "best.txt").read_text())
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
        print(f"  {run_dir / ('best' + suffix)}   {what}")

    video = sample_dir() / "davis2016-blackswan"
    count = len(list((video / "frames").iterdir()))
    _banner(
        f"3/3 teach, then track: frames 0-{DEMO_TEACHING_FRAMES - 1} of {video.name} taught "
        f"({DEMO_BUDGET:g} s of evolution), frames {DEMO_TEACHING_FRAMES}-{count - 1} tracked and scored"
    )
    status = cli_main(
        [
            "teach",
            "--video",
            str(video),
            "--frames",
            f"0-{DEMO_TEACHING_FRAMES - 1}",
            "--budget-seconds",
            str(DEMO_BUDGET),
            "--seed",
            str(config.seed if config.seed is not None else 0),
            "--jobs",
            str(args.jobs),
            "--out",
            str(out / "teach"),
        ]
    )
    print(f"\nall demo output in {out}")
    return status
