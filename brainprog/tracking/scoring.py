"""Scoring trackers on videos (DESIGN.md §6): per-frame scores and per-sequence summaries.

Every tracker is judged in three conventions, each on what it outputs, against one truth per
frame; the summary's keys name their convention.

* **OTB one-pass evaluation of the box** (Wu et al., CVPR 2013; the formulas of pysot and
  got10k), keys ``otb_*``. The truth box is the frame's box (on DAVIS, the bounding box of its
  mask). The centre-location error is the distance between the estimated box's centre and the
  truth box's centre (centre x + (w − 1)/2); ``otb_precision_20px`` is the share of scored
  frames with error ≤ 20 px (curve 0..50 px). Success at t is the share of scored frames with
  box IoU > t for the 21 thresholds 0, 0.05, ..., 1; ``otb_success_auc`` is their mean and
  ``otb_success_rate`` success at 0.5. A frame without an estimated box fails every threshold.
* **DAVIS region and boundary** (Perazzi et al., CVPR 2016), keys ``davis_*``, on frames whose
  truth has a mask: J is the IoU of the estimated region with the mask, F the boundary measure
  (:func:`brainprog.metrics.boundary_f`, tolerance 0.008 of the diagonal); the region is the
  tracker's mask when it reports one, else its box filled (``davis_region`` says which); no
  region scores J = F = 0.
* **The gaze point** (where a robot's camera would look), keys ``inside_rate`` and
  ``centroid_*``: the tracker's point (a box tracker's box centre, a BP tracker's filtered
  centroid) against the truth mask (on OTB, the truth box): inside the mask, and its distance
  to the mask centroid (``centroid_precision_20px`` at 20 px).

Conventions shared by all three:

* A frame is **scored** when its ground truth shows the object (a non-empty mask or a box).
  Frames without truth get NaN / None metrics and count in no denominator except ``frames``,
  ``lost_rate`` and ``fps``. (OTB's code counts such frames as successes; DAVIS scores an
  empty prediction of an empty mask J = 1: neither happens here, since they are not scored.)
* **A lost frame is a miss in every convention**: where the tracker reports itself lost, the
  frame fails the inside test, every precision and success threshold and scores IoU, J and F
  0, whatever position it kept; its errors are still recorded (and count in the mean errors).
* Papers/001's area measures on the same regions (truth: the mask, else the box), with P the
  estimate and G the truth: precision |P∩G|/|P|, recall |P∩G|/|G|, F = 2PR/(P+R) (``mean_f``),
  and the area shares of its Fig. 11 **as a share of |P ∪ G|**: TP = |P∩G|, FP = |P \\ G|,
  FN = |G \\ P|.
* Undefined summary values (no scored frame, no time measured) are None (JSON null).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from brainprog.datasets.videos import Frame, GroundTruth, VideoSource
from brainprog.geometry import Box, centre
from brainprog.metrics import (
    PRECISION_AT,
    PRECISION_THRESHOLDS,
    SUCCESS_THRESHOLDS,
    boundary_f,
    box_iou,
    box_mask,
    precision_curve,
    region_scores,
    success_curve,
)
from brainprog.tracking.trackers import Tracker, TrackStep, track

__all__ = [
    "NAN",
    "FrameScore",
    "inside",
    "gaze_scores",
    "score_frame",
    "trajectory_stats",
    "line_fit",
    "SCORER",
    "summarize",
    "offset_gaze",
    "evaluate",
    "evaluate_all",
]

if TYPE_CHECKING:
    from brainprog.tracking.rendering import AnnotatedVideo

NAN = float("nan")


@dataclass(frozen=True)
class FrameScore:
    """Every per-frame quantity (NaN / None where undefined, see the module docstring).

    ``x, y`` is the gaze point, ``truth_x, truth_y`` the truth centroid (the mask's, else the
    box centre); ``centroid_error`` is the gaze point's distance to it, ``otb_center_error``
    the distance between the box centres, ``iou`` the box IoU.
    """

    index: int
    scored: bool
    x: float
    y: float
    truth_x: float
    truth_y: float
    box: Box | None
    truth_box: Box | None
    centroid_error: float
    inside: bool | None
    otb_center_error: float
    iou: float
    davis_j: float
    davis_f: float
    f: float
    precision: float
    recall: float
    tp_pct: float
    fp_pct: float
    fn_pct: float
    lost: bool
    seconds: float
    mode: str
    region: str


def inside(position: tuple[float, float], truth: GroundTruth) -> bool:
    """Whether ``position`` (x, y) falls inside the truth: its mask when it has one, else its box."""
    x, y = position
    if truth.mask is not None:
        col, row = int(round(x)), int(round(y))
        height, width = truth.mask.shape
        return 0 <= row < height and 0 <= col < width and bool(truth.mask[row, col])
    bx, by, bw, bh = truth.box
    # Pixel centres at integer coordinates: the box spans [x - 0.5, x + w - 0.5).
    return bx - 0.5 <= x < bx + bw - 0.5 and by - 0.5 <= y < by + bh - 0.5


def gaze_scores(point: tuple[float, float] | None, lost: bool, truth: GroundTruth) -> tuple[float, bool]:
    """(distance to the truth centroid, inside the truth) of a gaze ``point`` on a scored frame: NaN
    without a point; never inside when ``lost``."""
    if point is None:
        return NAN, False
    tx, ty = truth.centre
    return math.hypot(point[0] - tx, point[1] - ty), not lost and inside(point, truth)


def score_frame(step: TrackStep, truth: GroundTruth, shape: tuple[int, int]) -> FrameScore:
    """Score one tracker output against its frame's ground truth (frame ``shape`` = (H, W))."""
    x, y = step.position if step.position is not None else (NAN, NAN)
    common = {
        "index": step.index,
        "x": x,
        "y": y,
        "box": step.box,
        "lost": step.lost,
        "seconds": step.seconds,
        "mode": step.mode,
        "truth_box": truth.box,
        "region": "mask" if step.mask is not None else "box",
    }
    if not truth.has_object:
        undefined = dict.fromkeys(_MEASURES, NAN)
        return FrameScore(scored=False, truth_x=NAN, truth_y=NAN, inside=None, **undefined, **common)
    tx, ty = truth.centre
    centroid_error, is_inside = gaze_scores(step.position, step.lost, truth)
    predicted = step.mask if step.mask is not None else box_mask(step.box, shape)
    if step.lost:
        predicted = np.zeros(shape, bool)
    actual = truth.region(shape)
    region = region_scores(predicted, actual)
    if step.box is not None:
        bx, by = centre(step.box)
        gx, gy = centre(truth.box)
        otb_error = math.hypot(bx - gx, by - gy)
    else:
        otb_error = NAN
    return FrameScore(
        scored=True,
        truth_x=tx,
        truth_y=ty,
        centroid_error=centroid_error,
        inside=is_inside,
        otb_center_error=otb_error,
        iou=0.0 if step.lost else box_iou(step.box, truth.box),
        davis_j=region["iou"] if truth.mask is not None else NAN,
        davis_f=boundary_f(predicted, truth.mask) if truth.mask is not None else NAN,
        f=region["f"],
        precision=region["precision"],
        recall=region["recall"],
        tp_pct=region["tp_pct"],
        fp_pct=region["fp_pct"],
        fn_pct=region["fn_pct"],
        **common,
    )


