"""Teach-then-track on the shared DAVIS sequences (benchmarks/RESULTS.md, "Teach, then track").

For every sequence: teach a model on frames 0..T-1 (``--teach T``; 10, or 1 for the DAVIS
semi-supervised setting), then score, from frame T on and through the one scorer (OTB box
measures, DAVIS J and F, the gaze point; :mod:`brainprog.tracking.scoring`), the default taught
tracker (``--variants default``), its levers one at a time (``--variants levers``: the box sized
by the region's extent or kept at the start box's size, no appearance update, no gate, the closed
loop, the Kalman filter, three other maps) or every combination (bu, td, fixed, dynamic, product,
evolved, ensemble) gated and not, with the open, closed and Kalman filters, the appearance update switched
off and the box sized by the region's extent (``--variants all``); beside them every OpenCV
tracker that needs no downloaded weights, given the last teaching frame's truth box, the floors
(frozen box, frame centre) and the oracles (truth box, truth centroid). Every tracker's gaze
point is also scored moved by the teaching frames' offset (``*_offset`` columns).
With ``--field``, only the default tracker (``ensemble``, gated, open loop) is scored, without
and with the dynamic neural field (:mod:`brainprog.tracking.field`) at several settings, beside
the same baselines.

    python benchmarks/teach_track.py --teach 10 --out results/teach_track/teach10
    python benchmarks/teach_track.py --teach 10 --variants all --out results/teach_track/teach10_all
    python benchmarks/teach_track.py --teach 10 --field --out results/teach_track/field10
    python benchmarks/teach_track.py --teach 1 --from-boxes --generations 10 --from results/car_chain \
        --only car-shadow drift-chicane drift-straight --no-references --out /tmp/warm

With ``--from`` every evolution is warm-started: from one program file (a committee: its members), or,
given a chain's results folder (``brainprog chain``), each sequence from the program of the fold that
left it out (a class program that never saw the sequence).

Frames are decoded once per sequence and not timed; fps is each tracker's own work per
854x480 frame (resizing included).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from brainprog.datasets.videos import open_video  # noqa: E402
from brainprog.protocol.chain import left_out  # noqa: E402
from brainprog.protocol.results import ResultsFolder  # noqa: E402
from brainprog.protocol.teach_video import warm_start  # noqa: E402
from brainprog.protocol.teaching import read_teaching_frames, teach_self_trained  # noqa: E402
from brainprog.tracking.attention import COMBINATIONS, Attention, with_settings  # noqa: E402
from brainprog.tracking.field import FieldParams  # noqa: E402
from brainprog.tracking.references import reference_trackers  # noqa: E402
from brainprog.tracking.scoring import evaluate  # noqa: E402
from brainprog.tracking.tables import TABLE_COLUMNS, looks_at_frames  # noqa: E402
from brainprog.tracking.trackers import OPENCV_TRACKERS, make_tracker  # noqa: E402

KEYS = (*TABLE_COLUMNS, "inside_rate_offset", "centroid_precision_20px_offset")


class Decoded:
    """A sequence decoded once, iterable like a VideoSource."""

    def __init__(self, path: Path):
        source = open_video(path)
        self.path, self.name, self.size, self.skipped = source.path, source.name, source.size, 0
        self.annotated = source.annotated
        self.frames = list(source)

    def __iter__(self):
        return iter(self.frames)

    def __len__(self):
        return len(self.frames)


FIELD_VARIANTS = {
    "ensemble": None,
    "ensemble + field": FieldParams(),
    "ensemble + field tau 2": FieldParams(tau=2.0),
    "ensemble + field tau 6": FieldParams(tau=6.0),
    "ensemble + field no coupling": FieldParams(excite=0.0, inhibit=0.0),
    "ensemble + field strong coupling": FieldParams(excite=1.0, inhibit=1.0),
}
"""``--field``: the default tracker without and with the neural field (label: field settings)."""


def variants(which: str):
    """(label, filter, settings of :func:`with_settings`) of the taught trackers measured."""
    yield "taught", "open", {}
    if which == "default":
        return
    if which == "gaze":
        yield "taught, gaze at the region's peak", "open", {"gaze": "peak"}
        return
    if which == "levers":
        yield "taught, box sized by extent", "open", {"sizing": "extent"}
        yield "taught, box of the start size", "open", {"size_rate": 0.0}
        yield "taught, gaze at the region's peak", "open", {"gaze": "peak"}
        yield "taught, no appearance update", "open", {"update": False}
        yield "taught, ungated", "open", {"gate": False}
        yield "taught, closed loop", "closed", {}
        yield "taught, Kalman", "kalman", {}
        for mode in ("td", "fixed", "evolved"):
            yield f"taught, {mode} map", "open", {"combination": mode}
        return
    for mode in COMBINATIONS:
        for gate in (True, False):
            yield f"{mode}{'' if gate else ' ungated'}", "open", {"combination": mode, "gate": gate}
        for name in ("closed", "kalman"):
            yield f"{mode} {name}", name, {"combination": mode}
    for mode in ("fixed", "ensemble"):
        yield f"{mode} no update", "open", {"combination": mode, "update": False}
        yield f"{mode} sized by extent", "open", {"combination": mode, "sizing": "extent"}


def warm_starts(path: Path | None, names: list[str]) -> dict:
    """Sequence name -> the programs its evolutions start from (see the module docstring); {} without ``path``."""
    if path is None:
        return {}
    if not path.is_dir():
        return dict.fromkeys(names, warm_start(path))
    programs = {sequence: program for sequence, (_, program) in left_out(ResultsFolder(path)).items()}
    missing = [name for name in names if name not in programs]
    if missing:
        raise SystemExit(f"--from {path}: the chain left out {', '.join(programs)}, not {', '.join(missing)}")
    return {name: warm_start(programs[name]) for name in names}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--videos", type=Path, default=Path("/work/shared/data/videos"))
    parser.add_argument("--teach", type=int, default=10, help="teach on frames 0..T-1, score from T")
    parser.add_argument("--budget", type=float, default=10.0, help="seconds of evolution per sequence")
    parser.add_argument("--seed", type=int, default=2027)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--only", nargs="*", help="sequence names to run (default all davis2016-*)")
    parser.add_argument("--field", action="store_true", help="score the default tracker with and without the field")
    parser.add_argument(
        "--variants",
        choices=("default", "gaze", "levers", "all"),
        default="default",
        help="taught trackers scored: the default one, with the gaze at the region's peak too, the levers of its "
        "box and map, or every combination",
    )
    parser.add_argument(
        "--no-references",
        action="store_true",
        help="score the taught trackers alone (the references do not depend on the seed: rerun them once)",
    )
    parser.add_argument(
        "--generations",
        type=int,
        help="generations of each evolution instead of --budget (the same models on any machine and load)",
    )
    parser.add_argument(
        "--self-train",
        type=int,
        default=0,
        metavar="N",
        help="self-training: teach, track N frames ahead, teach again with the supported ones (the budget, or "
        "--generations, shared by the two passes)",
    )
    parser.add_argument(
        "--from-boxes",
        action="store_true",
        help="teach from each teaching frame's truth box (its mask estimated by GrabCut), as a user who draws boxes",
    )
    parser.add_argument(
        "--from",
        dest="start",
        type=Path,
        help="warm-start every evolution from this program file, or from a chain's results folder: each sequence "
        "from the program of the fold that left it out",
    )
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    sequences = sorted(p for p in args.videos.iterdir() if p.name.startswith("davis2016-"))
    if args.only:
        sequences = [p for p in sequences if p.name in args.only or p.name.removeprefix("davis2016-") in args.only]
    starts = warm_starts(args.start, [p.name for p in sequences])
    rows = []
    for path in sequences:
        source = Decoded(path)
        indices = tuple(range(args.teach))
        drawn = {i: source.frames[i].truth.box for i in indices} if args.from_boxes else None
        frames = read_teaching_frames(source, indices, boxes=drawn)
        began = time.perf_counter()
        generations = None if args.generations is None else max(1, args.generations // (2 if args.self_train else 1))
        start = starts.get(path.name, ())
        model, _ = teach_self_trained(
            frames,
            source,
            ahead=args.self_train,
            budget_seconds=args.budget,
            generations=generations,
            seed=args.seed,
            jobs=args.jobs,
            start=start,
        )
        taught = time.perf_counter() - began
        offset = frames.gaze_offset
        if args.field:
            trackers = [
                (label, make_tracker("open", attention=Attention(model, neural_field=params)))
                for label, params in FIELD_VARIANTS.items()
            ]
        else:
            trackers = [
                (label, make_tracker(name, attention=Attention(model, **with_settings(model, **settings))))
                for label, name, settings in variants(args.variants)
            ]
        if not args.no_references:
            trackers += reference_trackers(source, args.teach, opencv=OPENCV_TRACKERS)
        for label, tracker in trackers:
            _, summary = evaluate(
                tracker, source, start_frame=args.teach, start_box=frames.boxes[-1], gaze_offset=offset
            )
            row = {"sequence": source.name, "tracker": label, **{key: summary[key] for key in KEYS}}
            row["fps"] = row["fps"] if looks_at_frames(summary) else None
            rows.append(row)
        best = [
            r
            for r in rows
            if r["sequence"] == source.name
            and r["tracker"] in ("taught", "ensemble", "ensemble + field", "csrt")
            and r["otb_precision_20px"] is not None
        ]
        print(
            f"{source.name:30s} taught in {taught:.1f} s; OTB P@20/AUC, inside: "
            + "  ".join(
                f"{r['tracker']} {r['otb_precision_20px']:.2f}/{r['otb_success_auc']:.2f}, {r['inside_rate']:.2f}"
                for r in best
            ),
            flush=True,
        )
        (args.out / f"{source.name}_teaching.json").write_text(json.dumps(model.meta, indent=1))
    labels = list(dict.fromkeys(r["tracker"] for r in rows))
    means = []
    for label in labels:
        mine = [r for r in rows if r["tracker"] == label]
        mean = {"sequence": f"mean of {len(mine)}", "tracker": label}
        for key in KEYS:
            values = [r[key] for r in mine if r[key] is not None]
            mean[key] = sum(values) / len(values) if values else None
        means.append(mean)
    for name, table in (("per_sequence.csv", rows), ("means.csv", means)):
        with (args.out / name).open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=("sequence", "tracker") + KEYS)
            writer.writeheader()
            writer.writerows(table)
    effort = f"budget {args.budget} s" if args.generations is None else f"{args.generations} generations"
    effort += f", self-training {args.self_train} frames ahead" if args.self_train else ""
    effort += f", warm-started from {args.start}" if args.start else ""
    lines = [f"Machine: {machine()}; teach frames 0..{args.teach - 1}, {effort}, seed {args.seed}", ""]
    lines += ["| tracker | " + " | ".join(KEYS) + " |", "|---" * (len(KEYS) + 1) + "|"]
    for mean in means:
        cells = ["–" if mean[k] is None else f"{mean[k]:.1f}" if k == "fps" else f"{mean[k]:.3f}" for k in KEYS]
        lines.append(f"| {mean['tracker']} | " + " | ".join(cells) + " |")
    (args.out / "means.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
