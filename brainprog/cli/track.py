"""``brainprog track`` and ``brainprog bench-trackers``: follow an object through videos and score it."""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

from brainprog.cli.options import parse_resolution
from brainprog.datasets.readers import find_sequences
from brainprog.datasets.videos import VideoSource, open_video
from brainprog.errors import DataError
from brainprog.tracking.attention import COMBINATIONS, Attention, TaughtModel, load_model, model_path, with_settings
from brainprog.tracking.detectors import PROGRAM_RESOLUTION, Detector, resolve_detector
from brainprog.tracking.filters import DEFAULT_KGAIN
from brainprog.tracking.outputs import write_frames_csv, write_json
from brainprog.tracking.plots import plot_errors, plot_precision, plot_trajectory
from brainprog.tracking.rendering import AnnotatedVideo
from brainprog.tracking.scoring import evaluate
from brainprog.tracking.trackers import BP_TRACKERS, TRACKERS, Tracker, make_tracker

TABLE_COLUMNS = (
    "precision_20px",
    "inside_rate",
    "success_rate",
    "success_auc",
    "mean_center_error_px",
    "mean_f",
    "davis_j",
    "lost_rate",
    "fps",
    "frames",
)
"""Summary keys reported by ``bench-trackers``, in table order."""


def parse_kgain(text: str) -> float:
    """argparse type: a kGain in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"kgain must be a number, got {text!r}") from None
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise argparse.ArgumentTypeError(f"kgain must lie in [0, 1], got {text!r}")
    return value


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--program", default="itti", help="'itti' (hand-designed baseline) or a program file (default: itti)"
    )
    parser.add_argument(
        "--kgain",
        type=parse_kgain,
        default=DEFAULT_KGAIN,
        help=f"kGain of the closed-loop filter, in [0, 1] (default {DEFAULT_KGAIN})",
    )
    parser.add_argument(
        "--reacquire",
        action="store_true",
        help="BP trackers: window search then saccades with inhibition of return when the detection jumps or collapses",
    )
    parser.add_argument(
        "--resolution",
        type=parse_resolution,
        default=None,
        metavar="WxH",
        help="evaluation resolution of the detector (default: the one the program was evolved at, or the frame size)",
    )
    parser.add_argument(
        "--on-error",
        choices=("raise", "skip"),
        default="raise",
        help="bad frames or annotations: stop (default) or skip and count",
    )
    parser.add_argument(
        "--start-frame",
        type=_start_frame,
        default=0,
        metavar="N",
        help="score from frame N for every tracker; trackers that take a box (OpenCV's, taught models) "
        "are given frame N-1's ground-truth box (default 0)",
    )


def add_model_options(parser: argparse.ArgumentParser) -> None:
    """``--combination``, ``--no-gate`` and ``--no-update``: overrides of a taught model's settings."""
    parser.add_argument(
        "--combination", choices=tuple(COMBINATIONS), help="taught model: how bottom-up and top-down maps combine"
    )
    parser.add_argument(
        "--no-gate", action="store_true", help="taught model: search the whole frame every frame (no gating)"
    )
    parser.add_argument(
        "--no-update", action="store_true", help="taught model: do not update the appearance model online"
    )


def _start_frame(text: str) -> int:
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"start frame must be an integer >= 0, got {text!r}")
    return int(text)


def register(subparsers) -> None:
    """Add the ``track`` and ``bench-trackers`` verbs."""
    parser = subparsers.add_parser(
        "track",
        help="track the object of a video and score it against its ground truth",
        description="Track an object through a video (DAVIS or OTB folder, or a video file) "
        "and write per-frame CSV, JSON summary, plots and an annotated video.",
    )
    _add_common(parser)
    parser.add_argument(
        "--model",
        type=Path,
        help="a taught model (brainprog teach's folder or its model.json) instead of --program",
    )
    add_model_options(parser)
    parser.add_argument(
        "--video",
        required=True,
        type=Path,
        help="DAVIS folder (frames/ + masks/), OTB folder (img/ + groundtruth_rect.txt), frame folder or video file",
    )
    parser.add_argument("--masks", type=Path, help="mask folder for a video file or frame folder")
    parser.add_argument("--boxes", type=Path, help="CSV of boxes (frame,x,y,w,h) for a video file")
    parser.add_argument("--tracker", choices=TRACKERS, default="closed", help="tracker (default: closed)")
    parser.add_argument("--json", type=Path, help="also write the JSON summary here")
    parser.add_argument("--out", type=Path, help="output folder (default: results/tracks/<sequence>_<tracker>)")
    parser.set_defaults(func=run_track)

    bench = subparsers.add_parser(
        "bench-trackers",
        help="run every tracker on every sequence of a folder",
        description="Run trackers on every sequence of a folder; write one table (CSV and "
        "Markdown) with per-tracker means.",
    )
    _add_common(bench)
    bench.add_argument(
        "--videos", required=True, type=Path, help="folder of sequences (DAVIS/OTB folders or video files)"
    )
    bench.add_argument(
        "--trackers", nargs="+", choices=TRACKERS, default=list(TRACKERS), help="trackers to run (default: all)"
    )
    bench.add_argument(
        "--out",
        type=Path,
        default=Path("results/bench_trackers"),
        help="output folder (default: results/bench_trackers)",
    )
    bench.set_defaults(func=run_bench)


