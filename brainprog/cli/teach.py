"""``brainprog teach``: learn a sequence-specific model from a few annotated frames, then track the rest."""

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
from brainprog.cli.track import add_field_options, add_model_options, taught_tracker
from brainprog.tracking.registry import BP_TRACKERS, DEFAULT_KGAIN

DEFAULT_BUDGET = 10.0
"""Seconds of evolution ``teach`` gives both programs together (:data:`brainprog.protocol.teaching.DEFAULT_BUDGET`)."""
COLOUR_SPACES = ("hsv", "c1c2c3")
"""The appearance model's colour spaces (:data:`brainprog.tracking.appearance.COLOUR_SPACES`), HSV the default."""
MAX_BINS = 64
"""Most histogram bins per channel (:data:`brainprog.tracking.appearance.MAX_BINS`)."""

OBJECTIVES = ("f", "f,ms")
"""``--objectives``: the ``gp.objectives`` of both evolutions."""

REFERENCES = ("csrt", "kcf", "frame centre", "frozen last taught centroid")
"""The trackers ``teach`` scores beside the taught one (unless ``--no-references``)."""


def _frames(text: str) -> tuple[int, ...]:
    from brainprog.protocol.teaching import parse_frames

    try:
        return parse_frames(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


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
    parser.add_argument("--out", required=True, type=parse_out, help="output folder (model, programs, tracking)")
    parser.add_argument(
        "--budget-seconds",
        type=parse_positive,
        default=DEFAULT_BUDGET,
        help=f"seconds of evolution, both programs together (default {DEFAULT_BUDGET:g})",
    )
    parser.add_argument("--seed", type=int, help="random seed (drawn and recorded when absent)")
    parser.add_argument("--from", dest="start", type=Path, help="warm-start evolution from this program file")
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
        "--no-references", action="store_true", help="do not score CSRT, KCF, frame centre and frozen centroid"
    )
    add_json(parser)
    parser.set_defaults(func=run, reacquire=False)


def _references(source, start: int) -> list:
    """The reference trackers, scored from ``start`` like the taught one."""
    from brainprog.geometry import mask_centroid
    from brainprog.tracking.trackers import FixedPointTracker, make_tracker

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


def _write_fronts(out: Path, model, source, start: int, report) -> None:
    """The Pareto fronts of a two-objective teach: every member's three forms in ``out/front/``, and
    ``out/front.csv`` with its training F, its F on the scored frames (from ``start``) and predicted ms."""
    import pandas as pd

    from brainprog.evolution.costs import CostModel, write_cost_model
    from brainprog.evolution.variation import size
    from brainprog.programs.export import write_all_forms
    from brainprog.protocol.results import FRONT_DIR
    from brainprog.protocol.teaching import frames_after, front_members, score_front

    cost_model = CostModel.from_dict(model.meta["cost_model"])
    write_cost_model(out / "cost_model.json", cost_model)
    images, masks = frames_after(source, start, resolution=model.resolution)
    scored = score_front(model, images, masks) if images else [None] * len(front_members(model))
    (out / FRONT_DIR).mkdir(exist_ok=True)
    rows = []
    for (name, index, program, record), test_f in zip(front_members(model), scored):
        stem = f"{'bottom_up' if name == 'bu' else name}_m{index:02d}"
        row = {"evolution": name, "member": index, "train_f": record["train_f"], "test_f": test_f}
        row |= {"predicted_ms": record["predicted_ms"], "nodes": size(program), "program": f"{FRONT_DIR}/{stem}.json"}
        meta = {"resolution": list(model.resolution), "taught_on": source.name} | {
            k: row[k] for k in ("evolution", "member", "train_f", "test_f", "predicted_ms")
        }
        write_all_forms(out / FRONT_DIR / stem, program, model.params, meta)
        rows.append(row)
    pd.DataFrame(rows).to_csv(out / "front.csv", index=False)
    validation = cost_model.validation
    print(
        f"  Pareto fronts: {len(rows)} members (front.csv, front/); cost model error on {validation['programs']} "
        f"programs: median {validation['median_relative_error']:.1%}, rank correlation "
        f"{validation['rank_correlation']:.2f}",
        file=report,
    )


