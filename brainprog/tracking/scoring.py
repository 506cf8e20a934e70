"""Scoring trackers on videos (DESIGN.md §6): per-frame metrics, per-sequence summaries, plots.

Conventions
-----------
* A frame is **scored** when its ground truth shows the object (a non-empty mask or a box).
  Frames without truth (unannotated, or the object absent) get NaN / None metrics and count
  in no denominator except ``frames``, ``lost_rate`` and ``fps``.
* Centre-location error: Euclidean distance from the estimated position to the truth centre,
  like with like: when the estimate has a mask (BP trackers: the position is a proto-object
  centroid) and the truth has one, the truth centre is the mask centroid; otherwise (box
  trackers, box truth) it is the truth box centre, as in OTB. The two differ for objects
  like a swan with a raised neck. A scored frame without estimate (the tracker has not found
  the object yet) has error NaN and fails every precision threshold and the inside test.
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

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import cv2
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from brainprog.datasets.videos import Box, Frame, GroundTruth, VideoSource, centre, mask_centroid
from brainprog.tracking.trackers import Tracker, TrackStep, track

PRECISION_THRESHOLDS = np.arange(0, 51, dtype=float)
"""Centre-error thresholds (px) of the precision curve."""
SUCCESS_THRESHOLDS = np.linspace(0.0, 1.0, 21)
"""IoU thresholds of the success curve (OTB)."""
PRECISION_AT = 20.0
"""The reported precision threshold (px)."""
NAN = float("nan")


def box_iou(a: Box | None, b: Box | None) -> float:
    """Intersection over union of two boxes ``(x, y, w, h)``; 0 if either is None or empty."""
    if a is None or b is None:
        return 0.0
    ax, ay, aw, ah = (float(v) for v in a)
    bx, by, bw, bh = (float(v) for v in b)
    iw = max(0.0, min(ax + aw, bx + bw) - max(ax, bx))
    ih = max(0.0, min(ay + ah, by + bh) - max(ay, by))
    inter = iw * ih
    union = max(aw, 0.0) * max(ah, 0.0) + max(bw, 0.0) * max(bh, 0.0) - inter
    return inter / union if union > 0 else 0.0


def box_mask(box: Box | None, shape: tuple[int, int]) -> np.ndarray:
    """A boolean mask of ``shape`` (H, W) with the pixels of ``box`` (rounded, clipped) set."""
    mask = np.zeros(shape, bool)
    if box is not None:
        x0, y0 = max(0, int(round(box[0]))), max(0, int(round(box[1])))
        x1 = min(shape[1], int(round(box[0] + box[2])))
        y1 = min(shape[0], int(round(box[1] + box[3])))
        mask[y0:y1, x0:x1] = True
    return mask


def region_scores(predicted: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """F-measure, precision, recall, IoU and the TP / FP / FN shares (% of |P ∪ G|).

    Every value is 0 where its denominator is 0, except IoU: 1 when both regions are empty
    (the DAVIS convention).
    """
    tp = float(np.count_nonzero(predicted & truth))
    n_pred = float(np.count_nonzero(predicted))
    n_true = float(np.count_nonzero(truth))
    fp, fn = n_pred - tp, n_true - tp
    union = tp + fp + fn
    precision = tp / n_pred if n_pred else 0.0
    recall = tp / n_true if n_true else 0.0
    f = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    share = 100.0 / union if union else 0.0
    return {
        "f": f,
        "precision": precision,
        "recall": recall,
        "iou": tp / union if union else 1.0,
        "tp_pct": tp * share,
        "fp_pct": fp * share,
        "fn_pct": fn * share,
    }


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


def _inside(position: tuple[float, float], truth: GroundTruth) -> bool:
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
    if step.mask is not None and truth.mask is not None:
        tx, ty = mask_centroid(truth.mask)
    else:
        tx, ty = centre(truth.box)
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
        inside=_inside(step.position, truth) if has_estimate else False,
        iou=box_iou(step.box, truth.box),
        f=region["f"],
        precision=region["precision"],
        recall=region["recall"],
        tp_pct=region["tp_pct"],
        fp_pct=region["fp_pct"],
        fn_pct=region["fn_pct"],
        j=region["iou"] if both_masks else NAN,
        **common,
    )


def precision_curve(errors: Sequence[float], thresholds=PRECISION_THRESHOLDS) -> np.ndarray:
    """Share of ``errors`` ≤ each threshold (NaN errors fail); empty input gives zeros."""
    errors = np.asarray(errors, float)
    if errors.size == 0:
        return np.zeros(len(thresholds))
    finite = np.where(np.isnan(errors), np.inf, errors)
    return (finite[None, :] <= np.asarray(thresholds, float)[:, None]).mean(axis=1)


def success_curve(ious: Sequence[float], thresholds=SUCCESS_THRESHOLDS) -> np.ndarray:
    """Share of ``ious`` > each threshold (OTB); empty input gives zeros."""
    ious = np.asarray(ious, float)
    if ious.size == 0:
        return np.zeros(len(thresholds))
    return (ious[None, :] > np.asarray(thresholds, float)[:, None]).mean(axis=1)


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
    precision = precision_curve([s.center_error for s in scored])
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
) -> tuple[list[FrameScore], dict]:
    """Track ``source`` with ``tracker``, scoring (and optionally rendering) frame by frame.

    Returns the per-frame scores and :func:`summarize`'s summary, plus ``skipped``.
    """
    shape = (source.size[1], source.size[0])
    scores = []
    for frame, step in track(tracker, source):
        scores.append(score_frame(step, frame.truth, shape))
        if video is not None:
            video.add(frame, step)
    summary = summarize(scores)
    summary["skipped"] = source.skipped
    return scores, summary


# -- files ----------------------------------------------------------------------------------

CSV_COLUMNS = (
    "index",
    "scored",
    "x",
    "y",
    "box_x",
    "box_y",
    "box_w",
    "box_h",
    "truth_x",
    "truth_y",
    "truth_box_x",
    "truth_box_y",
    "truth_box_w",
    "truth_box_h",
    "center_error",
    "inside",
    "iou",
    "f",
    "precision",
    "recall",
    "tp_pct",
    "fp_pct",
    "fn_pct",
    "j",
    "lost",
    "mode",
    "seconds",
)


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def write_frames_csv(scores: Sequence[FrameScore], path: str | Path) -> None:
    """One row per frame (columns :data:`CSV_COLUMNS`; empty cell = undefined)."""
    with Path(path).open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        for score in scores:
            row = {f.name: getattr(score, f.name) for f in fields(score)}
            for key in ("box", "truth_box"):
                box = row.pop(key)
                for part, value in zip("xywh", box if box is not None else (None,) * 4):
                    row[f"{key}_{part}"] = value
            writer.writerow([_cell(row[column]) for column in CSV_COLUMNS])


def write_json(summary: dict, path: str | Path) -> None:
    """Write a summary as JSON (NaN becomes null)."""

    def clean(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value

    Path(path).write_text(json.dumps(clean(summary), indent=2) + "\n")


# -- plots ----------------------------------------------------------------------------------


def _save(figure: Figure, path: str | Path) -> None:
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=100, bbox_inches="tight")


def plot_trajectory(
    scores: Sequence[FrameScore], path: str | Path, *, title: str = "", size: tuple[int, int] | None = None
) -> None:
    """Estimated path against the ground-truth centres, in image coordinates (y down)."""
    figure = Figure(figsize=(6, 4.5))
    axes = figure.add_subplot()
    axes.plot([s.truth_x for s in scores], [s.truth_y for s in scores], "g.-", lw=1, ms=3, label="ground truth")
    axes.plot([s.x for s in scores], [s.y for s in scores], "r.-", lw=1, ms=3, label="estimate")
    if size is not None:
        axes.set_xlim(0, size[0])
        axes.set_ylim(size[1], 0)
    else:
        axes.invert_yaxis()
    axes.set_aspect("equal", adjustable="datalim" if size is None else "box")
    axes.set_xlabel("x (px)")
    axes.set_ylabel("y (px)")
    axes.set_title(title or "trajectory")
    axes.legend(loc="best")
    _save(figure, path)


def plot_errors(scores: Sequence[FrameScore], path: str | Path, *, title: str = "") -> None:
    """Centre-location error and box IoU over time; lost frames marked."""
    figure = Figure(figsize=(7, 3.5))
    axes = figure.add_subplot()
    index = [s.index for s in scores]
    axes.plot(index, [s.center_error for s in scores], "b-", lw=1, label="centre error (px)")
    axes.axhline(PRECISION_AT, color="grey", ls=":", lw=1)
    lost = [s.index for s in scores if s.lost]
    if lost:
        axes.plot(lost, [0] * len(lost), "kx", ms=4, label="lost")
    axes.set_ylim(bottom=0)
    axes.set_xlabel("frame")
    axes.set_ylabel("centre error (px)")
    iou_axes = axes.twinx()
    iou_axes.plot(index, [s.iou for s in scores], "m-", lw=0.8, alpha=0.6)
    iou_axes.set_ylim(0, 1)
    iou_axes.set_ylabel("box IoU", color="m")
    axes.set_title(title or "error over time")
    axes.legend(loc="upper left")
    _save(figure, path)


def plot_precision(summary: dict, path: str | Path, *, title: str = "") -> None:
    """The precision curve (share of frames within t px of the truth, t = 0..50)."""
    figure = Figure(figsize=(5, 4))
    axes = figure.add_subplot()
    curve = summary["precision_curve"] or [0.0] * len(PRECISION_THRESHOLDS)
    axes.plot(PRECISION_THRESHOLDS, curve, "b-")
    axes.axvline(PRECISION_AT, color="grey", ls=":", lw=1)
    axes.set_xlim(0, PRECISION_THRESHOLDS[-1])
    axes.set_ylim(0, 1.02)
    axes.set_xlabel("location error threshold (px)")
    axes.set_ylabel("precision")
    value = summary["precision_20px"]
    default = "precision (no scored frame)" if value is None else f"precision at {PRECISION_AT:g} px = {value:.3f}"
    axes.set_title(title or default)
    _save(figure, path)


# -- annotated video ------------------------------------------------------------------------


def annotate(frame: Frame, step: TrackStep) -> np.ndarray:
    """The frame as BGR with the truth (green box / contour), the estimate (red box and
    cross, proto-object contour in yellow) and a status line."""
    image = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR)
    if frame.truth.mask is not None:
        contours, _ = cv2.findContours(frame.truth.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(image, contours, -1, (0, 200, 0), 1)
    if frame.truth.box is not None:
        x, y, w, h = (int(round(v)) for v in frame.truth.box)
        cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), (0, 200, 0), 2)
    if step.mask is not None:
        contours, _ = cv2.findContours(step.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(image, contours, -1, (0, 230, 255), 1)
    if step.box is not None:
        x, y, w, h = (int(round(v)) for v in step.box)
        cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), (0, 0, 255), 2)
    if step.position is not None:
        cv2.drawMarker(
            image, (int(round(step.position[0])), int(round(step.position[1]))), (0, 0, 255), cv2.MARKER_CROSS, 16, 2
        )
    status = f"#{frame.index} {step.mode}{' LOST' if step.lost else ''}"
    cv2.putText(image, status, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3)
    cv2.putText(image, status, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1)
    return image


class AnnotatedVideo:
    """Writes an annotated mp4 (``mp4v``) and a PNG strip of evenly spaced frames, frame by
    frame as tracking goes (nothing but the strip's thumbnails is kept in memory)."""

    def __init__(
        self,
        video_path: str | Path | None,
        strip_path: str | Path | None,
        *,
        size: tuple[int, int],
        frames: int,
        fps: float = 10.0,
        strip_frames: int = 8,
        thumb_width: int = 320,
    ):
        self.strip_path = None if strip_path is None else Path(strip_path)
        self._writer = None
        if video_path is not None:
            self._writer = cv2.VideoWriter(str(video_path), cv2.VideoWriter_fourcc(*"mp4v"), fps, tuple(size))
        count = min(strip_frames, frames)
        self._wanted = set(np.linspace(0, frames - 1, count).round().astype(int).tolist()) if count > 0 else set()
        self._thumb_size = (thumb_width, max(1, round(thumb_width * size[1] / size[0])))
        self._thumbs: list[np.ndarray] = []
        self._position = 0

    def add(self, frame: Frame, step: TrackStep) -> None:
        """Annotate and write one frame."""
        image = annotate(frame, step)
        if self._writer is not None:
            self._writer.write(image)
        if self._position in self._wanted:
            self._thumbs.append(cv2.resize(image, self._thumb_size, interpolation=cv2.INTER_AREA))
        self._position += 1

    def close(self) -> None:
        """Finish the video and write the strip (rows of four thumbnails)."""
        if self._writer is not None:
            self._writer.release()
        if self.strip_path is not None and self._thumbs:
            per_row = 4
            blank = np.zeros_like(self._thumbs[0])
            rows = [self._thumbs[i : i + per_row] for i in range(0, len(self._thumbs), per_row)]
            rows = [np.hstack(row + [blank] * (per_row - len(row))) for row in rows]
            cv2.imwrite(str(self.strip_path), np.vstack(rows))
