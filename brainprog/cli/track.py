"""``brainprog track``: follow the object of one video and score it against its ground truth."""

from __future__ import annotations

import argparse
from pathlib import Path

from brainprog.cli.options import (
    STDOUT,
    add_json,
    add_program,
    add_resolution,
    add_skip_bad,
    check_json_destination,
    default_out,
    human_output,
    on_error,
    parse_out,
    parse_positive,
    parse_unit_interval,
    write_json_output,
)
from brainprog.safety import STALL_SECONDS
from brainprog.tracking.registry import DEFAULT_KGAIN, TRACKERS

__all__ = [
    "add_tracking_options",
    "add_field_options",
    "field_params",
    "parse_start_frame",
    "add_model_options",
    "register",
    "run",
    "parse_count",
    "chosen",
    "RECORDED_ONLY",
    "run_live",
]


def add_tracking_options(parser: argparse.ArgumentParser) -> None:
    """The detector and filter options shared by ``track`` and ``bench-trackers``."""
    add_program(parser)
    parser.add_argument(
        "--kgain",
        type=parse_unit_interval,
        default=DEFAULT_KGAIN,
        help=f"kGain of the closed-loop filter, in [0, 1] (default {DEFAULT_KGAIN})",
    )
    parser.add_argument(
        "--reacquire",
        action="store_true",
        help="BP trackers: window search then saccades with inhibition of return when the detection jumps or collapses",
    )
    add_field_options(parser)
    add_resolution(parser)
    add_skip_bad(parser)
    add_json(parser)
    parser.add_argument(
        "--start-frame",
        type=parse_start_frame,
        default=0,
        metavar="N",
        help="score from frame N for every tracker; trackers that take a box (OpenCV's, taught models) "
        "are given frame N-1's ground-truth box (default 0)",
    )


def add_field_options(parser: argparse.ArgumentParser) -> None:
    """``--field`` and its parameters: a dynamic neural field between saliency map and proto-object."""
    parser.add_argument(
        "--field",
        action="store_true",
        help="BP trackers and taught models: filter the saliency map in time with a dynamic neural field "
        "(Amari; papers/000) before the object is sought (off by default: it did not help on DAVIS)",
    )
    for option, unit in (
        ("--field-tau", "time constant in frames"),
        ("--field-excite-sigma", "excitatory width of the Mexican hat, as a share of the map's width"),
        ("--field-inhibit-sigma", "inhibitory width of the Mexican hat, as a share of the map's width"),
    ):
        parser.add_argument(option, type=float, default=None, help=f"with --field: the field's {unit}")


def field_params(args):
    """The :class:`~brainprog.tracking.field.FieldParams` of ``--field ...``, or None without ``--field``."""
    from brainprog.errors import ConfigError
    from brainprog.tracking.field import FieldParams

    given = {"tau": args.field_tau, "excite_sigma": args.field_excite_sigma, "inhibit_sigma": args.field_inhibit_sigma}
    given = {key: value for key, value in given.items() if value is not None}
    if not args.field:
        if given:
            raise ConfigError(f"--field-{sorted(given)[0].replace('_', '-')} needs --field")
        return None
    try:
        return FieldParams(**given)
    except ValueError as exc:
        raise ConfigError(f"--field: {exc}") from None


def parse_start_frame(text: str) -> int:
    """argparse type: a frame index >= 0."""
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"start frame must be an integer >= 0, got {text!r}")
    return int(text)


def add_model_options(parser: argparse.ArgumentParser) -> None:
    """``--model`` and its overrides ``--combination``, ``--no-gate``, ``--no-update`` and ``--frame-resize``."""
    parser.add_argument(
        "--model", type=Path, help="a taught model (brainprog teach's folder or its model.json) instead of --program"
    )
    parser.add_argument(
        "--combination",
        metavar="bu|td|fixed|dynamic|product|evolved|ensemble",
        help="taught model: how bottom-up and top-down maps combine (default: the model's)",
    )
    parser.add_argument(
        "--no-gate", action="store_true", help="taught model: search the whole frame every frame (no gating)"
    )
    parser.add_argument(
        "--no-update", action="store_true", help="taught model: do not update the appearance model online"
    )
    parser.add_argument(
        "--frame-resize",
        metavar="area|linear",
        help="taught model: how each frame is brought to the model's resolution: area (default) or linear, "
        "cheaper and not exact (other maps; docs/concepts/speed.md says by how much)",
    )


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "track",
        help="track the object of a video and score it, or follow it on a live stream",
        description="Track an object through a video (DAVIS or OTB folder, or a video file) "
        "and write per-frame CSV, JSON summary and an annotated video (H.264 .mp4 or VP8 .webm, "
        "whichever the installed OpenCV can write). With --source, follow it on a live stream instead "
        "(a camera, a stream URL or a video file played at its own frame rate): one JSON line per processed "
        "frame on standard output, frames that arrive while the previous one is processed dropped and "
        "counted, a summary on standard error.",
    )
    add_tracking_options(parser)
    add_model_options(parser)
    given = parser.add_mutually_exclusive_group(required=True)
    given.add_argument(
        "--video",
        type=Path,
        help="DAVIS folder (frames/ + masks/), OTB folder (img/ + groundtruth_rect.txt), frame folder or video file",
    )
    given.add_argument(
        "--source",
        metavar="SPEC",
        help="a live source: a camera index (0), a stream URL (rtsp://, http://) or a video file played in real "
        "time; prints one JSON line per processed frame (frame, captured, latency_ms, step_ms, point, box, lost, "
        "dropped)",
    )
    parser.add_argument("--masks", type=Path, help="mask folder for a video file or frame folder")
    parser.add_argument("--boxes", type=Path, help="CSV of boxes (frame,x,y,w,h) for a video file")
    parser.add_argument(
        "--box",
        help="a drawn start box X,Y,W,H on frame --start-frame - 1 (or 0) for the trackers that take one "
        "(default: that frame's truth box; with --source, on the first processed frame, for OpenCV's trackers)",
    )
    parser.add_argument(
        "--no-video", action="store_true", help="write no annotated video and strip (most of a run's time)"
    )
    parser.add_argument(
        "--plots",
        action="store_true",
        help="also draw the trajectory, error, precision and success plots "
        "(brainprog report draws them from the folder)",
    )
    parser.add_argument(
        "--tracker",
        choices=tuple(TRACKERS),
        default=None,
        help="tracker (default: closed; with --model, open, as teach tracks)",
    )
    parser.add_argument(
        "--out",
        type=parse_out,
        help="output folder (default: results/tracks/<sequence>_<tracker> in the working directory)",
    )
    parser.add_argument(
        "--max-frames", type=parse_count, metavar="N", help="with --source: stop after N processed frames"
    )
    parser.add_argument("--duration", type=parse_positive, metavar="SECONDS", help="with --source: stop after SECONDS")
    parser.add_argument(
        "--timeout",
        type=parse_positive,
        metavar="SECONDS",
        help=f"with --source: a stream that gives no frame for SECONDS has stalled (default {STALL_SECONDS:g})",
    )
    parser.set_defaults(func=run)


