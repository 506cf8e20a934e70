"""Cross-validated tracking on the shared DAVIS sequences with programs evolved on ``davis_frames``.

    python benchmarks/davis_tracking.py --experiment RESULTS_DIR [--trackers open closed kalman csrt]
                                        [--reacquire] [--out DIR]

Every sequence is tracked by the best program (by training F) of the fold whose test set holds
that sequence, so no program is scored on a sequence it was trained on (folds grouped by
sequence, read from RESULTS_DIR/folds.csv). OpenCV baselines start from the first frame's
ground-truth box; the BP trackers start from nothing. Writes tracking_cv.csv and .md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from _common import machine

from brainprog.datasets.folds import read_folds_csv
from brainprog.datasets.videos import open_video
from brainprog.paths import shared_data_dir
from brainprog.protocol.results import ResultsFolder
from brainprog.tracking.detectors import load_detectors
from brainprog.tracking.registry import BP_TRACKERS
from brainprog.tracking.scoring import evaluate
from brainprog.tracking.tables import TABLE_COLUMNS, markdown_table, mean_row, write_table_csv
from brainprog.tracking.trackers import tracker_for


def fold_programs(experiment: Path) -> dict[str, Path]:
    """Sequence name -> best.json of the best run (training F) of the fold that tests it."""
    folder = ResultsFolder(experiment)
    mapping, groups = read_folds_csv(folder.folds_csv)
    fold_of_group = {groups[item]: fold for item, fold in mapping.items()}
    best = folder.best_per_fold()
    missing = sorted({f for f in fold_of_group.values() if f not in best})
    if missing:
        sys.exit(f"{experiment}: no finished run for fold(s) {missing}")
    return {group: best[fold].program for group, fold in fold_of_group.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", type=Path, required=True, help="a davis_frames results folder")
    parser.add_argument("--videos", type=Path, default=(shared_data_dir() or Path(".")) / "videos")
    parser.add_argument("--trackers", nargs="+", default=["open", "closed", "kalman", "csrt"])
    parser.add_argument("--reacquire", action="store_true")
    parser.add_argument("--out", type=Path, default=None, help="default: the experiment folder")
    args = parser.parse_args()
    programs = fold_programs(args.experiment)
    rows = []
    for sequence, program in sorted(programs.items()):
        source = open_video(args.videos / sequence)
        detectors = load_detectors(str(program))
        for name in args.trackers:
            tracker = tracker_for(
                name, detectors if name in BP_TRACKERS else None, source.size, reacquire=args.reacquire
            )
            _, summary = evaluate(tracker, source)
            rows.append({"sequence": sequence, "tracker": name, **{k: summary[k] for k in TABLE_COLUMNS}})
            print(
                f"{sequence:28s} {name:7s} precision@20px {summary['precision_20px'] or 0:.3f} "
                f"success {summary['success_rate'] or 0:.3f}",
                flush=True,
            )
    means = [mean_row(name, [r for r in rows if r["tracker"] == name]) for name in args.trackers]
    out = args.out or args.experiment
    out.mkdir(parents=True, exist_ok=True)
    write_table_csv(out / "tracking_cv.csv", rows + means)
    text = (
        f"# Cross-validated tracking on {len(programs)} DAVIS sequences\n\nmachine: {machine()}; "
        f"reacquire {args.reacquire}; each sequence tracked by its held-out fold's best program.\n\n"
        f"## Means\n\n{markdown_table(means)}\n## Per sequence\n\n{markdown_table(rows)}"
    )
    (out / "tracking_cv.md").write_text(text)
    print("\n" + markdown_table(means))


if __name__ == "__main__":
    main()
