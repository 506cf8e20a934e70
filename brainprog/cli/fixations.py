"""``brainprog fixations``: the saccadic scanpath of a program over a video (papers/002 Eq. 1 and 7)."""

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
    parse_seed,
    parse_unit_interval,
    write_json_output,
)

__all__ = ["parse_per_frame", "register", "run"]


def parse_per_frame(text: str) -> int:
    """argparse type: fixations per frame, 1 to 100."""
    if not text.isdigit() or not 1 <= int(text) <= 100:
        raise argparse.ArgumentTypeError(f"fixations per frame must be an integer in [1, 100], got {text!r}")
    return int(text)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "fixations",
        help="the fixation sequence of a program over a video, with inhibition of return",
        description="Run a program on every frame of a video and make saccades: each fixation is the mode "
        "of P_fix ∝ |S|·(1 − IOR) (papers/002 Eq. 1 and 7; with --sample, a draw from it), and the "
        "inhibition-of-return map is reinforced at each fixation and decays every frame. Writes "
        "fixations.csv, summary.json, scanpath.png (the path over the last frame) and an overlay video.",
    )
    add_program(parser)
    parser.add_argument("--video", required=True, type=Path, help="DAVIS or OTB folder, frame folder or video file")
    parser.add_argument("--out", type=parse_out, help="output folder (default: results/fixations/<sequence>)")
    parser.add_argument(
        "--per-frame", type=parse_per_frame, default=1, metavar="N", help="fixations per frame (default 1)"
    )
    parser.add_argument(
        "--ior-sigma",
        type=parse_unit_interval,
        default=None,
        help="width of the IOR Gaussian raised at a fixation, as a share of the frame width (default 0.05)",
    )
    parser.add_argument(
        "--ior-decay", type=parse_unit_interval, default=None, help="IOR decay factor per frame (default 0.8)"
    )
    parser.add_argument("--sample", action="store_true", help="draw each fixation from P_fix instead of its mode")
    parser.add_argument("--seed", type=parse_seed, default=0, help="seed of --sample (default 0)")
    add_resolution(parser)
    add_skip_bad(parser)
    add_json(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    from brainprog.datasets.videos import open_video
    from brainprog.errors import ConfigError
    from brainprog.safety import output_folder
    from brainprog.tracking.detectors import PROGRAM_RESOLUTION, resolve_detector
    from brainprog.tracking.fixations import IORParams
    from brainprog.tracking.runner import fixations_to_folder

    given = {"sigma": args.ior_sigma, "decay": args.ior_decay}
    try:
        params = IORParams(**{key: value for key, value in given.items() if value is not None})
    except ValueError as exc:
        raise ConfigError(f"--ior-sigma/--ior-decay: {exc}") from None
    source = open_video(args.video, on_error=on_error(args))
    detector = resolve_detector(args.program, resolution=args.resolution or PROGRAM_RESOLUTION)
    out = output_folder(args.out or default_out("fixations", source.name))
    check_json_destination(args.json)
    summary, files = fixations_to_folder(
        source,
        detector,
        out,
        params=params,
        per_frame=args.per_frame,
        seed=args.seed if args.sample else None,
        program=args.program,
    )
    report = human_output(args)
    rate = "–" if summary["inside_rate"] is None else f"{summary['inside_rate']:.3f}"
    print(
        f"{source.name} · {args.program}: {summary['fixations']} fixations on {summary['frames']} frames, "
        f"inside the object {rate}, mean saccade {summary['mean_saccade_px'] or 0:.1f} px",
        file=report,
    )
    print(f"  wrote {out}/ ({', '.join(files)})", file=report)
    write_json_output(args.json, summary)
    return 0
