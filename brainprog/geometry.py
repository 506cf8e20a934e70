"""Boxes and masks in pixel coordinates: bounding boxes, centres, centroids; NumPy only."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["Box", "box_from_mask", "centre", "mask_centroid"]

Box = tuple[float, float, float, float]
"""An axis-aligned box ``(x, y, w, h)`` in pixels, ``(x, y)`` its top-left corner."""


def box_from_mask(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    """The tight bounding box ``(x, y, w, h)`` of a boolean mask; None when it is empty."""
    ys = np.flatnonzero(mask.any(axis=1))
    if ys.size == 0:
        return None
    xs = np.flatnonzero(mask.any(axis=0))
    return int(xs[0]), int(ys[0]), int(xs[-1] - xs[0] + 1), int(ys[-1] - ys[0] + 1)


def centre(box: Sequence[float]) -> tuple[float, float]:
    """Centre ``(x, y)`` of a box ``(x, y, w, h)``, in the convention that pixel i spans
    [i, i+1) less half a pixel, so a one-pixel box at (x, y) has centre (x, y)."""
    x, y, w, h = box
    return float(x) + (float(w) - 1.0) / 2.0, float(y) + (float(h) - 1.0) / 2.0


def mask_centroid(mask: np.ndarray) -> tuple[float, float] | None:
    """Centroid ``(x̄, ȳ)`` of the True pixels (papers/001 Eq. 9); None when empty.

    Exact integer sums of the row and column counts, so it equals the mean of the True
    pixels' coordinates without listing them.
    """
    count = np.count_nonzero(mask)
    if count == 0:
        return None
    height, width = mask.shape
    x_sum = int(np.count_nonzero(mask, axis=0) @ np.arange(width))
    y_sum = int(np.count_nonzero(mask, axis=1) @ np.arange(height))
    return x_sum / count, y_sum / count
