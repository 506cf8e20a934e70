"""``brainprog bench-trackers``: every tracker on every sequence of a folder, in one table."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import (
    check_json_destination,
    default_out,
    human_output,
    on_error,
    parse_out,
    write_json_output,
)
from brainprog.cli.track import add_tracking_options, field_params
from brainprog.tracking.registry import TRACKERS

__all__ = ["DEFAULT_TRACKERS", "register", "run"]

DEFAULT_TRACKERS = ("open", "closed", "kalman", "mil", "csrt", "kcf")
"""The trackers ``bench-trackers`` runs unless ``--trackers`` names others."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench-trackers",
        help="run every tracker on every sequence of a folder",
        description="Run trackers on every sequence of a folder; write one table (CSV and "
        "Markdown) with per-tracker means, and each run's summary as runs/SEQUENCE/TRACKER/summary.json "
        "(with its precision and success curves, for brainprog report). Beside the chosen trackers, the "
        "floors (frozen box, frame centre) and the oracles (truth box, truth centroid) are scored on the "
        "same frames, so every metric's floor and ceiling are in the table.",
    )
    add_tracking_options(parser)
    parser.add_argument(
        "--videos", required=True, type=Path, help="folder of sequences (DAVIS/OTB folders or video files)"
    )
    parser.add_argument(
        "--trackers",
        nargs="+",
        choices=tuple(TRACKERS),
        default=list(DEFAULT_TRACKERS),
        help=f"trackers to run (default: {' '.join(DEFAULT_TRACKERS)}; OpenCV's legacy trackers on request)",
    )
    parser.add_argument(
        "--no-references", action="store_true", help="do not score the floors and oracles beside the trackers"
    )
    parser.add_argument(
        "--out",
        type=parse_out,
        default=None,
        help="output folder (default: results/bench_trackers in the working directory)",
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    from brainprog.datasets.readers import find_sequences
    from brainprog.datasets.videos import open_video
    from brainprog.safety import output_folder
    from brainprog.tracking.bench import bench_to_folder
    from brainprog.tracking.detectors import load_detectors
    from brainprog.tracking.registry import BP_TRACKERS

    report = human_output(args)
    check_json_destination(args.json)
    sequences = [open_video(p, on_error=on_error(args)) for p in find_sequences(args.videos)]
    needs_detector = any(name in BP_TRACKERS for name in args.trackers)
    detectors = load_detectors(args.program, args.resolution) if needs_detector else None
    neural_field = field_params(args)
    out = output_folder(args.out or default_out("bench_trackers"))  # only once every input is good
    rows, means = bench_to_folder(
        sequences,
        args.trackers,
        out,
        title=str(args.videos),
        program=args.program,
        detectors=detectors,
        kgain=args.kgain,
        reacquire=args.reacquire,
        neural_field=neural_field,
        resolution=args.resolution,
        start_frame=args.start_frame,
        references=not args.no_references,
        report=report,
    )
    write_json_output(args.json, {"sequences": rows, "means": means})
    return 0