def tracker_for(
    name: str,
    detectors: tuple[Detector, Detector | None] | None,
    size: tuple[int, int],
    *,
    kgain: float = DEFAULT_KGAIN,
    reacquire: bool = False,
) -> Tracker:
    """Tracker ``name`` for frames of ``size`` (w, h); BP trackers at a reduced resolution get
    search windows scaled like the frames."""
    if detectors is None or name not in BP_TRACKERS:
        return make_tracker(name)
    detector, native = detectors
    scale = (
        (1.0, 1.0)
        if detector.resolution is None
        else (detector.resolution[0] / size[0], detector.resolution[1] / size[1])
    )
    return make_tracker(name, detector, kgain=kgain, reacquire=reacquire, crop_detector=native, crop_scale=scale)


def load_detectors(program: str, resolution: tuple[int, int] | None = None) -> tuple[Detector, Detector | None]:
    """The frame detector (at ``resolution``, default the program's) and, when that is not the
    frame's own size, a native-size one for search windows."""
    detector = resolve_detector(program, resolution=resolution or PROGRAM_RESOLUTION)
    return detector, None if detector.resolution is None else resolve_detector(program, resolution=None)


def taught_tracker(name: str, model: TaughtModel, args) -> Tracker:
    """A BP tracker ``name`` running ``model`` with the CLI's overrides (``--combination`` ...)."""
    if name not in BP_TRACKERS:
        raise DataError(f"a taught model drives the BP trackers ({', '.join(BP_TRACKERS)}), not {name!r}")
    if args.reacquire:
        raise DataError("a taught model re-acquires by itself (whole-frame search); drop --reacquire")
    overrides = with_settings(
        model,
        combination=args.combination,
        gate=False if args.no_gate else None,
        update=False if args.no_update else None,
    )
    return make_tracker(name, kgain=args.kgain, attention=Attention(model, **overrides))


def run_track(args) -> int:
    """``brainprog track``."""
    source = open_video(args.video, masks=args.masks, boxes=args.boxes, on_error=args.on_error)
    if args.model is not None:
        if args.program != "itti":
            raise DataError("give either --model or --program, not both")
        model = load_model(args.model)
        tracker = taught_tracker(args.tracker, model, args)
        detectors = None
    else:
        detectors = load_detectors(args.program, args.resolution) if args.tracker in BP_TRACKERS else None
        tracker = tracker_for(args.tracker, detectors, source.size, kgain=args.kgain, reacquire=args.reacquire)
    out = args.out or Path("results") / "tracks" / f"{source.name}_{args.tracker}"
    scores, summary = track_and_write(tracker, source, out, start_frame=args.start_frame)
    is_bp = args.tracker in BP_TRACKERS
    summary = {
        "sequence": source.name,
        "video": str(source.path),
        "tracker": args.tracker,
        "program": args.program if is_bp and args.model is None else None,
        "model": str(model_path(args.model)) if args.model is not None else None,
        "combination": tracker.attention.combination.mode if args.model is not None else None,
        "kgain": args.kgain if args.tracker == "closed" else None,
        "reacquire": args.reacquire if is_bp else None,
        "resolution": list(detectors[0].resolution) if detectors and detectors[0].resolution else None,
        **summary,
    }
    write_summary(summary, scores, out, size=source.size, extra_json=args.json)
    print(format_summary(summary))
    print(
        f"  wrote {out}/ (frames.csv, summary.json, trajectory.png, errors.png, "
        f"precision.png, annotated.mp4, strip.png)"
    )
    return 0


