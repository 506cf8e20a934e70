"""Teach on a video, then track and score the rest of it: what ``brainprog teach`` and
:func:`brainprog.teach` run.

The teaching frames are taught from their true masks, or — as a tracker user starts — from boxes
drawn on them (one box on one frame is enough): each box's mask is estimated
(:mod:`brainprog.tracking.box_masks`). The model is written with its programs in their three
forms, then the taught tracker runs from the frame after the last teaching frame, started at that
frame's box (the drawn one, else the truth's), and is scored beside the references
(:mod:`brainprog.tracking.references`) started from the same box, every gaze point also moved
by the teaching masks' offset.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from brainprog.ads.topdown import SPEC_PREFIX
from brainprog.datasets.videos import VideoSource, drawn_box, read_box_file
from brainprog.errors import ConfigError, DataError, ProgramError
from brainprog.geometry import Box
from brainprog.programs.committee import Committee
from brainprog.programs.files import load_program_file
from brainprog.programs.trees import Program
from brainprog.protocol.teaching import (
    DEFAULT_BUDGET,
    DEFAULT_SELF_TRAIN,
    DEFAULT_SPACE,
    POPULATION,
    TeachingFrames,
    parse_frames,
    read_teaching_frames,
    teach_self_trained,
)
from brainprog.tracking.appearance import DEFAULT_BINS
from brainprog.tracking.attention import COMBINATIONS, FRAME_RESIZES
from brainprog.tracking.box_masks import DEFAULT_MASK_METHOD, MASK_METHODS
from brainprog.tracking.registry import BP_TRACKERS, DEFAULT_KGAIN

__all__ = [
    "TeachConfig",
    "teaching_boxes",
    "teaching_request",
    "warm_start",
    "check_teaching_frames",
    "teach_video",
    "write_fronts",
]


@dataclass(frozen=True)
class TeachConfig:
    """Everything :func:`teach_video` is told, with the CLI's defaults.

    Attributes
    ----------
    frames : tuple of int
        The teaching frames; scoring starts after the last.
    boxes : dict or None
        Drawn boxes ``(x, y, w, h)`` by frame index, one per teaching frame; None teaches from the
        video's own annotation (its masks; a box-only annotation is estimated like a drawn box).
    mask_method : str
        How a box's mask is estimated (:data:`~brainprog.tracking.box_masks.MASK_METHODS`).
    budget_seconds, generations, seed, jobs, start, space, bins, combination, objectives
        As :func:`brainprog.protocol.teaching.teach` takes them (``generations`` instead of the
        wall-time budget: the same model for the same seed on any machine) (``start``: the warm-start programs,
        :func:`warm_start`;
        ``seed`` None draws one and records it).
    tracker, kgain
        The position filter of the taught tracker (``open``, ``closed``, ``kalman``) and kGain.
    attention : dict
        Overrides of the taught tracker's attention (:func:`~brainprog.tracking.attention.with_settings`,
        ``neural_field``).
    self_train : int or None
        Self-training: after teaching, track this many frames ahead and teach again with the
        confident ones as more teaching frames (:func:`~brainprog.protocol.teaching.self_taught_frames`),
        the seconds' budget shared by the two passes (``generations``: each pass runs that many);
        0 teaches once; None (default): :data:`~brainprog.protocol.teaching.DEFAULT_SELF_TRAIN` frames
        when one frame teaches (it helped every measure there), else 0. Scoring still starts after the
        last given teaching frame.
    video : bool
        Write the annotated video and strip of the taught tracker.
    plots : bool
        Also draw its trajectory, error, precision and success plots (``brainprog report`` draws them
        from the folder).
    """

    frames: tuple[int, ...] = (0,)
    boxes: dict[int, Box] | None = None
    mask_method: str = DEFAULT_MASK_METHOD
    budget_seconds: float = DEFAULT_BUDGET
    generations: int | None = None
    seed: int | None = None
    jobs: int = 2
    start: tuple[Program, ...] = ()
    space: str = DEFAULT_SPACE
    bins: int = DEFAULT_BINS
    combination: str = "ensemble"
    objectives: tuple[str, ...] = ("f",)
    tracker: str = "open"
    kgain: float = DEFAULT_KGAIN
    attention: dict = field(default_factory=dict)
    references: bool = True
    video: bool = True
    plots: bool = False
    self_train: int | None = None

    def __post_init__(self):
        for name, value, choices in (
            ("mask_method", self.mask_method, MASK_METHODS),
            ("combination", self.combination, COMBINATIONS),
            ("tracker", self.tracker, BP_TRACKERS),
            ("frame resize (--frame-resize)", self.attention.get("resize", "area"), FRAME_RESIZES),
        ):
            if value not in choices:
                raise ConfigError(f"{name} must be one of {', '.join(choices)}, got {value!r}")


def teaching_boxes(path: Path, frames: tuple[int, ...]) -> dict[int, Box]:
    """The drawn boxes of ``frames`` from a box file (:func:`~brainprog.datasets.videos.read_box_file`);
    ConfigError naming the file and the first teaching frame it has no box for."""
    drawn = read_box_file(Path(path))
    missing = [i for i in frames if drawn.get(i) is None]
    if missing:
        have = sorted(i for i, box in drawn.items() if box is not None)
        span = f"frames {have[0]}-{have[-1]}" if have else "no frame"
        raise ConfigError(f"{path}: no box for teaching frame {missing[0]} (it has boxes for {span})")
    return {i: drawn[i] for i in frames}


def teaching_request(
    *,
    frames: str | tuple[int, ...] | None = None,
    box=None,
    frame: int | None = None,
    boxes: str | Path | None = None,
    option_prefix: str = "",
) -> tuple[tuple[int, ...], dict[int, Box] | None]:
    """The teaching frames and drawn boxes one request names: one ``box`` on one ``frame`` (default 0),
    or ``frames`` (``"0-9"`` or indices) taught from the video's masks or from the box file ``boxes``.

    ``option_prefix`` is put before each option's name in the errors (``"--"``: as the CLI spells them).

    Raises
    ------
    ConfigError
        A contradiction (a box with frames or a box file, a frame without a box), a negative frame,
        no teaching frames, unreadable ``frames``, or a box file without a box for a teaching frame.
    """
    o = option_prefix
    if box is not None:
        if boxes is not None or frames is not None:
            raise ConfigError(f"{o}box is one box on one {o}frame; give {o}boxes FILE with {o}frames for several")
        frame = 0 if frame is None else frame
        if frame < 0:
            raise ConfigError(f"{o}frame must be >= 0, got {frame}")
        return (frame,), {frame: drawn_box(box, where=f"{o}box")}
    if frame is not None:
        raise ConfigError(f"{o}frame goes with {o}box; name several teaching frames with {o}frames")
    if frames is None:
        raise ConfigError(f"give the teaching frames: {o}frames 0-9 (masks or {o}boxes FILE), or {o}box X,Y,W,H")
    try:
        indices = parse_frames(frames) if isinstance(frames, str) else tuple(sorted({int(i) for i in frames}))
    except ValueError as exc:
        raise ConfigError(f"{o}frames: {exc}") from None
    return indices, None if boxes is None else teaching_boxes(Path(boxes), indices)


def warm_start(path: str | Path) -> tuple[Program, ...]:
    """The programs a teach starts its evolutions from: a program file's program, or a committee's members.

    A committee's members seed generation 0 of both evolutions, each as it is; their skeleton settings,
    the committee's rule and weights are not carried over (a taught model runs one skeleton and hands
    on one program per evolution). ProgramError for a file that is not a program, or a committee of
    more members than a taught evolution's population.
    """
    if str(path).startswith(SPEC_PREFIX):
        raise ProgramError(
            f"--from {path}: a top-down Itti-Koch weights file is not a program (its Gabor orientation "
            "maps and weights are not primitives), so it cannot warm-start evolution; give a program file"
        )
    loaded = load_program_file(Path(path))
    if not isinstance(loaded, Committee):
        return (loaded.program,)
    if len(loaded.members) > POPULATION:
        raise ProgramError(
            f"--from {path}: a committee of {len(loaded.members)} programs, more than a taught evolution's "
            f"population of {POPULATION}; keep at most {POPULATION} members"
        )
    return tuple(member.program for member in loaded.members)


def check_teaching_frames(source: VideoSource, frames: tuple[int, ...]) -> int:
    """The first scored frame (after the last teaching frame); DataError when the video is too short."""
    if frames[-1] >= len(source):
        raise DataError(
            f"{source.path}: teaching frame {frames[-1]} does not exist (the sequence has {len(source)} frames, "
            f"0-{len(source) - 1})"
        )
    if frames[-1] + 1 >= len(source):
        raise DataError(f"{source.path}: no frame left to track after teaching frame {frames[-1]}")
    return frames[-1] + 1


def teach_video(source: VideoSource, config: TeachConfig, *, out: Path, report: TextIO = sys.stdout) -> dict:
    """Teach on ``source`` (see the module docstring), write the model and the tracking into ``out``.

    Returns the taught tracker's summary with ``references`` (label -> summary).

    Raises
    ------
    DataError
        A teaching frame is missing or unannotated, a drawn box lies outside its frame, or no frame
        is left to track.
    """
    from brainprog.records import write_json
    from brainprog.safety import output_folder
    from brainprog.tracking.outputs import REFERENCES_JSON
    from brainprog.tracking.references import score_references
    from brainprog.tracking.tables import reference_line

    start = check_teaching_frames(source, config.frames)
    seed = config.seed if config.seed is not None else int(np.random.SeedSequence().entropy % 2**31)
    frames = read_teaching_frames(source, config.frames, boxes=config.boxes, mask_method=config.mask_method)
    out = output_folder(out)
    print(
        f"teaching on {source.name} frames {config.frames[0]}..{config.frames[-1]} ({len(config.frames)}, "
        f"{_taught_from(frames)}), seed {seed}",
        file=report,
    )
    start_box, offset = frames.boxes[-1], frames.gaze_offset
    # The references need only the start box: they are scored on a second core while the evolution runs.
    pool = ThreadPoolExecutor(max_workers=1) if config.references else None
    references_job = (
        pool.submit(score_references, source.twin(), start, box=start_box, gaze_offset=offset) if pool else None
    )
    try:
        summary = _teach_and_track(source, config, frames, seed=seed, start=start, out=out, report=report)
        references = {} if references_job is None else references_job.result()
    finally:
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
    if references:
        print(
            f"  on the same frames (from {start}; box trackers given frame {start - 1}'s "
            f"{'drawn' if config.boxes else 'truth'} box; +offset: every gaze point moved by the teaching masks' "
            f"offset {offset[0]:+.3f}, {offset[1]:+.3f} box):",
            file=report,
        )
        print(reference_line("taught", summary), file=report)
        for label, result in references.items():
            print(reference_line(label, result), file=report)
        write_json(out / REFERENCES_JSON, references)
    print(
        f"  wrote {out}/ (model.json, appearance.json, bottom_up.*, evolved.*, summary.json, frames.csv"
        + (", plots" if config.plots else "")
        + (", annotated video" if config.video else "")
        + (", references.json" if references else "")
        + ")",
        file=report,
    )
    return {**summary, "references": references}


def _teach_and_track(
    source: VideoSource, config: TeachConfig, frames: TeachingFrames, *, seed: int, start: int, out: Path, report
) -> dict:
    """Teach the model on ``frames``, write it with its programs into ``out``, then track and score the
    video from ``start`` into ``out``; the taught tracker's summary."""
    from brainprog.programs.export import write_all_forms
    from brainprog.tracking.appearance import save_appearance
    from brainprog.tracking.attention import Attention, Combination, save_model
    from brainprog.tracking.runner import track_to_folder
    from brainprog.tracking.tables import format_summary
    from brainprog.tracking.trackers import make_tracker

    began = time.perf_counter()
    ahead = config.self_train if config.self_train is not None else DEFAULT_SELF_TRAIN * (len(frames.indices) == 1)
    model, taught = teach_self_trained(
        frames,
        source,
        ahead=ahead,
        budget_seconds=config.budget_seconds,
        generations=config.generations,
        seed=seed,
        jobs=config.jobs,
        start=config.start,
        space=config.space,
        bins=config.bins,
        combination=Combination(mode=config.combination),
        objectives=config.objectives,
    )
    if ahead:
        print(
            f"  self-training: the tracker's regions on {len(taught.self_taught)} frames of the {ahead} "
            f"after frame {frames.indices[-1]} ({', '.join(map(str, taught.self_taught)) or 'none supported'}) "
            "taught again",
            file=report,
        )
    model.meta.update(
        {"video": str(source.path), "sequence": source.name, "teach_seconds": time.perf_counter() - began}
    )
    for name, label in (("bu", "bottom_up"), ("evolved", "evolved")):
        meta = {"resolution": list(model.resolution), "taught_on": source.name, "teaching_frames": list(config.frames)}
        write_all_forms(out / label, model.programs[name], model.params, meta)
    save_appearance(out / "appearance.json", model.appearance, meta={"sequence": source.name})
    save_model(out / "model.json", model)
    if "fronts" in model.meta:
        write_fronts(out, model, source, start, report)
    fitness = model.meta["fitness"]
    print(
        f"  taught in {model.meta['teach_seconds']:.1f} s: bottom-up F {fitness['bu']['fitness']:.3f} "
        f"({fitness['bu']['generations']} generations), with Iap F {fitness['evolved']['fitness']:.3f} "
        f"({fitness['evolved']['generations']} generations)",
        file=report,
    )
    tracker = make_tracker(config.tracker, kgain=config.kgain, attention=Attention(model, **config.attention))
    settings = {
        "tracker": config.tracker,
        "model": str(out / "model.json"),
        "combination": tracker.attention.combination.mode,
        "frame_resize": tracker.attention.resize,
        "teaching_frames": list(config.frames),
        "taught_from": frames.taught_from,
        "self_taught_frames": list(taught.self_taught),
    }
    _, summary = track_to_folder(
        tracker,
        source,
        out,
        settings=settings,
        start_frame=start,
        start_box=frames.boxes[-1],
        gaze_offset=frames.gaze_offset,
        video=config.video,
        plots=config.plots,
    )
    print(format_summary(summary), file=report)
    return summary


