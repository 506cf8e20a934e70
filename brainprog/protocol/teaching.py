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
3. learns, for every combination, the centroid offset, and the object's area
   (:mod:`brainprog.tracking.attention`).

Programs may be warm-started from a general one (``start``).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from brainprog.ads.saliency import StreamParams
from brainprog.datasets.videos import VideoSource
from brainprog.errors import DataError
from brainprog.evolution.engine import evolve
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.stacks import ImageStack
from brainprog.programs.trees import Program
from brainprog.protocol.config import GPConfig
from brainprog.safety import MAX_GENERATIONS
from brainprog.tracking.appearance import DEFAULT_BINS, AppearanceModel
from brainprog.tracking.attention import (
    COMBINATIONS,
    Attention,
    Combination,
    Gate,
    Localisation,
    TaughtModel,
    teaching_offset,
)
from brainprog.tracking.scoring import box_mask

DEFAULT_RESOLUTION = (214, 120)
"""Teaching and tracking resolution (a quarter of DAVIS's 854x480 a side)."""
DEFAULT_SPACE = "hsv"
"""Colour space of taught appearance models: HSV beat c1c2c3 on the 15 DAVIS sequences (benchmarks/RESULTS.md)."""
DEFAULT_BUDGET = 10.0
"""Seconds of evolution (both programs together)."""


@dataclass(frozen=True)
class TeachingFrames:
    """The annotated frames a model is taught from, at the teaching resolution."""

    indices: tuple[int, ...]
    images: list
    masks: list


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
    source: VideoSource, indices: tuple[int, ...], *, resolution: tuple[int, int] = DEFAULT_RESOLUTION
) -> TeachingFrames:
    """The frames ``indices`` of ``source`` and their object masks (a box fills its rectangle), resized.

    Raises
    ------
    DataError
        A teaching frame is missing or shows no annotated object.
    """
    wanted, images, masks = set(indices), {}, {}
    for frame in source:
        if frame.index > max(indices):
            break
        if frame.index not in wanted:
            continue
        if not frame.truth.has_object:
            raise DataError(f"{source.path}: teaching frame {frame.index} has no annotated object")
        shape = frame.rgb.shape[:2]
        mask = frame.truth.mask if frame.truth.mask is not None else box_mask(frame.truth.box, shape)
        images[frame.index] = cv2.resize(frame.rgb, resolution, interpolation=cv2.INTER_AREA)
        small = cv2.resize(mask.view(np.uint8), resolution, interpolation=cv2.INTER_NEAREST).view(bool)
        if not small.any():
            raise DataError(f"{source.path}: the object of teaching frame {frame.index} vanishes at {resolution}")
        masks[frame.index] = small
    missing = sorted(wanted - set(images))
    if missing:
        raise DataError(f"{source.path}: no frame {missing[0]} (the video has {len(source)} frames)")
    return TeachingFrames(indices, [images[i] for i in indices], [masks[i] for i in indices])


def _evolve(
    frames: TeachingFrames,
    appearance: AppearanceModel | None,
    *,
    seconds: float,
    seed: np.random.SeedSequence,
    jobs: int,
    gp: GPConfig,
    start: Program | None,
    params: StreamParams,
) -> tuple[Program, float, int]:
    """Best program, its fitness and the generations run, within ``seconds``."""
    maps = None if appearance is None else [appearance.back_project(image) for image in frames.images]
    with tempfile.TemporaryDirectory(prefix="brainprog-teach-") as folder:
        stack = ImageStack.write(Path(folder), "teach", frames.images, frames.masks, appearance=maps)
        evaluator = Evaluator(stack, params, jobs=jobs)
        state = evolve(
            gp,
            seed,
            evaluator,
            taught=appearance is not None,
            seeds=() if start is None else (start,),
            deadline=time.perf_counter() + seconds,
        )
    return state.best.program, state.best.fitness, state.generation


def teach(
    frames: TeachingFrames,
    *,
    budget_seconds: float = DEFAULT_BUDGET,
    seed: int,
    jobs: int = 2,
    start: Program | None = None,
    params: StreamParams = StreamParams(),
    resolution: tuple[int, int] = DEFAULT_RESOLUTION,
    space: str = DEFAULT_SPACE,
    bins: int = DEFAULT_BINS,
    combination: Combination = Combination(),
    gate: Gate = Gate(),
    localisation: Localisation = Localisation(),
    population: int = 30,
) -> TaughtModel:
    """Learn a :class:`TaughtModel` from ``frames`` (see the module docstring); ``meta`` records the run."""
    if not budget_seconds > 0:
        raise ValueError(f"budget_seconds must be > 0, got {budget_seconds}")
    appearance = AppearanceModel.fit(frames.images, frames.masks, space=space, bins=bins)
    gp = GPConfig(population=population, generations=MAX_GENERATIONS)  # the deadline stops it
    runs = {}
    for index, name in enumerate(("bu", "evolved")):
        started = time.perf_counter()
        program, fitness, generations = _evolve(
            frames,
            appearance if name == "evolved" else None,
            seconds=budget_seconds / 2,
            seed=np.random.SeedSequence(seed, spawn_key=(index,)),
            jobs=jobs,
            gp=gp,
            start=start,
            params=params,
        )
        runs[name] = (
            program,
            {"fitness": fitness, "generations": generations, "seconds": time.perf_counter() - started},
        )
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
    for mode in COMBINATIONS:
        attention = Attention(model, combination=replace(combination, mode=mode))
        combined = [attention.combine(attention.maps(image)) for image in frames.images]
        model.offsets[mode] = teaching_offset(combined, frames.masks, gate=gate, localisation=localisation)
    model.meta = {
        "teaching_frames": list(frames.indices),
        "budget_seconds": budget_seconds,
        "seed": seed,
        "population": population,
        "warm_start": start is not None,
        "fitness": {name: info for name, (_, info) in runs.items()},
        "fitness_protocol": "mean F over all teaching frames (one fold)",
    }
    return model
