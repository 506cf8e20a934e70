"""The references every tracker comparison shows beside the tracker it judges, on the same frames.

* OpenCV's box trackers (:data:`~brainprog.tracking.trackers.OPENCV_TRACKERS`), each given the
  start frame's truth box — an advantage a BP tracker without a box does not have;
* the floors: ``frozen box`` (the start box on every frame) and ``frame centre`` (a box of the
  start box's size at the frame's centre);
* the oracles (:data:`~brainprog.tracking.trackers.ORACLES`), each metric's ceiling.

The start frame is the frame before the first scored one (frame 0 when scoring from 0). A gaze
offset learned on teaching frames (:func:`gaze_offset`) is given to all of them alike, or to none
(:func:`brainprog.tracking.scoring.evaluate`).
"""

from __future__ import annotations

from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from brainprog.datasets.videos import VideoSource
from brainprog.errors import DataError
from brainprog.geometry import Box, box_from_mask, centre, mask_centroid
from brainprog.tracking.scoring import evaluate_all
from brainprog.tracking.trackers import ORACLES, FixedBoxTracker, OpenCVTracker, Tracker, TruthTracker, make_tracker

__all__ = ["DEFAULT_OPENCV", "FLOORS", "start_box", "reference_trackers", "gaze_offset", "score_references"]

DEFAULT_OPENCV = ("csrt", "kcf", "mil")
"""The OpenCV trackers a comparison runs unless told otherwise (the slower legacy ones on request)."""
FLOORS = ("frozen box", "frame centre")
"""The floors' labels."""


def start_box(source: VideoSource, start_frame: int):
    """The truth box of the frame a comparison starts from (``start_frame`` − 1, or 0)."""
    wanted = max(start_frame - 1, 0)
    for frame in source:
        if frame.index == wanted:
            if frame.truth.box is None:
                raise DataError(f"{source.path}: frame {wanted}, where the references start, has no annotated object")
            return frame.truth.box
    raise DataError(f"{source.path}: no frame {wanted} (the video has {len(source)} frames)")


def reference_trackers(
    source: VideoSource,
    start_frame: int,
    *,
    box: Box | None = None,
    opencv: Iterable[str] = DEFAULT_OPENCV,
    floors: bool = True,
    oracles: bool = True,
) -> list[tuple[str, Tracker]]:
    """(label, tracker) of every reference (see the module docstring), to score from ``start_frame``.

    ``box`` is the start box when a user drew it (give the same to :func:`~brainprog.tracking.scoring.evaluate`);
    by default the truth's. The oracles run only on a video with ground truth.
    """
    box = box if box is not None else start_box(source, start_frame)
    width, height = source.size
    found: list[tuple[str, Tracker]] = [(name, make_tracker(name)) for name in opencv]
    if floors:
        middle = ((width - 1) / 2 - (box[2] - 1) / 2, (height - 1) / 2 - (box[3] - 1) / 2, box[2], box[3])
        found += [("frozen box", FixedBoxTracker("frozen", box)), ("frame centre", FixedBoxTracker("centre", middle))]
    if oracles and source.annotated:
        found += [(f"oracle: {name}", TruthTracker(name)) for name in ORACLES]
    return found


def score_references(
    source: VideoSource,
    start_frame: int,
    *,
    box: Box | None = None,
    gaze_offset: tuple[float, float] | None = None,
    opencv: Iterable[str] = DEFAULT_OPENCV,
) -> dict[str, dict]:
    """Label -> summary (:func:`~brainprog.tracking.scoring.evaluate`'s, with ``tracker``) of every
    reference of :func:`reference_trackers`, scored from ``start_frame``.

    Each OpenCV tracker runs in a thread of its own (OpenCV lets go of the interpreter while it
    works, so they share the cores), the floors and oracles together in one more, taking the frames
    in turn (:func:`~brainprog.tracking.scoring.evaluate_all`).
    """
    labelled = reference_trackers(source, start_frame, box=box, opencv=opencv)
    groups = [[pair] for pair in labelled if isinstance(pair[1], OpenCVTracker)]
    groups.append([pair for pair in labelled if not isinstance(pair[1], OpenCVTracker)])
    groups = [group for group in groups if group]

    def scored(group):
        trackers = [tracker for _, tracker in group]
        results = evaluate_all(trackers, source.twin(), start_frame=start_frame, start_box=box, gaze_offset=gaze_offset)
        return {label: {"tracker": label, **summary} for (label, _), (_, summary) in zip(group, results)}

    with ThreadPoolExecutor(max_workers=len(groups), thread_name_prefix="brainprog-reference") as pool:
        found = {}
        for part in pool.map(scored, groups):
            found |= part
    return {label: found[label] for label, _ in labelled}


def gaze_offset(masks: Iterable[np.ndarray], boxes: Iterable[Box | None] | None = None) -> tuple[float, float]:
    """The median over teaching frames of (mask centroid − box centre) / box size: where the object's
    centroid lies in its box, the correction a tracker's box centre needs to aim at it.

    ``boxes`` are the boxes given on those frames (drawn ones; None or absent: each mask's own
    bounding box); frames with an empty mask are left out, and no frame gives (0, 0).
    """
    masks = list(masks)
    boxes = [None] * len(masks) if boxes is None else list(boxes)
    offsets = []
    for mask, box in zip(masks, boxes):
        centroid = mask_centroid(mask)
        box = box if box is not None else box_from_mask(mask)
        if centroid is None or box is None:
            continue
        bx, by = centre(box)
        offsets.append(((centroid[0] - bx) / box[2], (centroid[1] - by) / box[3]))
    if not offsets:
        return 0.0, 0.0
    median = np.median(np.asarray(offsets), axis=0)
    return float(median[0]), float(median[1])