def _taught_from(frames: TeachingFrames) -> str:
    if frames.taught_from == "masks":
        return "their masks"
    known = [iou for iou in frames.mask_ious if iou is not None]
    quality = f", IoU {np.mean(known):.3f} with the true masks" if known else ""
    return f"masks estimated from boxes by {frames.taught_from}{quality}"


def write_fronts(out: Path, model, source: VideoSource, start: int, report: TextIO) -> None:
    """The Pareto fronts of a two-objective teach, one table labelled by ``evolution``
    (:func:`~brainprog.protocol.fronts.write_front`): each member's training F, its F on the scored frames
    (from ``start``) and predicted ms; and the cost model beside them."""
    from brainprog.evolution.costs import CostModel, write_cost_model
    from brainprog.protocol.fronts import FRONT_CSV, FRONT_DIR, FrontMember, write_front
    from brainprog.protocol.teaching import frames_after, front_members, score_front

    cost_model = CostModel.from_dict(model.meta["cost_model"])
    write_cost_model(out / "cost_model.json", cost_model)
    images, masks = frames_after(source, start, resolution=model.resolution)
    kept = front_members(model)
    scored = score_front(model, images, masks) if images else [None] * len(kept)
    members = [
        FrontMember(
            program=program,
            params=model.params,
            train_f=record["train_f"],
            test_f=test_f,
            predicted_ms=record["predicted_ms"],
            labels={"evolution": name},
        )
        for (name, _, program, record), test_f in zip(kept, scored)
    ]
    write_front(out, members, meta={"resolution": list(model.resolution), "taught_on": source.name})
    validation = cost_model.validation
    print(
        f"  Pareto fronts: {len(members)} members ({FRONT_CSV}, {FRONT_DIR}/); cost model error on "
        f"{validation['programs']} programs: median {validation['median_relative_error']:.1%}, rank correlation "
        f"{validation['rank_correlation']:.2f}",
        file=report,
    )
