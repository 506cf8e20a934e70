"""``brainprog fixations``: the saccadic scanpath of a program over a video (papers/002 Eq. 1 and 7)."""

from __future__ import annotations

import argparse
import io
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

CSV_COLUMNS = ("frame", "order", "x", "y", "saliency", "p_fix", "inside")
"""The columns of ``fixations.csv``: one row per fixation (``inside`` empty without ground truth)."""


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
    import csv
    import time

    import numpy as np

    from brainprog.datasets.readers import write_png
    from brainprog.datasets.videos import open_video
    from brainprog.errors import ConfigError
    from brainprog.provenance import versions
    from brainprog.records import write_json
    from brainprog.safety import output_folder, write_atomic
    from brainprog.tracking.detectors import PROGRAM_RESOLUTION, resolve_detector
    from brainprog.tracking.fixations import IORParams, scanpath
    from brainprog.tracking.rendering import FIXATION_LEGEND, OverlayVideo, draw_fixations, with_legend
    from brainprog.tracking.scoring import inside

    given = {"sigma": args.ior_sigma, "decay": args.ior_decay}
    try:
        params = IORParams(**{key: value for key, value in given.items() if value is not None})
    except ValueError as exc:
        raise ConfigError(f"--ior-sigma/--ior-decay: {exc}") from None
    source = open_video(args.video, on_error=on_error(args))
    detector = resolve_detector(args.program, resolution=args.resolution or PROGRAM_RESOLUTION)
    out = output_folder(args.out or default_out("fixations", source.name))
    check_json_destination(args.json)
    frame_shape = (source.size[1], source.size[0])
    rng = np.random.default_rng(args.seed) if args.sample else None
    frames, seconds = [], []

    def saliency_maps():
        for frame in source:
            began = time.perf_counter()
            found = detector.detect(frame.rgb)
            seconds.append(time.perf_counter() - began)
            frames.append(frame)
            yield found.saliency

    video = OverlayVideo(out / "overlay", size=source.size, legend=FIXATION_LEGEND)
    rows, path, last = [], [], None
    try:
        for fixations, ior in scanpath(
            saliency_maps(), params=params, per_map=args.per_frame, frame_shape=frame_shape, rng=rng
        ):
            frame = frames[-1]
            has_truth = frame.truth.mask is not None or frame.truth.box is not None
            for order, fixation in enumerate(fixations):
                hit = inside(fixation.position, frame.truth) if has_truth else None
                x, y = fixation.position
                rows.append(
                    (frame.index, order, round(x, 2), round(y, 2), fixation.saliency, fixation.probability, hit)
                )
                path.append(fixation.position)
            video.add(draw_fixations(frame.rgb, path[-10 * args.per_frame :], ior=ior.values, truth=frame.truth.mask))
            last = frame
            frames.clear()
    finally:
        video.close()
    table = io.StringIO(newline="")
    writer = csv.writer(table)
    writer.writerow(CSV_COLUMNS)
    writer.writerows(
        ["" if value is None else int(value) if isinstance(value, bool) else value for value in row] for row in rows
    )
    write_atomic(out / "fixations.csv", table.getvalue())
    if last is not None:
        picture = with_legend(draw_fixations(last.rgb, path, truth=last.truth.mask), FIXATION_LEGEND[:3])
        write_png(out / "scanpath.png", picture)
    scored = [row[-1] for row in rows if row[-1] is not None]
    steps = [float(np.hypot(b[0] - a[0], b[1] - a[1])) for a, b in zip(path, path[1:])]
    summary = {
        "sequence": source.name,
        "video": str(source.path),
        "program": args.program,
        "resolution": None if detector.resolution is None else list(detector.resolution),
        "per_frame": args.per_frame,
        "ior": {"sigma": params.sigma, "decay": params.decay},
        "sampled": args.sample,
        "seed": args.seed if args.sample else None,
        "frames": len(seconds),
        "fixations": len(rows),
        "inside_rate": sum(scored) / len(scored) if scored else None,
        "mean_saccade_px": float(np.mean(steps)) if steps else None,
        "detector_ms_per_frame": 1000 * float(np.mean(seconds)) if seconds else None,
        "video_codec": video.codec,
        "versions": versions(),
    }
    write_json(out / "summary.json", summary)
    report = human_output(args)
    rate = "–" if summary["inside_rate"] is None else f"{summary['inside_rate']:.3f}"
    print(
        f"{source.name} · {args.program}: {summary['fixations']} fixations on {summary['frames']} frames, "
        f"inside the object {rate}, mean saccade {summary['mean_saccade_px'] or 0:.1f} px",
        file=report,
    )
    print(f"  wrote {out}/ (fixations.csv, summary.json, scanpath.png, {video.path.name})", file=report)
    write_json_output(args.json, summary)
    return 0
