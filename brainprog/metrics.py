"""Every measure of agreement with ground truth, in one place.

Masks: with P the predicted region and G the truth, precision |P∩G|/|P|, recall |P∩G|/|G|,
F = 2PR/(P+R) (α = 1/2, papers/001), each 0 where its denominator is 0; the DAVIS region
similarity J (IoU) and boundary measure F (:func:`boundary_f`, Perazzi et al., CVPR 2016).
Boxes ``(x, y, w, h)``: IoU. Curves follow the OTB conventions (Wu et al., CVPR 2013, as
pysot and got10k compute them): precision at t px is the share of centre errors ≤ t (a NaN
error fails), success at t the share of IoUs > t.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from brainprog.geometry import Box

__all__ = [
    "PRECISION_THRESHOLDS",
    "SUCCESS_THRESHOLDS",
    "PRECISION_AT",
    "BOUNDARY_TOLERANCE",
    "f_from_counts",
    "f_measure",
    "region_scores",
    "boundary_map",
    "boundary_f",
    "box_iou",
    "box_mask",
    "precision_curve",
    "success_curve",
]

PRECISION_THRESHOLDS = np.arange(0, 51, dtype=float)
"""Centre-error thresholds (px) of the precision curve."""
SUCCESS_THRESHOLDS = np.linspace(0.0, 1.0, 21)
"""IoU thresholds of the success curve (OTB)."""
PRECISION_AT = 20.0
"""The reported precision threshold (px)."""
BOUNDARY_TOLERANCE = 0.008
"""DAVIS boundary tolerance, as a share of the image diagonal (8 px at 854x480)."""


def _counts(predicted: np.ndarray, truth: np.ndarray) -> tuple[float, float, float]:
    return (
        float(np.count_nonzero(predicted & truth)),
        float(np.count_nonzero(predicted)),
        float(np.count_nonzero(truth)),
    )


def f_from_counts(overlap: float, n_pred: float, n_true: float) -> tuple[float, float, float]:
    """(F, precision, recall) from |P∩G|, |P| and |G|; 0 where undefined."""
    precision = overlap / n_pred if n_pred else 0.0
    recall = overlap / n_true if n_true else 0.0
    total = precision + recall
    return (2.0 * precision * recall / total if total else 0.0), precision, recall


def f_measure(predicted: np.ndarray, truth: np.ndarray) -> tuple[float, float, float]:
    """(F, precision, recall) of a predicted mask against a truth mask; 0 where undefined."""
    return f_from_counts(*_counts(predicted, truth))


def region_scores(predicted: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """F-measure, precision, recall, IoU and the TP / FP / FN shares (% of |P ∪ G|).

    Every value is 0 where its denominator is 0, except IoU: 1 when both regions are empty
    (the DAVIS convention).
    """
    tp, n_pred, n_true = _counts(predicted, truth)
    f, precision, recall = f_from_counts(tp, n_pred, n_true)
    fp, fn = n_pred - tp, n_true - tp
    union = tp + fp + fn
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


def boundary_map(mask: np.ndarray) -> np.ndarray:
    """The one-pixel boundary of a boolean mask, as the DAVIS toolkit's ``seg2bmap`` draws it.

    A pixel is on the boundary when it differs from its right, lower or lower-right neighbour
    (last row: from its right neighbour; last column: from its lower one; the corner never). Only the
    mask's bounding box, grown by one pixel up and left (whose pixels may differ from a neighbour in
    it) and one down and right (which keeps the image's own last row and column rules), is looked at.
    """
    seg = np.asarray(mask, bool)
    edges = np.zeros_like(seg)
    rows = np.flatnonzero(seg.any(axis=1))
    if rows.size:
        cols = np.flatnonzero(seg.any(axis=0))
        window = (slice(max(rows[0] - 1, 0), rows[-1] + 2), slice(max(cols[0] - 1, 0), cols[-1] + 2))
        edges[window] = _edges(seg[window])
    return edges


def _edges(seg: np.ndarray) -> np.ndarray:
    """:func:`boundary_map`'s rule on the whole of ``seg``."""
    east, south, south_east = np.zeros_like(seg), np.zeros_like(seg), np.zeros_like(seg)
    east[:, :-1] = seg[:, 1:]
    south[:-1, :] = seg[1:, :]
    south_east[:-1, :-1] = seg[1:, 1:]
    edges = (seg ^ east) | (seg ^ south) | (seg ^ south_east)
    edges[-1, :] = seg[-1, :] ^ east[-1, :]
    edges[:, -1] = seg[:, -1] ^ south[:, -1]
    edges[-1, -1] = False
    return edges


def boundary_f(predicted: np.ndarray, truth: np.ndarray, *, tolerance: float = BOUNDARY_TOLERANCE) -> float:
    """DAVIS boundary measure F of a predicted mask against a truth mask (``db_eval_boundary``).

    Boundaries (:func:`boundary_map`) match within a disk of radius ceil(``tolerance`` × the
    image diagonal) px; F = 2PR/(P+R) of the boundary precision P and recall R. An empty
    predicted boundary has P = 1, an empty truth boundary R = 1 (so two empty masks give 1 and
    an empty prediction of a present object gives 0), as in the benchmark's code.
    """
    radius = int(np.ceil(tolerance * np.linalg.norm(predicted.shape)))
    found, actual = boundary_map(predicted), boundary_map(truth)
    n_found, n_actual = int(np.count_nonzero(found)), int(np.count_nonzero(actual))
    if n_found == 0 or n_actual == 0:
        return 1.0 if n_found == n_actual else 0.0
    disk = (np.hypot(*np.mgrid[-radius : radius + 1, -radius : radius + 1]) <= radius).astype(np.uint8)
    # only pixels within the radius of a boundary can match: dilate the window holding both, padded
    rows = np.flatnonzero((found | actual).any(axis=1))
    cols = np.flatnonzero((found | actual).any(axis=0))
    window = (
        slice(max(0, rows[0] - radius), rows[-1] + radius + 1),
        slice(max(0, cols[0] - radius), cols[-1] + radius + 1),
    )
    found, actual = found[window], actual[window]
    near_found = cv2.dilate(found.view(np.uint8), disk, borderType=cv2.BORDER_CONSTANT, borderValue=0).view(bool)
    near_actual = cv2.dilate(actual.view(np.uint8), disk, borderType=cv2.BORDER_CONSTANT, borderValue=0).view(bool)
    precision = np.count_nonzero(found & near_actual) / n_found
    recall = np.count_nonzero(actual & near_found) / n_actual
    return 2.0 * precision * recall / (precision + recall) if precision + recall else 0.0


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
