"""Scoring trackers on videos (DESIGN.md §6): per-frame scores and per-sequence summaries.

Conventions
-----------
* A frame is **scored** when its ground truth shows the object (a non-empty mask or a box).
  Frames without truth (unannotated, or the object absent) get NaN / None metrics and count
  in no denominator except ``frames``, ``lost_rate`` and ``fps``.
* **One truth per frame, for every tracker**: the truth centre is the mask centroid when the
  frame has a mask (DAVIS), the box centre when it has only a box (OTB, box CSVs), whatever
  the tracker reports (a centroid or a box centre). The two differ for objects like a swan
  with a raised neck, where the box centre lies outside the object.
* Centre-location error: Euclidean distance from the estimated position to the truth centre.
  A scored frame without estimate (the tracker has not found the object yet) has error NaN.
* **A lost frame is a miss**: where the tracker reports itself lost, the frame fails the
  inside test, every precision threshold and every success threshold (IoU 0), whatever
  position it kept; its centre error is still recorded (and counts in the mean error).
* The estimate's region is its mask when it has one, else its box; the truth's region is its
  mask when it has one, else its box. On these regions, with P the estimate and G the truth:
  precision |P∩G|/|P|, recall |P∩G|/|G|, F = 2PR/(P+R) (0 when P+R = 0), and the area
  percentages of papers/001 Fig. 11, **as a share of |P ∪ G|** (so TP + FP + FN = 100 %):
  TP = |P∩G|, FP = |P \\ G|, FN = |G \\ P|.
* Box IoU uses the estimate's box (for BP trackers the proto-object's bounding box) and the
  truth box (a mask's bounding box); no estimated box gives IoU 0.
* DAVIS J is the mask IoU, computed only where both the estimate and the truth have masks.
* OTB conventions: precision at t px = share of scored frames with error ≤ t, thresholds
  0..50 px; success(t) = share with IoU > t for 21 thresholds 0, 0.05, ..., 1; the success AUC
  is their mean; ``success_rate`` is success(0.5).
* Undefined summary values (no scored frame, no time measured) are None (JSON null).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from brainprog.datasets.videos import GroundTruth, VideoSource
from brainprog.geometry import Box, centre, mask_centroid
from brainprog.metrics import (
    PRECISION_AT,
    PRECISION_THRESHOLDS,
    box_iou,
    box_mask,
    precision_curve,
    region_scores,
    success_curve,
)
from brainprog.tracking.trackers import Tracker, TrackStep, track

if TYPE_CHECKING:
    from brainprog.tracking.rendering import AnnotatedVideo

NAN = float("nan")


@dataclass(frozen=True)
class FrameScore:
    """Every per-frame quantity (NaN / None where undefined, see the module docstring)."""

    index: int
    scored: bool
    x: float
    y: float
    truth_x: float
    truth_y: float
    box: Box | None
    truth_box: Box | None
    center_error: float
    inside: bool | None
    iou: float
    f: float
    precision: float
    recall: float
    tp_pct: float
    fp_pct: float
    fn_pct: float
    j: float
    lost: bool
    seconds: float
    mode: str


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
    }
    if not truth.has_object:
        return FrameScore(
            scored=False,
            truth_x=NAN,
            truth_y=NAN,
            center_error=NAN,
            inside=None,
            iou=NAN,
            f=NAN,
            precision=NAN,
            recall=NAN,
            tp_pct=NAN,
            fp_pct=NAN,
            fn_pct=NAN,
            j=NAN,
            **common,
        )
    tx, ty = mask_centroid(truth.mask) if truth.mask is not None else centre(truth.box)
    has_estimate = step.position is not None
    predicted = step.mask if step.mask is not None else box_mask(step.box, shape)
    actual = truth.mask if truth.mask is not None else box_mask(truth.box, shape)
    region = region_scores(predicted, actual)
    both_masks = step.mask is not None and truth.mask is not None
    return FrameScore(
        scored=True,
        truth_x=tx,
        truth_y=ty,
        center_error=math.hypot(x - tx, y - ty) if has_estimate else NAN,
        inside=inside(step.position, truth) if has_estimate and not step.lost else False,
        iou=0.0 if step.lost else box_iou(step.box, truth.box),
        f=region["f"],
        precision=region["precision"],
        recall=region["recall"],
        tp_pct=region["tp_pct"],
        fp_pct=region["fp_pct"],
        fn_pct=region["fn_pct"],
        j=region["iou"] if both_masks else NAN,
        **common,
    )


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


def summarize(scores: Sequence[FrameScore]) -> dict:
    """Per-sequence summary of per-frame scores (see the module docstring for conventions).

    Keys: frames, scored_frames, precision_20px, precision_curve (thresholds 0..50 px),
    mean_center_error_px, inside_rate, success_rate, success_auc, success_curve, mean_iou,
    davis_j, mean_f, mean_precision, mean_recall, mean_tp_pct, mean_fp_pct, mean_fn_pct,
    first_estimate_frame (index of the first frame with a position; BP trackers need no
    initial box), modes (frames per tracker mode, e.g. how often re-acquisition acted),
    lost_frames, lost_rate, seconds, fps, trajectory, truth_trajectory, line_fit,
    truth_line_fit.
    """
    scored = [s for s in scores if s.scored]
    n = len(scored)
    precision = precision_curve([math.inf if s.lost else s.center_error for s in scored])
    success = success_curve([s.iou for s in scored])
    seconds = float(sum(s.seconds for s in scores))
    lost = sum(1 for s in scores if s.lost)
    estimate = [(s.x, s.y) for s in scores]
    truth = [(s.truth_x, s.truth_y) for s in scored]
    at = int(np.flatnonzero(PRECISION_THRESHOLDS == PRECISION_AT)[0])
    return {
        "frames": len(scores),
        "scored_frames": n,
        "precision_20px": float(precision[at]) if n else None,
        "precision_curve": precision.tolist() if n else None,
        "mean_center_error_px": _mean([s.center_error for s in scored]),
        "inside_rate": sum(1 for s in scored if s.inside) / n if n else None,
        "success_rate": float(np.mean([s.iou > 0.5 for s in scored])) if n else None,
        "success_auc": float(success.mean()) if n else None,
        "success_curve": success.tolist() if n else None,
        "mean_iou": _mean([s.iou for s in scored]),
        "davis_j": _mean([s.j for s in scored]),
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
    }


def evaluate(
    tracker: Tracker,
    source: VideoSource,
    *,
    video: AnnotatedVideo | None = None,
    start_frame: int = 0,
) -> tuple[list[FrameScore], dict]:
    """Track ``source`` with ``tracker`` from ``start_frame`` (see :func:`track`), scoring (and
    optionally rendering) frame by frame.

    Returns the per-frame scores and :func:`summarize`'s summary, plus ``skipped`` and
    ``scored_from_frame``.
    """
    shape = (source.size[1], source.size[0])
    scores = []
    for frame, step in track(tracker, source, start_frame=start_frame):
        scores.append(score_frame(step, frame.truth, shape))
        if video is not None:
            video.add(frame, step)
    summary = summarize(scores)
    summary["skipped"] = source.skipped
    summary["scored_from_frame"] = start_frame
    return scores, summary