_MEASURES = tuple(
    f.name
    for f in fields(FrameScore)
    if f.type == "float" and f.name not in ("x", "y", "truth_x", "truth_y", "seconds")
)
"""The per-frame measures that are NaN on a frame without truth."""


def trajectory_stats(points: Sequence[Sequence[float]]) -> dict:
    """Mean, min, max (each ``[x, y]``) and 2x2 covariance of a trajectory (papers/001
    Tables 8-10), over its finite points. The covariance is the sample covariance
    (n − 1); it is all zeros for one point. No point: every value None."""
    array = np.asarray(points, float).reshape(-1, 2)
    array = array[np.isfinite(array).all(axis=1)]
    n = len(array)
    if n == 0:
        return {"n": 0, "mean": None, "min": None, "max": None, "cov": None}
    cov = np.cov(array, rowvar=False) if n > 1 else np.zeros((2, 2))
    return {
        "n": n,
        "mean": array.mean(axis=0).tolist(),
        "min": array.min(axis=0).tolist(),
        "max": array.max(axis=0).tolist(),
        "cov": cov.tolist(),
    }


def line_fit(points: Sequence[Sequence[float]]) -> dict:
    """Least-squares line y = a x + b through the finite points, with the RMS of y − (a x + b).

    With fewer than two points, or no spread in x (a vertical path), slope and intercept are
    None and ``rms_residual`` is the RMS distance to the vertical line x = mean x (None
    without points).
    """
    array = np.asarray(points, float).reshape(-1, 2)
    array = array[np.isfinite(array).all(axis=1)]
    n = len(array)
    if n == 0:
        return {"n": 0, "slope": None, "intercept": None, "rms_residual": None}
    x, y = array[:, 0], array[:, 1]
    spread = float(np.sum((x - x.mean()) ** 2))
    if n < 2 or spread <= 1e-12 * max(1.0, float(np.sum(x**2))):
        return {"n": n, "slope": None, "intercept": None, "rms_residual": float(np.sqrt(np.mean((x - x.mean()) ** 2)))}
    slope = float(np.sum((x - x.mean()) * (y - y.mean())) / spread)
    intercept = float(y.mean() - slope * x.mean())
    residual = y - (slope * x + intercept)
    return {"n": n, "slope": slope, "intercept": intercept, "rms_residual": float(np.sqrt(np.mean(residual**2)))}


