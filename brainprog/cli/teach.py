"""``brainprog teach``: learn a sequence-specific model from a few annotated frames, then track the rest."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from brainprog.cli.track import (
    add_model_options,
    fmt,
    format_summary,
    parse_kgain,
    taught_tracker,
    track_and_write,
    write_summary,
)
from brainprog.datasets.videos import mask_centroid, open_video
from brainprog.errors import DataError
from brainprog.programs.export import write_all_forms
from brainprog.programs.files import load_program_file
from brainprog.protocol.teaching import DEFAULT_BUDGET, DEFAULT_SPACE, parse_frames, read_teaching_frames, teach
from brainprog.tracking.appearance import COLOUR_SPACES, DEFAULT_BINS, MAX_BINS, save_appearance
from brainprog.tracking.attention import Combination, save_model
from brainprog.tracking.filters import DEFAULT_KGAIN
from brainprog.tracking.scoring import evaluate
from brainprog.tracking.trackers import BP_TRACKERS, FixedPointTracker, make_tracker

REFERENCES = ("csrt", "kcf", "frame centre", "frozen last taught centroid")
"""The trackers ``teach`` scores beside the taught one (unless ``--no-references``)."""


def _frames(text: str) -> tuple[int, ...]:
    try:
        return parse_frames(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _budget(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"budget must be a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"budget must be > 0 seconds, got {text!r}")
    return value


def _bins(text: str) -> int:
    if not text.isdigit() or not 2 <= int(text) <= MAX_BINS:
        raise argparse.ArgumentTypeError(f"bins must be an integer in [2, {MAX_BINS}], got {text!r}")
    return int(text)


def register(subparsers) -> None:
    """Add the ``teach`` verb."""
    parser = subparsers.add_parser(
        "teach",
        help="teach a model on a few annotated frames of a video, then track and score the rest",
        description="Evolve sequence-specific programs (with and without the Iap appearance terminal) on the "
        "annotated teaching frames, fit the appearance model on them, write the model, then track the rest "
        "of the video and score only the frames after the last teaching frame.",
    )
    parser.add_argument("--video", required=True, type=Path, help="DAVIS or OTB folder, frame folder or video file")
    parser.add_argument("--masks", type=Path, help="mask folder for a video file or frame folder")
    parser.add_argument("--boxes", type=Path, help="CSV of boxes (frame,x,y,w,h) for a video file")
    parser.add_argument("--frames", required=True, type=_frames, help="teaching frames, e.g. 0-9 or 0,4,9")
    parser.add_argument("--out", required=True, type=Path, help="output folder (model, programs, tracking)")
    parser.add_argument(
        "--budget-seconds",
        type=_budget,
        default=DEFAULT_BUDGET,
        help=f"seconds of evolution, both programs together (default {DEFAULT_BUDGET:g})",
    )
    parser.add_argument("--seed", type=int, help="random seed (drawn and recorded when absent)")
    parser.add_argument("--from", dest="start", type=Path, help="warm-start evolution from this program file")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes for evolution (default 2)")
    parser.add_argument("--space", choices=COLOUR_SPACES, default=DEFAULT_SPACE, help="appearance colour space")
    parser.add_argument("--bins", type=_bins, default=DEFAULT_BINS, help="histogram bins per channel")
    parser.add_argument("--tracker", choices=BP_TRACKERS, default="open", help="position filter (default open)")
    parser.add_argument("--kgain", type=parse_kgain, default=DEFAULT_KGAIN, help="kGain of the closed loop")
    add_model_options(parser)
    parser.add_argument(
        "--no-references", action="store_true", help="do not score CSRT, KCF, frame centre and frozen centroid"
    )
    parser.set_defaults(func=run, reacquire=False)


def _references(source, start: int) -> list:
    """The reference trackers, scored from ``start`` like the taught one."""
    last = None
    for frame in source:
        if frame.index == start - 1:
            last = frame
            break
    point = mask_centroid(last.truth.mask) if last.truth.mask is not None else last.truth.centre
    width, height = source.size
    return [
        ("csrt", make_tracker("csrt")),
        ("kcf", make_tracker("kcf")),
        ("frame centre", FixedPointTracker("centre", ((width - 1) / 2, (height - 1) / 2))),
        ("frozen last taught centroid", FixedPointTracker("frozen", point)),
    ]


def run(args) -> int:
    """``brainprog teach``."""
    source = open_video(args.video, masks=args.masks, boxes=args.boxes)
    start = args.frames[-1] + 1
    if start >= len(source):
        raise DataError(f"{source.path}: no frame left to track after teaching frame {args.frames[-1]}")
    seed = args.seed if args.seed is not None else int(np.random.SeedSequence().entropy % 2**31)
    program = None if args.start is None else load_program_file(args.start).program
    frames = read_teaching_frames(source, args.frames)
    print(f"teaching on {source.name} frames {args.frames[0]}..{args.frames[-1]} ({len(args.frames)}), seed {seed}")
    began = time.perf_counter()
    model = teach(
        frames,
        budget_seconds=args.budget_seconds,
        seed=seed,
        jobs=args.jobs,
        start=program,
        space=args.space,
        bins=args.bins,
        combination=Combination(mode=args.combination or Combination().mode),
    )
    seconds = time.perf_counter() - began
    model.meta.update({"video": str(source.path), "sequence": source.name, "teach_seconds": seconds})
    args.out.mkdir(parents=True, exist_ok=True)
    for name, label in (("bu", "bottom_up"), ("evolved", "evolved")):
        meta = {"resolution": list(model.resolution), "taught_on": source.name, "teaching_frames": list(args.frames)}
        write_all_forms(args.out / label, model.programs[name], model.params, meta)
    save_appearance(args.out / "appearance.json", model.appearance, meta={"sequence": source.name})
    save_model(args.out / "model.json", model)
    fitness = model.meta["fitness"]
    print(
        f"  taught in {model.meta['teach_seconds']:.1f} s: bottom-up F {fitness['bu']['fitness']:.3f} "
        f"({fitness['bu']['generations']} generations), with Iap F {fitness['evolved']['fitness']:.3f} "
        f"({fitness['evolved']['generations']} generations)"
    )
    tracker = taught_tracker(args.tracker, model, args)
    scores, summary = track_and_write(tracker, source, args.out, start_frame=start)
    summary = {
        "sequence": source.name,
        "video": str(source.path),
        "tracker": args.tracker,
        "model": str(args.out / "model.json"),
        "combination": tracker.attention.combination.mode,
        "teaching_frames": list(args.frames),
        **summary,
    }
    write_summary(summary, scores, args.out, size=source.size)
    print(format_summary(summary))
    if not args.no_references:
        print(f"  references, scored on the same frames (from {start}; box trackers given frame {start - 1}'s box):")
        for label, reference in _references(source, start):
            _, result = evaluate(reference, source, start_frame=start)
            print(
                f"    {label:28s} inside {fmt(result['inside_rate'])}  precision@20px "
                f"{fmt(result['precision_20px'])}  lost {result['lost_frames']}  fps {fmt(result['fps'], 1)}"
            )
    print(
        f"  wrote {args.out}/ (model.json, appearance.json, bottom_up.*, evolved.*, summary.json, frames.csv, "
        "plots, annotated.mp4)"
    )
    return 0
