"""Teach, then track (papers/001's own protocol): learn a sequence-specific model from a few annotated frames.

:func:`teach` takes the annotated frames of one video and, at a low resolution:

1. fits the appearance model (:class:`~brainprog.tracking.appearance.AppearanceModel`) on
   their masks;
2. evolves two programs with the usual engine, each in half the time budget: ``bu``, the
   bottom-up stream alone, and ``evolved``, whose EVO_C may also read ``Iap`` (the
   appearance back-projection). Fitness is the mean F of the proto-object over **all**
   teaching frames (one fold, no validation split): with 1 to 10 frames a split would leave
   too few to learn from, the budget of seconds limits over-fitting, and the frames not used
   for teaching are the test set the tracker is scored on;
3. learns, for every combination, where the truth box's centre lies relative to the region the
   tracker finds (the box offset), and the object's area
   (:mod:`brainprog.tracking.attention`).

Programs may be warm-started from general ones (``start``: a program, or a committee's members). With
``objectives=("f", "ms")`` both evolutions also minimise the milliseconds per frame that a cost model
timed on the teaching frames predicts (NSGA-II, :mod:`brainprog.evolution.selection`); the model then
holds that cost model and each evolution's Pareto front in ``meta`` (:func:`front_members` reads them
back, :func:`score_front` scores them on other frames).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from brainprog.ads.saliency import StreamParams
from brainprog.datasets.videos import VideoSource, box_in_frame
from brainprog.errors import DataError
from brainprog.evolution.costs import calibrated_and_checked
from brainprog.evolution.engine import evolve
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.settings import GPConfig
from brainprog.evolution.stacks import ImageStack
from brainprog.geometry import Box
from brainprog.metrics import region_scores
from brainprog.programs.json_form import program_from_dict, program_to_dict
from brainprog.programs.trees import Program
from brainprog.safety import MAX_GENERATIONS
from brainprog.tracking.appearance import DEFAULT_BINS, AppearanceModel
from brainprog.tracking.attention import (
    COMBINATIONS,
    Attention,
    Combination,
    Gate,
    Localisation,
    TaughtModel,
    box_offset,
)
from brainprog.tracking.box_masks import DEFAULT_MASK_METHOD, estimate_mask
from brainprog.tracking.references import gaze_offset

__all__ = [
    "DEFAULT_RESOLUTION",
    "DEFAULT_SPACE",
    "DEFAULT_BUDGET",
    "DEFAULT_SELF_TRAIN",
    "POPULATION",
    "TeachingFrames",
    "parse_frames",
    "read_teaching_frames",
    "frames_after",
    "teach",
    "front_members",
    "score_front",
    "SELF_TRAINING_EVERY",
    "self_taught_frames",
    "teach_self_trained",
]

DEFAULT_RESOLUTION = (214, 120)
"""Teaching and tracking resolution (a quarter of DAVIS's 854x480 a side)."""
DEFAULT_SPACE = "hsv"
"""Colour space of taught appearance models: HSV beat c1c2c3 on the 15 DAVIS sequences (benchmarks/RESULTS.md)."""
DEFAULT_BUDGET = 10.0
"""Seconds of evolution (both programs together)."""
DEFAULT_SELF_TRAIN = 15
"""Frames ahead self-training looks at when one frame teaches (:func:`self_taught_frames`): over the
15 shared DAVIS sequences, taught from one box, it raised the mean OTB precision and success, DAVIS J
and the inside rate on both seeds measured (benchmarks/RESULTS.md, "Self-training from one box")."""
POPULATION = 30
"""Programs in the population of each taught evolution (a warm start gives at most that many)."""
SELF_TRAINING_EVERY = 3
"""Self-training (:func:`self_taught_frames`) considers every third frame ahead: neighbours add little."""


@dataclass(frozen=True)
class TeachingFrames:
    """The annotated frames a model is taught from, at the teaching resolution.

    ``boxes`` are the frames' boxes at full size (drawn, or the truth's), ``scaled_boxes`` the same at
    the teaching resolution; ``taught_from`` says
    whether the masks are the truth's (``masks``) or estimated from boxes (the method of
    :data:`~brainprog.tracking.box_masks.MASK_METHODS`); ``mask_ious`` gives each estimated
    mask's IoU with the frame's true mask where the video has one (else None); ``gaze_offset``
    is where the masks' centroids lie in the boxes (:func:`~brainprog.tracking.references.gaze_offset`).
    """

    indices: tuple[int, ...]
    images: list
    masks: list
    boxes: tuple = ()
    scaled_boxes: tuple = ()
    taught_from: str = "masks"
    mask_ious: tuple = ()
    gaze_offset: tuple[float, float] = (0.0, 0.0)
    self_taught: tuple[int, ...] = ()
    """Frames whose masks are the taught tracker's own regions (:func:`self_taught_frames`), not the
    truth's nor estimated from a drawn box: they teach the appearance and the programs, not the box offset."""


def parse_frames(text: str) -> tuple[int, ...]:
    """``"0-9"``, ``"0,4,9"`` or ``"0-4,8"`` -> sorted frame indices (ValueError on bad text)."""
    indices = set()
    for part in text.split(","):
        part = part.strip()
        low, dash, high = part.partition("-")
        if not low.isdigit() or (dash and not high.isdigit()):
            raise ValueError(f"frames must look like 0-9 or 0,4,9; got {text!r}")
        first, last = int(low), int(high) if dash else int(low)
        if last < first:
            raise ValueError(f"frame range {part!r} runs backwards")
        indices.update(range(first, last + 1))
    return tuple(sorted(indices))


def read_teaching_frames(
    source: VideoSource,
    indices: tuple[int, ...],
    *,
    resolution: tuple[int, int] = DEFAULT_RESOLUTION,
    boxes: dict[int, Box] | None = None,
    mask_method: str = DEFAULT_MASK_METHOD,
) -> TeachingFrames:
    """The frames ``indices`` of ``source`` and their object masks, resized to ``resolution``.

    With ``boxes`` (drawn boxes by frame index, one per teaching frame) each mask is estimated
    from its box by ``mask_method`` (:func:`~brainprog.tracking.box_masks.estimate_mask`);
    without, a frame's true mask is taught from where the video has one (masks win), its box's
    estimated mask where it has only a box.

    Raises
    ------
    DataError
        A teaching frame is missing, shows no annotated object or has no drawn box.
    """
    wanted, images, masks, found_boxes, ious, full_masks = set(indices), {}, {}, {}, {}, {}
    estimated = boxes is not None
    if boxes is not None:
        missing_box = [i for i in indices if boxes.get(i) is None]
        if missing_box:
            raise DataError(f"{source.path}: no drawn box for teaching frame {missing_box[0]}")
    for frame in source:
        if frame.index > max(indices):
            break
        if frame.index not in wanted:
            continue
        truth = frame.truth
        if boxes is not None:
            box = box_in_frame(boxes[frame.index], source.size, where=f"{source.path}: frame {frame.index}")
        elif not truth.has_object:
            raise DataError(f"{source.path}: teaching frame {frame.index} has no annotated object")
        else:
            box = truth.box
        if boxes is None and truth.mask is not None:
            mask = truth.mask
        else:
            mask = estimate_mask(frame.rgb, box, method=mask_method)
            estimated = True
            ious[frame.index] = region_scores(mask, truth.mask)["iou"] if truth.mask is not None else None
        found_boxes[frame.index] = tuple(float(v) for v in box)
        full_masks[frame.index] = mask
        images[frame.index], masks[frame.index] = _resized(frame.rgb, mask, resolution)
        if not masks[frame.index].any():
            raise DataError(f"{source.path}: the object of teaching frame {frame.index} vanishes at {resolution}")
    missing = sorted(wanted - set(images))
    if missing:
        raise DataError(f"{source.path}: no frame {missing[0]} (the video has {len(source)} frames)")
    return TeachingFrames(
        indices,
        [images[i] for i in indices],
        [masks[i] for i in indices],
        boxes=tuple(found_boxes[i] for i in indices),
        scaled_boxes=tuple(_scaled(found_boxes[i], source.size, resolution) for i in indices),
        taught_from=mask_method if estimated else "masks",
        mask_ious=tuple(ious.get(i) for i in indices) if estimated else (),
        gaze_offset=gaze_offset([full_masks[i] for i in indices], [found_boxes[i] for i in indices]),
    )


def _scaled(box: Box, size: tuple[int, int], resolution: tuple[int, int]) -> Box:
    """``box`` of a frame of ``size`` (w, h) in the pixels of the frame resized to ``resolution``."""
    sx, sy = resolution[0] / size[0], resolution[1] / size[1]
    return box[0] * sx, box[1] * sy, box[2] * sx, box[3] * sy


def _resized(rgb: np.ndarray, mask: np.ndarray, resolution: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """A frame and its object mask at ``resolution``."""
    small = cv2.resize(mask.view(np.uint8), resolution, interpolation=cv2.INTER_NEAREST).view(bool)
    return cv2.resize(rgb, resolution, interpolation=cv2.INTER_AREA), small


def frames_after(source: VideoSource, start: int, *, resolution: tuple[int, int]) -> tuple[list, list]:
    """The frames from ``start`` on whose object is annotated and visible at ``resolution``, with their masks."""
    images, masks = [], []
    for frame in source:
        if frame.index < start or not frame.truth.has_object:
            continue
        image, mask = _resized(frame.rgb, frame.truth.region(frame.rgb.shape[:2]), resolution)
        if mask.any():
            images.append(image)
            masks.append(mask)
    return images, masks


def _evolve(
    frames: TeachingFrames,
    appearance: AppearanceModel | None,
    *,
    seconds: float | None,
    seed: np.random.SeedSequence,
    jobs: int,
    gp: GPConfig,
    start: tuple[Program, ...],
    params: StreamParams,
    cost_model=None,
):
    """The final run state (best program, front, generations run) of an evolution within ``seconds``
    (None: the generations of ``gp``)."""
    maps = None if appearance is None else [appearance.back_project(image) for image in frames.images]
    with tempfile.TemporaryDirectory(prefix="brainprog-teach-") as folder:
        stack = ImageStack.write(Path(folder), "teach", frames.images, frames.masks, appearance=maps)
        evaluator = Evaluator(stack, params, jobs=jobs, cost_model=cost_model)
        return evolve(
            gp,
            seed,
            evaluator,
            taught=appearance is not None,
            seeds=start,
            deadline=None if seconds is None else time.perf_counter() + seconds,
        )


def teach(
    frames: TeachingFrames,
    *,
    budget_seconds: float = DEFAULT_BUDGET,
    seed: int,
    jobs: int = 2,
    start: tuple[Program, ...] = (),
    params: StreamParams = StreamParams(),
    resolution: tuple[int, int] = DEFAULT_RESOLUTION,
    space: str = DEFAULT_SPACE,
    bins: int = DEFAULT_BINS,
    combination: Combination = Combination(),
    gate: Gate = Gate(),
    localisation: Localisation = Localisation(),
    population: int = POPULATION,
    objectives: tuple[str, ...] = ("f",),
    generations: int | None = None,
) -> TaughtModel:
    """Learn a :class:`TaughtModel` from ``frames`` (see the module docstring); ``meta`` records the run.

    ``start`` holds the warm-start programs, put into generation 0 of both evolutions as they are
    (at most ``population``; ``meta["warm_start"]`` counts them).

    ``budget_seconds`` of wall time stop both evolutions (half each), so how far they get depends on
    the machine and its load; ``generations`` (each evolution runs that many) makes the model the
    same for the same seed on any machine.
    """
    if generations is None and not budget_seconds > 0:
        raise ValueError(f"budget_seconds must be > 0, got {budget_seconds}")
    if generations is not None and not 1 <= generations <= MAX_GENERATIONS:
        raise ValueError(f"generations must lie in [1, {MAX_GENERATIONS}], got {generations}")
    if len(start) > population:
        raise ValueError(f"{len(start)} warm-start programs, more than the population of {population}")
    appearance = AppearanceModel.fit(frames.images, frames.masks, space=space, bins=bins)
    # without generations the deadline stops each evolution
    gp = GPConfig(population=population, generations=generations or MAX_GENERATIONS, objectives=objectives)
    cost_model = calibrated_and_checked(frames.images, params) if gp.multi_objective else None
    runs, fronts = {}, {}
    for index, name in enumerate(("bu", "evolved")):
        started = time.perf_counter()
        state = _evolve(
            frames,
            appearance if name == "evolved" else None,
            seconds=None if generations is not None else budget_seconds / 2,
            seed=np.random.SeedSequence(seed, spawn_key=(index,)),
            jobs=jobs,
            gp=gp,
            start=start,
            params=params,
            cost_model=cost_model,
        )
        seconds = time.perf_counter() - started
        runs[name] = (state.best.program, {"fitness": state.best.fitness, "generations": state.generation})
        runs[name][1]["seconds"] = seconds
        if cost_model is not None:
            fronts[name] = [
                {"trees": program_to_dict(m.program)["trees"], "train_f": m.fitness, "predicted_ms": m.ms}
                for m in state.front
            ]
    area = float(np.mean([mask.sum() for mask in frames.masks]))
    model = TaughtModel(
        appearance=appearance,
        programs={name: program for name, (program, _) in runs.items()},
        params=params,
        resolution=resolution,
        area=area,
        combination=combination,
        gate=gate,
        localisation=localisation,
    )
    given = [i for i, index in enumerate(frames.indices) if index not in frames.self_taught]
    for mode in COMBINATIONS:
        attention = Attention(model, combination=replace(combination, mode=mode))
        combined = [attention.combine(attention.maps(frames.images[i])) for i in given]
        boxes = [frames.scaled_boxes[i] for i in given]
        model.box_offsets[mode] = box_offset(combined, boxes, gate=gate, localisation=localisation)
    model.meta = {
        "teaching_frames": list(frames.indices),
        "budget_seconds": None if generations is not None else budget_seconds,
        "generations": generations,
        "seed": seed,
        "population": population,
        "warm_start": len(start),
        "fitness": {name: info for name, (_, info) in runs.items()},
        "fitness_protocol": "mean F over all teaching frames (one fold)",
        "taught_from": frames.taught_from,
        "teaching_boxes": [list(box) for box in frames.boxes],
        "mask_estimate_iou": list(frames.mask_ious),
        "self_taught_frames": list(frames.self_taught),
        "objectives": list(objectives),
    }
    if cost_model is not None:
        model.meta["cost_model"] = cost_model.to_dict()
        model.meta["fronts"] = fronts
    return model


def self_taught_frames(
    model: TaughtModel,
    source: VideoSource,
    frames: TeachingFrames,
    *,
    ahead: int,
    every: int = SELF_TRAINING_EVERY,
) -> TeachingFrames:
    """``frames`` and, as more teaching frames, every ``every``-th of the ``ahead`` frames after them on
    which the tracker taught by ``model`` (open loop, from the last teaching box) finds a region
    :meth:`~brainprog.tracking.attention.Attention.supported` by the taught appearance: that region is
    the frame's mask (self-training; no truth is read). Lost and unsupported frames are left out."""
    from brainprog.tracking.trackers import make_tracker, track

    tracker = make_tracker("open", attention=Attention(model))
    start = frames.indices[-1] + 1
    images, masks, boxes, scaled, indices = [], [], [], [], []
    for frame, step in track(tracker, source, start_frame=start, start_box=frames.boxes[-1]):
        if frame.index >= start + ahead:
            break
        if (frame.index - start) % every or step.lost or step.mask is None:
            continue
        image, mask = _resized(frame.rgb, step.mask, model.resolution)
        if mask.sum() < 4 or not tracker.attention.supported(image, mask):
            continue
        indices.append(frame.index)
        images.append(image)
        masks.append(mask)
        boxes.append(step.box)
        scaled.append(_scaled(step.box, source.size, model.resolution))
    return replace(
        frames,
        indices=frames.indices + tuple(indices),
        images=[*frames.images, *images],
        masks=[*frames.masks, *masks],
        boxes=frames.boxes + tuple(boxes),
        scaled_boxes=frames.scaled_boxes + tuple(scaled),
        mask_ious=frames.mask_ious + (None,) * len(indices) if frames.mask_ious else (),
        self_taught=tuple(indices),
    )


def teach_self_trained(
    frames: TeachingFrames,
    source: VideoSource,
    *,
    ahead: int,
    budget_seconds: float = DEFAULT_BUDGET,
    **settings,
) -> tuple[TaughtModel, TeachingFrames]:
    """:func:`teach` on ``frames``; with ``ahead`` > 0, then :func:`teach` again on
    :func:`self_taught_frames` (``ahead`` frames looked at), the seconds' budget shared by the two
    passes (``generations`` in ``settings``: each pass runs that many). Returns the model and the
    frames it was last taught on."""
    budget = budget_seconds / (2 if ahead else 1)
    model = teach(frames, budget_seconds=budget, **settings)
    if not ahead:
        return model, frames
    taught = self_taught_frames(model, source, frames, ahead=ahead)
    return teach(taught, budget_seconds=budget, **settings), taught


def front_members(model: TaughtModel) -> list[tuple[str, int, Program, dict]]:
    """(program name, member number, program, its record) of every Pareto-front member a two-objective
    :func:`teach` kept (``meta["fronts"]``), fastest first per program; none for a one-objective model."""
    members = []
    for name, front in model.meta.get("fronts", {}).items():
        for index, record in enumerate(front):
            program = program_from_dict({"format": "brainprog-program", "version": 1, "trees": record["trees"]})
            members.append((name, index, program.program, record))
    return members


def score_front(model: TaughtModel, images: list, masks: list, *, jobs: int = 1) -> list[float]:
    """Mean F of each :func:`front_members` program's proto-object on ``images`` (at the model's resolution),
    with the taught appearance model's back-projection as ``Iap`` for the programs that read it."""
    members = front_members(model)
    maps = [model.appearance.back_project(image) for image in images]
    with tempfile.TemporaryDirectory(prefix="brainprog-front-") as folder:
        stack = ImageStack.write(Path(folder), "scored", images, masks, appearance=maps)
        metrics = Evaluator(stack, model.params, jobs=jobs).metrics([program for _, _, program, _ in members])
    return [float(m[:, 0].mean()) for m in metrics]
