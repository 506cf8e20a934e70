"""``brainprog teach``: learn a sequence-specific model from a few annotated frames (or one drawn box),
then track the rest."""

from __future__ import annotations

import argparse
from pathlib import Path

from brainprog.cli.options import (
    add_json,
    human_output,
    parse_out,
    parse_positive,
    parse_unit_interval,
    write_json_output,
)
from brainprog.cli.track import add_field_options, add_model_options, field_params
from brainprog.tracking.registry import BP_TRACKERS, DEFAULT_KGAIN

__all__ = ["DEFAULT_BUDGET", "COLOUR_SPACES", "MAX_BINS", "MASK_METHODS", "OBJECTIVES", "register", "run"]

DEFAULT_BUDGET = 10.0
"""Seconds of evolution ``teach`` gives both programs together (:data:`brainprog.protocol.teaching.DEFAULT_BUDGET`)."""
COLOUR_SPACES = ("hsv", "c1c2c3")
"""The appearance model's colour spaces (:data:`brainprog.tracking.appearance.COLOUR_SPACES`), HSV the default."""
MAX_BINS = 64
"""Most histogram bins per channel (:data:`brainprog.tracking.appearance.MAX_BINS`)."""
MASK_METHODS = ("grabcut", "ellipse", "box")
"""``--mask-from``: :data:`brainprog.tracking.box_masks.MASK_METHODS`."""

OBJECTIVES = ("f", "f,ms")
"""``--objectives``: the ``gp.objectives`` of both evolutions."""