def _mean(values) -> float | None:
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else None


def _at(curve: np.ndarray, thresholds: np.ndarray, value: float) -> float:
    return float(curve[int(np.flatnonzero(thresholds == value)[0])])


SCORER = "otb-davis-gaze/2"
"""The scorer's conventions and version, recorded in every summary (``scorer``); summaries
without it were written by the first scorer (see :func:`brainprog.tracking.outputs.read_summary`)."""


def summarize(scores: Sequence[FrameScore]) -> dict:
    """Per-sequence summary of per-frame scores (see the module docstring for conventions).

    Keys: ``frames``, ``scored_frames``; OTB: ``otb_precision_20px``, ``otb_precision_curve``
    (0..50 px), ``otb_center_error_px`` (mean), ``otb_success_auc``, ``otb_success_rate``,
    ``otb_success_curve``, ``otb_mean_iou``; DAVIS: ``davis_j``, ``davis_f``, ``davis_jf``
    (their mean), ``davis_region``; gaze: ``inside_rate``, ``centroid_error_px`` (mean),
    ``centroid_precision_20px``, ``centroid_precision_curve``; papers/001's areas: ``mean_f``,
    ``mean_precision``, ``mean_recall``, ``mean_tp_pct``, ``mean_fp_pct``, ``mean_fn_pct``; and
    ``first_estimate_frame`` (BP trackers need no initial box), ``modes`` (frames per tracker
    mode), ``lost_frames``, ``lost_rate``, ``seconds``, ``fps``, ``trajectory``,
    ``truth_trajectory``, ``line_fit``, ``truth_line_fit``, ``scorer``.
    """
    scored = [s for s in scores if s.scored]
    n = len(scored)
    otb = precision_curve([math.inf if s.lost else s.otb_center_error for s in scored])
    gaze = precision_curve([math.inf if s.lost else s.centroid_error for s in scored])
    success = success_curve([s.iou for s in scored])
    seconds = float(sum(s.seconds for s in scores))
    lost = sum(1 for s in scores if s.lost)
    estimate = [(s.x, s.y) for s in scores]
    truth = [(s.truth_x, s.truth_y) for s in scored]
    davis_j, davis_f = _mean([s.davis_j for s in scored]), _mean([s.davis_f for s in scored])
    return {
        "frames": len(scores),
        "scored_frames": n,
        "otb_precision_20px": _at(otb, PRECISION_THRESHOLDS, PRECISION_AT) if n else None,
        "otb_precision_curve": otb.tolist() if n else None,
        "otb_center_error_px": _mean([s.otb_center_error for s in scored]),
        "otb_success_auc": float(success.mean()) if n else None,
        "otb_success_rate": _at(success, SUCCESS_THRESHOLDS, 0.5) if n else None,
        "otb_success_curve": success.tolist() if n else None,
        "otb_mean_iou": _mean([s.iou for s in scored]),
        "davis_j": davis_j,
        "davis_f": davis_f,
        "davis_jf": None if davis_j is None else (davis_j + davis_f) / 2,
        "davis_region": "mask" if any(s.region == "mask" for s in scores) else "box",
        "inside_rate": sum(1 for s in scored if s.inside) / n if n else None,
        "centroid_error_px": _mean([s.centroid_error for s in scored]),
        "centroid_precision_20px": _at(gaze, PRECISION_THRESHOLDS, PRECISION_AT) if n else None,
        "centroid_precision_curve": gaze.tolist() if n else None,
        "mean_f": _mean([s.f for s in scored]),
        "mean_precision": _mean([s.precision for s in scored]),
        "mean_recall": _mean([s.recall for s in scored]),
        "mean_tp_pct": _mean([s.tp_pct for s in scored]),
        "mean_fp_pct": _mean([s.fp_pct for s in scored]),
        "mean_fn_pct": _mean([s.fn_pct for s in scored]),
        "first_estimate_frame": next((s.index for s in scores if not math.isnan(s.x)), None),
        "modes": {mode: sum(1 for s in scores if s.mode == mode) for mode in sorted({s.mode for s in scores})},
        "lost_frames": lost,
        "lost_rate": lost / len(scores) if scores else None,
        "seconds": seconds,
        "fps": len(scores) / seconds if seconds > 0 else None,
        "trajectory": trajectory_stats(estimate),
        "truth_trajectory": trajectory_stats(truth),
        "line_fit": line_fit(estimate),
        "truth_line_fit": line_fit(truth),
        "scorer": SCORER,
    }


