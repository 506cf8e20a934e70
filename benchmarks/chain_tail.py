"""The class chain with each fold's program chosen on the last frames of its training sequences.

    python benchmarks/chain_tail.py --config experiments/car_chain.toml --out DIR
                                    [--seeds 2032 2033 2034] [--runs 3] [--jobs 1]

Each sequence is cut in two (DIR/data/head/, DIR/data/tail/, links to the shared frames and masks):
its first two thirds of frames and its last third. Per seed the chain's experiment runs on the heads
(``protocol.runs_per_fold = --runs``), so no run sees a tail. For each left-out sequence two programs
are chosen among its fold's runs, neither on that sequence: the one with the best training F
(``train``, what ``runs_per_fold`` picks) and the one with the best F on the tails of its training
sequences (``tail``, every tail frame). Each is tracked on the whole left-out sequence, as
``brainprog chain`` tracks, into DIR/<choice>/seed<S>/. Every run's training F, tail F and F on the
whole left-out sequence's frames go to DIR/runs.csv; DIR/tail.md has, per choice, the tracked means
and per-sequence figures over the seeds, and how well the training F and the tail F of the runs foretell
their F on the left-out sequence (Pearson r over every run).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import pandas as pd
from _common import machine

from brainprog.datasets.folds import read_folds_csv
from brainprog.datasets.images import ImageSet
from brainprog.protocol.chain import Choice, load_chain_config, track_left_out
from brainprog.protocol.experiment import Experiment
from brainprog.protocol.results import ResultsFolder
from brainprog.protocol.scoring import score_image_set
from brainprog.tracking.detectors import load_detectors

CHOICES = ("train", "tail")
"""How each fold's program is chosen among its runs: by training F, or by F on the training sequences' tails."""


def cut(root: Path, sequences, into: Path) -> tuple[Path, Path]:
    """Links to the first two thirds (head/) and the last third (tail/) of each sequence's frames and masks."""
    head, tail = into / "head", into / "tail"
    for sequence in sequences:
        frames = sorted((root / sequence / "frames").iterdir())
        split = len(frames) - len(frames) // 3
        for part, chosen in ((head, frames[:split]), (tail, frames[split:])):
            for folder, suffix in (("frames", None), ("masks", ".png")):
                (part / sequence / folder).mkdir(parents=True, exist_ok=True)
                for frame in chosen:
                    source = frame if suffix is None else root / sequence / "masks" / f"{frame.stem}{suffix}"
                    link = part / sequence / folder / source.name
                    if not link.exists():
                        link.symlink_to(source)
    return head, tail


def mean_f(program: Path, root: Path, sequences, every: int) -> float:
    """The program's mean F on every ``every``-th frame of ``sequences`` under ``root``."""
    frames = ImageSet.open_frames(root, sequences=list(sequences), every=every)
    return score_image_set(load_detectors(str(program))[0], frames)["mean_f"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[2032, 2033, 2034])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args()
    config, tracking = load_chain_config(args.config)
    sequences, root, step = config.data.sequences, config.data.resolved_path(), config.data.frame_step
    head, tail = cut(root, sequences, args.out / "data")
    runs, tracked = [], []
    for seed in args.seeds:
        data = dataclasses.replace(config.data, path=str(head))
        protocol = dataclasses.replace(config.protocol, runs_per_fold=args.runs)
        cut_config = dataclasses.replace(config, data=data, protocol=protocol, seed=seed)
        folder = args.out / "experiment" / f"seed{seed}"
        Experiment(cut_config, folder, jobs=args.jobs, quiet=True).run(resume=(folder / "experiment.json").exists())
        results = ResultsFolder(folder)
        mapping, groups = read_folds_csv(results.folds_csv)
        fold_of = {groups[item]: fold for item, fold in mapping.items()}
        choices = {choice: {} for choice in CHOICES}
        for sequence, fold in sorted(fold_of.items()):
            others = [name for name in sequences if name != sequence]
            candidates = []
            for run in (r for r in results.runs() if r.group == fold):
                scores = {
                    "seed": seed,
                    "sequence": sequence,
                    "run": run.run,
                    "train_f": run.train_f,
                    "tail_f": mean_f(run.program, tail, others, 1),
                    "test_f": mean_f(run.program, root, [sequence], step),
                }
                candidates.append((run, scores))
                runs.append(scores)
            for choice, key in (("train", "train_f"), ("tail", "tail_f")):
                run, scores = max(candidates, key=lambda c: (c[1][key], -c[0].run))
                held_out = None if choice == "train" else scores["tail_f"]
                choices[choice][sequence] = Choice(run.program, fold, (run.summary,), held_out_f=held_out)
        whole = dataclasses.replace(cut_config, data=config.data)
        for choice in CHOICES:
            out = args.out / choice / f"seed{seed}"
            track_left_out(whole, tracking, folder, out, choices=choices[choice], quiet=True)
            table = pd.read_csv(out / "chain.csv")
            chosen = {s["sequence"]: s for s in json.loads((out / "chain.json").read_text())["sequences"]}
            for record in table.itertuples(index=False):
                scores = chosen.get(record.sequence, {})
                tracked.append({"choice": choice, "seed": seed, **record._asdict(), "test_f": scores.get("test_f")})
        print("seed", seed, flush=True)
    runs, tracked = pd.DataFrame(runs), pd.DataFrame(tracked)
    runs.to_csv(args.out / "runs.csv", index=False)
    tracked.to_csv(args.out / "tracked.csv", index=False)
    (args.out / "tail.md").write_text(tail_markdown(runs, tracked, args.seeds, args.runs))
    print((args.out / "tail.md").read_text())


def tail_markdown(runs: pd.DataFrame, tracked: pd.DataFrame, seeds, k: int) -> str:
    """Per choice the evolved tracker's means over the left-out sequences and seeds (and per sequence), beside
    the frame centre and Itti-Koch, then how the runs' training F and tail F foretell their F on the left-out
    sequence."""
    per_sequence = tracked[tracked.sequence != "mean"]
    sequences = sorted(per_sequence.sequence.unique())
    lines = [
        f"machine: {machine()}; seeds {' '.join(map(str, seeds))}; {k} runs per fold on the first two thirds of "
        "each sequence; means over the left-out sequences and the seeds.",
        "",
        "| choice | gaze inside | gaze P@20px | OTB P@20px | DAVIS J | frames: test F | "
        + " | ".join(f"{s.removeprefix('davis2016-')} inside / P@20" for s in sequences)
        + " |",
        "|" + "---|" * (6 + len(sequences)),
    ]
    for choice, tracker in [(c, "evolved") for c in CHOICES] + [("train", "itti-koch"), ("train", "frame centre")]:
        rows = per_sequence[(per_sequence.choice == choice) & (per_sequence.tracker == tracker)]
        label = choice if tracker == "evolved" else tracker
        test_f = f"{rows.test_f.mean():.3f}" if tracker == "evolved" else "–"
        cells = [f"{rows[key].mean():.3f}" for key in ("inside_rate", "centroid_precision_20px", "otb_precision_20px")]
        cells += [f"{rows.davis_j.mean():.3f}", test_f]
        for sequence in sequences:
            one = rows[rows.sequence == sequence]
            cells.append(f"{one.inside_rate.mean():.2f} / {one.centroid_precision_20px.mean():.2f}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Over the {len(runs)} runs: r(training F, F on the left-out sequence) = "
        f"{runs.train_f.corr(runs.test_f):.2f}, r(tail F, F on the left-out sequence) = "
        f"{runs.tail_f.corr(runs.test_f):.2f}.",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