def _frames(text: str) -> tuple[int, ...]:
    from brainprog.protocol.teaching import parse_frames

    try:
        return parse_frames(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _generations(text: str) -> int:
    from brainprog.safety import MAX_GENERATIONS

    if not text.isdigit() or not 1 <= int(text) <= MAX_GENERATIONS:
        raise argparse.ArgumentTypeError(f"generations must be an integer in [1, {MAX_GENERATIONS}], got {text!r}")
    return int(text)


def _frames_ahead(text: str) -> int:
    if not text.isdigit() or not 0 <= int(text) <= 1000:
        raise argparse.ArgumentTypeError(f"self-training looks 0 to 1000 frames ahead, got {text!r}")
    return int(text)


def _bins(text: str) -> int:
    if not text.isdigit() or not 2 <= int(text) <= MAX_BINS:
        raise argparse.ArgumentTypeError(f"bins must be an integer in [2, {MAX_BINS}], got {text!r}")
    return int(text)


def register(subparsers) -> None:
    """Add the ``teach`` verb."""
    parser = subparsers.add_parser(
        "teach",
        help="teach a model on a few annotated frames of a video (or one drawn box), then track and score the rest",
        description="Evolve sequence-specific programs (with and without the Iap appearance terminal) on the "
        "teaching frames, fit the appearance model on them, write the model, then track the rest of the video "
        "and score only the frames after the last teaching frame. The teaching frames are taught from the "
        "video's masks, or from boxes drawn on them (--box, --boxes), whose masks are estimated (--mask-from).",
    )
    parser.add_argument("--video", required=True, type=Path, help="DAVIS or OTB folder, frame folder or video file")
    parser.add_argument("--masks", type=Path, help="mask folder for a video file or frame folder")
    parser.add_argument("--box", help="one drawn box X,Y,W,H on the teaching frame (--frame)")
    parser.add_argument("--frame", type=int, help="with --box: the frame it is drawn on (default 0)")
    parser.add_argument(
        "--boxes",
        type=Path,
        help="drawn boxes of the --frames: an OTB groundtruth_rect.txt (line i: frame i) or a CSV frame,x,y,w,h",
    )
    parser.add_argument(
        "--frames", type=_frames, help="teaching frames, e.g. 0-9 or 0,4,9 (with --box: the one --frame)"
    )
    parser.add_argument(
        "--mask-from",
        choices=MASK_METHODS,
        default=MASK_METHODS[0],
        help="how a drawn box's mask is estimated (default grabcut)",
    )
    parser.add_argument("--out", required=True, type=parse_out, help="output folder (model, programs, tracking)")
    parser.add_argument(
        "--budget-seconds",
        type=parse_positive,
        default=DEFAULT_BUDGET,
        help=f"seconds of evolution, both programs together (default {DEFAULT_BUDGET:g})",
    )
    parser.add_argument(
        "--generations",
        type=_generations,
        help="generations of each evolution instead of --budget-seconds: the same model for the same seed on any "
        "machine (the seconds' budget depends on the load)",
    )
    parser.add_argument("--seed", type=int, help="random seed (drawn and recorded when absent)")
    parser.add_argument(
        "--from",
        dest="start",
        type=Path,
        help="warm-start both evolutions from this program file; a committee's members all seed generation 0 "
        "(their trees; not their skeleton settings, rule or weights)",
    )
    parser.add_argument("--jobs", type=int, default=2, help="worker processes for evolution (default 2)")
    parser.add_argument(
        "--space", choices=COLOUR_SPACES, default=COLOUR_SPACES[0], help="appearance colour space (default hsv)"
    )
    parser.add_argument("--bins", type=_bins, default=16, help="histogram bins per channel (default 16)")
    parser.add_argument("--tracker", choices=BP_TRACKERS, default="open", help="position filter (default open)")
    parser.add_argument("--kgain", type=parse_unit_interval, default=DEFAULT_KGAIN, help="kGain of the closed loop")
    parser.add_argument(
        "--objectives",
        choices=OBJECTIVES,
        default=OBJECTIVES[0],
        help="f: training F alone (default); f,ms: also the predicted ms per frame (NSGA-II), and write each "
        "evolution's Pareto front (front/, front.csv, cost_model.json)",
    )
    add_model_options(parser)
    add_field_options(parser)
    parser.add_argument(
        "--no-video", action="store_true", help="write no annotated video and strip (most of tracking's time)"
    )
    parser.add_argument(
        "--plots",
        action="store_true",
        help="also draw the trajectory, error, precision and success plots "
        "(brainprog report draws them from the folder)",
    )
    parser.add_argument(
        "--self-train",
        type=_frames_ahead,
        metavar="N",
        help="self-training: track N frames ahead, then teach again with every third of them whose region the "
        "taught appearance supports (the tracker's region as its mask; no truth read); the seconds' budget is "
        "shared by the two passes; 0 teaches once (default: 15 when one frame teaches, else 0)",
    )
    parser.add_argument(
        "--no-references",
        action="store_true",
        help="do not score the references (CSRT, KCF, MIL, the frozen box, the frame centre, the oracles)",
    )
    add_json(parser)
    parser.set_defaults(func=run, reacquire=False)


def run(args) -> int:
    """``brainprog teach``."""
    from brainprog.datasets.videos import open_video
    from brainprog.protocol.teach_video import TeachConfig, teach_video, teaching_request, warm_start

    frames, boxes = teaching_request(
        frames=args.frames, box=args.box, frame=args.frame, boxes=args.boxes, option_prefix="--"
    )
    attention = {"neural_field": field_params(args)}
    attention |= {} if args.frame_resize is None else {"resize": args.frame_resize}
    if args.no_gate or args.no_update:
        from brainprog.tracking.attention import Gate, Localisation

        attention |= {"gate": Gate(enabled=False)} if args.no_gate else {}
        attention |= {"localisation": Localisation(update=False)} if args.no_update else {}
    config = TeachConfig(
        frames=frames,
        boxes=boxes,
        mask_method=args.mask_from,
        budget_seconds=args.budget_seconds,
        generations=args.generations,
        seed=args.seed,
        jobs=args.jobs,
        start=() if args.start is None else warm_start(args.start),
        space=args.space,
        bins=args.bins,
        combination=args.combination or "ensemble",
        objectives=tuple(args.objectives.split(",")),
        tracker=args.tracker,
        kgain=args.kgain,
        attention=attention,
        references=not args.no_references,
        video=not args.no_video,
        plots=args.plots,
        self_train=args.self_train,
    )
    source = open_video(args.video, masks=args.masks)
    summary = teach_video(source, config, out=args.out, report=human_output(args))
    write_json_output(args.json, summary)
    return 0