def track_and_write(tracker: Tracker, source: VideoSource, out: Path, *, start_frame: int = 0):
    """Track and score ``source`` from ``start_frame``, writing the annotated video and strip into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    frames = max(1, len(source) - start_frame)
    video = AnnotatedVideo(out / "annotated.mp4", out / "strip.png", size=source.size, frames=frames)
    try:
        return evaluate(tracker, source, video=video, start_frame=start_frame)
    finally:
        video.close()


def write_summary(summary: dict, scores, out: Path, *, size: tuple[int, int], extra_json: Path | None = None) -> None:
    """frames.csv, summary.json (and ``extra_json``) and the plots of one tracked sequence (frames of ``size``)."""
    write_frames_csv(scores, out / "frames.csv")
    write_json(summary, out / "summary.json")
    if extra_json is not None:
        extra_json.parent.mkdir(parents=True, exist_ok=True)
        write_json(summary, extra_json)
    title = f"{summary['sequence']} · {summary['tracker']}"
    plot_trajectory(scores, out / "trajectory.png", title=title, size=size)
    plot_errors(scores, out / "errors.png", title=title)
    plot_precision(summary, out / "precision.png", title=title)


def fmt(value, digits: int = 3) -> str:
    """A number for tables: '–' for None, ints as they are, floats with ``digits`` decimals."""
    if value is None:
        return "–"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}f}"


def format_summary(summary: dict) -> str:
    """A short, readable summary of one tracking run."""
    who = summary["tracker"] + (f" (program {summary['program']})" if summary.get("program") else "")
    head = (
        f"{summary['sequence']} · {who}: {summary['frames']} frames "
        f"({summary['scored_frames']} scored, {summary['skipped']} skipped), "
        f"{fmt(summary['fps'], 1)} fps"
    )
    body = (
        f"  precision@20px {fmt(summary['precision_20px'])}  "
        f"inside {fmt(summary['inside_rate'])}  "
        f"success {fmt(summary['success_rate'])} (AUC {fmt(summary['success_auc'])})  "
        f"mean error {fmt(summary['mean_center_error_px'], 1)} px  "
        f"mean F {fmt(summary['mean_f'])}  J {fmt(summary['davis_j'])}  "
        f"lost {summary['lost_frames']}"
    )
    return head + "\n" + body


def run_bench(args) -> int:
    """``brainprog bench-trackers``."""
    sequences: list[VideoSource] = [open_video(p, on_error=args.on_error) for p in find_sequences(args.videos)]
    needs_detector = any(name in BP_TRACKERS for name in args.trackers)
    detectors = load_detectors(args.program, args.resolution) if needs_detector else None
    rows = []
    for source in sequences:
        for name in args.trackers:
            tracker = tracker_for(name, detectors, source.size, kgain=args.kgain, reacquire=args.reacquire)
            _, summary = evaluate(tracker, source, start_frame=args.start_frame)
            rows.append({"sequence": source.name, "tracker": name, **{key: summary[key] for key in TABLE_COLUMNS}})
            print(
                f"{source.name:28s} {name:7s} precision@20px {fmt(summary['precision_20px'])}"
                f"  success {fmt(summary['success_rate'])}  fps {fmt(summary['fps'], 1)}"
            )
    means = [mean_row(name, [r for r in rows if r["tracker"] == name]) for name in args.trackers]
    args.out.mkdir(parents=True, exist_ok=True)
    write_table_csv(args.out / "trackers.csv", rows)
    write_table_csv(args.out / "trackers_summary.csv", means)
    settings = (
        f"program `{args.program}`, kGain {args.kgain}, reacquire {args.reacquire}, "
        f"resolution {'x'.join(map(str, args.resolution)) if args.resolution else 'default'}, "
        f"scored from frame {args.start_frame}"
    )
    (args.out / "trackers.md").write_text(
        f"# Trackers on {args.videos}\n\n{settings}.\n\n## Means over {len(sequences)} "
        f"sequences\n\n{markdown_table(means)}\n## Per sequence\n\n{markdown_table(rows)}"
    )
    print()
    print(markdown_table(means), end="")
    print(f"wrote {args.out / 'trackers.csv'} (per sequence), trackers_summary.csv (means) and trackers.md")
    return 0


def write_table_csv(path: Path, rows: list[dict]) -> None:
    """Rows of (sequence, tracker, TABLE_COLUMNS...) as CSV, None as an empty cell."""
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=("sequence", "tracker") + TABLE_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})


def mean_row(name: str, rows: list[dict]) -> dict:
    """The 'mean' row of one tracker over its per-sequence rows (None-valued cells skipped)."""
    mean = {"sequence": "mean", "tracker": name}
    for key in TABLE_COLUMNS:
        values = [r[key] for r in rows if r[key] is not None]
        mean[key] = sum(values) / len(values) if values else None
    return mean


def markdown_table(rows: list[dict]) -> str:
    """Rows of (sequence, tracker, TABLE_COLUMNS...) as a Markdown table."""
    header = ("sequence", "tracker") + TABLE_COLUMNS
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [row["sequence"], row["tracker"]] + [
            fmt(row[key], 0 if key == "frames" else (1 if key in ("fps", "mean_center_error_px") else 3))
            for key in TABLE_COLUMNS
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
