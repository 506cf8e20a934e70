"""``brainprog track``: follow the object of one video and score it against its ground truth."""

from __future__ import annotations

import argparse
from pathlib import Path

from brainprog.cli.options import (
    add_json,
    add_program,
    add_resolution,
    add_skip_bad,
    check_json_destination,
    default_out,
    human_output,
    on_error,
    parse_out,
    parse_unit_interval,
    write_json_output,
)
from brainprog.tracking.registry import DEFAULT_KGAIN, TRACKERS

__all__ = [
    "add_tracking_options",
    "add_field_options",
    "field_params",
    "parse_start_frame",
    "add_model_options",
    "register",
    "run",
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
    """``--model`` and its overrides ``--combination``, ``--no-gate`` and ``--no-update``."""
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


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "track",
        help="track the object of a video and score it against its ground truth",
        description="Track an object through a video (DAVIS or OTB folder, or a video file) "
        "and write per-frame CSV, JSON summary, plots and an annotated video (H.264 .mp4 or VP8 .webm, "
        "whichever the installed OpenCV can write).",
    )
    add_tracking_options(parser)
    add_model_options(parser)
    parser.add_argument(
        "--video",
        required=True,
        type=Path,
        help="DAVIS folder (frames/ + masks/), OTB folder (img/ + groundtruth_rect.txt), frame folder or video file",
    )
    parser.add_argument("--masks", type=Path, help="mask folder for a video file or frame folder")
    parser.add_argument("--boxes", type=Path, help="CSV of boxes (frame,x,y,w,h) for a video file")
    parser.add_argument(
        "--box",
        help="a drawn start box X,Y,W,H on frame --start-frame - 1 (or 0) for the trackers that take one "
        "(default: that frame's truth box)",
    )
    parser.add_argument(
        "--no-video", action="store_true", help="write no annotated video and strip (most of a run's time)"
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
    parser.set_defaults(func=run)


def run(args) -> int:
    from brainprog.datasets.videos import box_in_frame, drawn_box, open_video
    from brainprog.errors import ConfigError
    from brainprog.safety import output_folder
    from brainprog.tracking.runner import check_start_frame, output_files, track_to_folder
    from brainprog.tracking.tables import format_summary
    from brainprog.tracking.trackers import chosen_tracker

    if args.model is not None and args.program != "itti":
        raise ConfigError("give either --model or --program, not both")
    source = open_video(args.video, masks=args.masks, boxes=args.boxes, on_error=on_error(args))
    check_start_frame(source, args.start_frame, option="--start-frame")
    box = None if args.box is None else box_in_frame(drawn_box(args.box, where="--box"), source.size, where="--box")
    tracker, settings = chosen_tracker(
        args.tracker,
        source.size,
        program=args.program,
        model=args.model,
        kgain=args.kgain,
        reacquire=args.reacquire,
        neural_field=field_params(args),
        resolution=args.resolution,
        combination=args.combination,
        gate=False if args.no_gate else None,
        update=False if args.no_update else None,
    )
    out = output_folder(args.out or default_out("tracks", f"{source.name}_{settings['tracker']}"))
    check_json_destination(args.json)
    _, summary = track_to_folder(
        tracker, source, out, settings=settings, start_frame=args.start_frame, start_box=box, video=not args.no_video
    )
    report = human_output(args)
    print(format_summary(summary), file=report)
    print(f"  wrote {out}/ ({', '.join(output_files(video=not args.no_video))})", file=report)
    write_json_output(args.json, summary)
    return 0