def offset_gaze(box: Box | None, offset: tuple[float, float]) -> tuple[float, float] | None:
    """The gaze point ``offset`` (dx, dy) × the box's size away from the centre of ``box``."""
    if box is None:
        return None
    cx, cy = centre(box)
    return cx + offset[0] * box[2], cy + offset[1] * box[3]


class _Scoring:
    """One tracker's per-frame scores as it tracks (what :func:`evaluate` accumulates)."""

    def __init__(self, shape: tuple[int, int], gaze_offset: tuple[float, float] | None):
        self.shape, self.gaze_offset = shape, gaze_offset
        self.scores: list[FrameScore] = []
        self.moved: list[tuple[float, bool]] = []  # (centroid error, inside) of the offset gaze per scored frame

    def add(self, frame: Frame, step: TrackStep) -> None:
        self.scores.append(score_frame(step, frame.truth, self.shape))
        if self.gaze_offset is not None and frame.truth.has_object:
            error, is_inside = gaze_scores(offset_gaze(step.box, self.gaze_offset), step.lost, frame.truth)
            self.moved.append((math.inf if step.lost else error, is_inside))

    def summary(self, source: VideoSource, start_frame: int) -> dict:
        summary = summarize(self.scores)
        summary["skipped"] = source.skipped
        summary["scored_from_frame"] = start_frame
        if self.gaze_offset is not None:
            moved = self.moved
            curve = precision_curve([error for error, _ in moved])
            summary["gaze_offset"] = [float(self.gaze_offset[0]), float(self.gaze_offset[1])]
            summary["inside_rate_offset"] = sum(1 for _, hit in moved if hit) / len(moved) if moved else None
            summary["centroid_precision_20px_offset"] = (
                _at(curve, PRECISION_THRESHOLDS, PRECISION_AT) if moved else None
            )
        return summary


def evaluate(
    tracker: Tracker,
    source: VideoSource,
    *,
    video: AnnotatedVideo | None = None,
    start_frame: int = 0,
    start_box: Box | None = None,
    gaze_offset: tuple[float, float] | None = None,
) -> tuple[list[FrameScore], dict]:
    """Track ``source`` with ``tracker`` from ``start_frame`` (and ``start_box``, see :func:`track`),
    scoring (and optionally rendering) frame by frame.

    Returns the per-frame scores and :func:`summarize`'s summary, plus ``skipped`` and
    ``scored_from_frame``. With ``gaze_offset`` (a teaching-frame offset, see
    :func:`brainprog.tracking.references.gaze_offset`), the summary also holds the gaze
    measures of the point that offset moves from each box's centre:
    ``inside_rate_offset``, ``centroid_precision_20px_offset`` and ``gaze_offset``.
    """
    scoring = _Scoring((source.size[1], source.size[0]), gaze_offset)
    for frame, step in track(tracker, source, start_frame=start_frame, start_box=start_box):
        scoring.add(frame, step)
        if video is not None:
            video.add(frame, step)
    return scoring.scores, scoring.summary(source, start_frame)


def evaluate_all(
    trackers: Sequence[Tracker],
    source: VideoSource,
    *,
    start_frame: int = 0,
    start_box: Box | None = None,
    gaze_offset: tuple[float, float] | None = None,
) -> list[tuple[list[FrameScore], dict]]:
    """:func:`evaluate` of every tracker of ``trackers`` on the same frames, decoded once: the
    trackers take each frame in turn. Returns what :func:`evaluate` returns, per tracker."""
    shape = (source.size[1], source.size[0])
    scorings = [_Scoring(shape, gaze_offset) for _ in trackers]
    copies = itertools.tee(source.frames(start=max(start_frame - 1, 0)), len(trackers))
    streams = [
        track(tracker, frames, start_frame=start_frame, start_box=start_box)
        for tracker, frames in zip(trackers, copies)
    ]
    for steps in zip(*streams):
        for scoring, (frame, step) in zip(scorings, steps):
            scoring.add(frame, step)
    return [(scoring.scores, scoring.summary(source, start_frame)) for scoring in scorings]