def parse_count(text: str) -> int:
    """argparse type: an integer >= 1."""
    if not text.strip().isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text[:40]!r}")
    return int(text)


def chosen(args, size: tuple[int, int]):
    """:func:`~brainprog.tracking.trackers.chosen_tracker` of the options, for frames of ``size``."""
    from brainprog.errors import ConfigError
    from brainprog.tracking.trackers import chosen_tracker

    if args.model is not None and args.program != "itti":
        raise ConfigError("give either --model or --program, not both")
    return chosen_tracker(
        args.tracker,
        size,
        program=args.program,
        model=args.model,
        kgain=args.kgain,
        reacquire=args.reacquire,
        neural_field=field_params(args),
        resolution=args.resolution,
        combination=args.combination,
        gate=False if args.no_gate else None,
        update=False if args.no_update else None,
        frame_resize=args.frame_resize,
    )


def run(args) -> int:
    from brainprog.datasets.videos import box_in_frame, drawn_box, open_video
    from brainprog.errors import ConfigError
    from brainprog.safety import output_folder
    from brainprog.tracking.runner import check_start_frame, output_files, track_to_folder
    from brainprog.tracking.tables import format_summary

    if args.source is not None:
        return run_live(args)
    for option in ("max_frames", "duration", "timeout"):
        if getattr(args, option) is not None:
            raise ConfigError(f"--{option.replace('_', '-')} applies to a live --source, not to --video")
    source = open_video(args.video, masks=args.masks, boxes=args.boxes, on_error=on_error(args))
    check_start_frame(source, args.start_frame, option="--start-frame")
    box = None if args.box is None else box_in_frame(drawn_box(args.box, where="--box"), source.size, where="--box")
    tracker, settings = chosen(args, source.size)
    out = output_folder(args.out or default_out("tracks", f"{source.name}_{settings['tracker']}"))
    check_json_destination(args.json)
    _, summary = track_to_folder(
        tracker,
        source,
        out,
        settings=settings,
        start_frame=args.start_frame,
        start_box=box,
        video=not args.no_video,
        plots=args.plots,
    )
    report = human_output(args)
    print(format_summary(summary), file=report)
    print(f"  wrote {out}/ ({', '.join(output_files(video=not args.no_video, plots=args.plots))})", file=report)
    write_json_output(args.json, summary)
    return 0


RECORDED_ONLY = {
    "masks": "--masks",
    "boxes": "--boxes",
    "out": "--out",
    "no_video": "--no-video",
    "plots": "--plots",
    "start_frame": "--start-frame",
    "skip_bad": "--skip-bad",
}
"""The options of a recorded video that a live source has no use for."""


def run_live(args) -> int:
    """``track --source SPEC``: one JSON line per processed frame on standard output, the summary on standard error."""
    import json
    import sys

    from brainprog.datasets.streams import open_stream
    from brainprog.datasets.videos import box_in_frame, drawn_box
    from brainprog.errors import ConfigError
    from brainprog.tracking.live import LiveTracking, summary_line

    for option, flag in RECORDED_ONLY.items():
        if getattr(args, option):
            raise ConfigError(f"{flag} applies to a recorded --video, not to a live --source")
    if args.json == STDOUT:
        raise ConfigError("--json -: standard output carries the per-frame lines with --source; give a file")
    check_json_destination(args.json)
    source = open_stream(args.source, timeout=STALL_SECONDS if args.timeout is None else args.timeout)
    box = None if args.box is None else box_in_frame(drawn_box(args.box, where="--box"), source.size, where="--box")
    tracker, _ = chosen(args, source.size)
    if tracker.needs_initial_box and box is None:
        raise ConfigError(f"--tracker {args.tracker} needs a start box on a live stream: give --box X,Y,W,H")
    live = LiveTracking(tracker, source, start_box=box, max_frames=args.max_frames, duration=args.duration)
    steps = iter(live)
    try:
        for step in steps:
            print(json.dumps(step.as_json()), flush=True)
    except KeyboardInterrupt:
        steps.close()
        print(summary_line(live.summary()), file=sys.stderr)
        write_json_output(args.json, live.summary())
        print("brainprog: interrupted", file=sys.stderr)
        return 130
    print(summary_line(live.summary()), file=sys.stderr)
    write_json_output(args.json, live.summary())
    return 0
