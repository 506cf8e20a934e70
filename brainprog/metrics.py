"""Every measure of agreement with ground truth, in one place.

Masks: with P the predicted region and G the truth, precision |P∩G|/|P|, recall |P∩G|/|G|,
F = 2PR/(P+R) (α = 1/2, papers/001), each 0 where its denominator is 0. Boxes ``(x, y, w, h)``:
IoU. Curves follow the OTB conventions: precision at t px is the share of errors ≤ t (a NaN
error fails), success at t the share of IoUs > t.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from brainprog.geometry import Box

PRECISION_THRESHOLDS = np.arange(0, 51, dtype=float)
"""Centre-error thresholds (px) of the precision curve."""
SUCCESS_THRESHOLDS = np.linspace(0.0, 1.0, 21)
"""IoU thresholds of the success curve (OTB)."""
PRECISION_AT = 20.0
"""The reported precision threshold (px)."""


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