def run(args) -> int:
    """``brainprog teach``."""
    import time

    import numpy as np

    from brainprog.ads.topdown import SPEC_PREFIX
    from brainprog.datasets.videos import open_video
    from brainprog.errors import DataError, ProgramError
    from brainprog.programs.export import write_all_forms
    from brainprog.programs.files import load_program_file
    from brainprog.protocol.teaching import read_teaching_frames, teach
    from brainprog.safety import output_folder
    from brainprog.tracking.appearance import save_appearance
    from brainprog.tracking.attention import Combination, save_model
    from brainprog.tracking.runner import track_to_folder
    from brainprog.tracking.scoring import evaluate
    from brainprog.tracking.tables import fmt, format_summary
    from brainprog.tracking.trackers import FixedPointTracker

    report = human_output(args)
    source = open_video(args.video, masks=args.masks, boxes=args.boxes)
    start = args.frames[-1] + 1
    if args.frames[-1] >= len(source):
        raise DataError(
            f"{source.path}: teaching frame {args.frames[-1]} does not exist (the sequence has {len(source)} frames, "
            f"0-{len(source) - 1})"
        )
    if start >= len(source):
        raise DataError(f"{source.path}: no frame left to track after teaching frame {args.frames[-1]}")
    seed = args.seed if args.seed is not None else int(np.random.SeedSequence().entropy % 2**31)
    if args.start is not None and str(args.start).startswith(SPEC_PREFIX):
        raise ProgramError(
            f"--from {args.start}: a top-down Itti-Koch weights file is not a program (its Gabor orientation "
            "maps and weights are not primitives), so it cannot warm-start evolution; give a program file"
        )
    program = None if args.start is None else load_program_file(args.start).program
    frames = read_teaching_frames(source, args.frames)
    print(
        f"teaching on {source.name} frames {args.frames[0]}..{args.frames[-1]} ({len(args.frames)}), seed {seed}",
        file=report,
    )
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
        objectives=tuple(args.objectives.split(",")),
    )
    seconds = time.perf_counter() - began
    model.meta.update({"video": str(source.path), "sequence": source.name, "teach_seconds": seconds})
    output_folder(args.out)
    for name, label in (("bu", "bottom_up"), ("evolved", "evolved")):
        meta = {"resolution": list(model.resolution), "taught_on": source.name, "teaching_frames": list(args.frames)}
        write_all_forms(args.out / label, model.programs[name], model.params, meta)
    save_appearance(args.out / "appearance.json", model.appearance, meta={"sequence": source.name})
    save_model(args.out / "model.json", model)
    if "fronts" in model.meta:
        _write_fronts(args.out, model, source, start, report)
    fitness = model.meta["fitness"]
    print(
        f"  taught in {model.meta['teach_seconds']:.1f} s: bottom-up F {fitness['bu']['fitness']:.3f} "
        f"({fitness['bu']['generations']} generations), with Iap F {fitness['evolved']['fitness']:.3f} "
        f"({fitness['evolved']['generations']} generations)",
        file=report,
    )
    tracker = taught_tracker(args.tracker, model, args)
    settings = {
        "tracker": args.tracker,
        "model": str(args.out / "model.json"),
        "combination": tracker.attention.combination.mode,
        "teaching_frames": list(args.frames),
    }
    _, summary = track_to_folder(tracker, source, args.out, settings=settings, start_frame=start)
    print(format_summary(summary), file=report)
    references = {}
    if not args.no_references:
        print(
            f"  references, scored on the same frames (from {start}; box trackers given frame {start - 1}'s box):",
            file=report,
        )
        for label, reference in _references(source, start):
            _, result = evaluate(reference, source, start_frame=start)
            references[label] = {k: result[k] for k in ("inside_rate", "precision_20px", "lost_frames", "fps")}
            # a fixed point answers without looking at the frame: its fps says nothing
            fps = "–" if isinstance(reference, FixedPointTracker) else fmt(result["fps"], 1)
            print(
                f"    {label:28s} inside {fmt(result['inside_rate'])}  precision@20px "
                f"{fmt(result['precision_20px'])}  lost {result['lost_frames']}  fps {fps}",
                file=report,
            )
    print(
        f"  wrote {args.out}/ (model.json, appearance.json, bottom_up.*, evolved.*, summary.json, frames.csv, "
        "plots, annotated video)",
        file=report,
    )
    write_json_output(args.json, {**summary, "references": references})
    return 0
