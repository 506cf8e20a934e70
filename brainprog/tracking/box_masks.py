"""The object's mask inside a drawn box: what a user who draws one box teaches from.

A filled box teaches the background inside it as "object". :func:`estimate_mask` estimates the
object's pixels instead, by one of :data:`MASK_METHODS`; pixels outside the box are always
background. GrabCut (Rother et al., SIGGRAPH 2004; OpenCV's ``grabCut``) models the colours of a
ring around the box as background and those inside as probably object, and cuts the box by
graph cuts; it runs on the box and its ring shrunk to at most :data:`GRABCUT_SIDE` pixels a side,
and where it keeps less than :data:`MIN_SHARE` of the box (it has taken the object for
background) the inscribed ellipse stands in. These settings were chosen by measuring each
against the true masks of frame 0 of the 15 shared DAVIS sequences (benchmarks/box_masks.py,
benchmarks/RESULTS.md "Teach from one box").
"""

from __future__ import annotations

import cv2
import numpy as np

from brainprog.geometry import Box

__all__ = [
    "MASK_METHODS",
    "DEFAULT_MASK_METHOD",
    "GRABCUT_ITERATIONS",
    "GRABCUT_SIDE",
    "RING",
    "MIN_SHARE",
    "estimate_mask",
]

MASK_METHODS = {
    "grabcut": "GrabCut seeded by the box (a ring around it as background), its largest component",
    "ellipse": "the ellipse inscribed in the box",
    "box": "the whole box",
}
"""Every way of estimating the object's mask from its box."""
DEFAULT_MASK_METHOD = "grabcut"
GRABCUT_ITERATIONS = 5
GRABCUT_SIDE = 320
"""GrabCut's crop (the box and its ring) is shrunk to at most this many pixels a side."""
RING = 0.5
"""The background ring around the box, as a share of the box's size on each side."""
MIN_SHARE = 0.25
"""A GrabCut mask covering less of its box than this falls back to the inscribed ellipse."""


def _clipped(box: Box, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    height, width = shape
    x0, y0 = max(0, int(round(box[0]))), max(0, int(round(box[1])))
    x1 = min(width, max(x0 + 1, int(round(box[0] + box[2]))))
    y1 = min(height, max(y0 + 1, int(round(box[1] + box[3]))))
    return x0, y0, x1, y1


def _largest_component(mask: np.ndarray) -> np.ndarray:
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.view(np.uint8), connectivity=8)
    if count <= 2:
        return mask
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def _ellipse(shape: tuple[int, int], corners: tuple[int, int, int, int]) -> np.ndarray:
    x0, y0, x1, y1 = corners
    ellipse = np.zeros(shape, np.uint8)
    centre = (int(round((x0 + x1 - 1) / 2)), int(round((y0 + y1 - 1) / 2)))
    cv2.ellipse(ellipse, centre, (max(1, (x1 - x0) // 2), max(1, (y1 - y0) // 2)), 0, 0, 360, 1, thickness=-1)
    inside = np.zeros(shape, bool)
    inside[y0:y1, x0:x1] = ellipse[y0:y1, x0:x1].view(bool)
    return inside


def _grabcut(rgb: np.ndarray, corners: tuple[int, int, int, int], seed: int) -> np.ndarray:
    height, width = rgb.shape[:2]
    x0, y0, x1, y1 = corners
    ring_x, ring_y = int(RING * (x1 - x0)), int(RING * (y1 - y0))
    cx0, cy0 = max(0, x0 - ring_x), max(0, y0 - ring_y)
    cx1, cy1 = min(width, x1 + ring_x), min(height, y1 + ring_y)
    crop = rgb[cy0:cy1, cx0:cx1]
    scale = min(1.0, GRABCUT_SIDE / max(crop.shape[:2]))
    if scale < 1.0:
        crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    crop = np.ascontiguousarray(cv2.cvtColor(crop, cv2.COLOR_RGB2BGR))
    labels = np.full(crop.shape[:2], cv2.GC_BGD, np.uint8)
    bx0, by0 = int((x0 - cx0) * scale), int((y0 - cy0) * scale)
    bx1, by1 = int(np.ceil((x1 - cx0) * scale)), int(np.ceil((y1 - cy0) * scale))
    labels[by0:by1, bx0:bx1] = cv2.GC_PR_FGD
    cv2.setRNGSeed(seed)
    models = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.grabCut(crop, labels, None, *models, GRABCUT_ITERATIONS, cv2.GC_INIT_WITH_MASK)
    found = ((labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)).view(np.uint8)
    if scale < 1.0:
        found = cv2.resize(found, (cx1 - cx0, cy1 - cy0), interpolation=cv2.INTER_NEAREST)
    mask = np.zeros((height, width), bool)
    mask[y0:y1, x0:x1] = found[y0 - cy0 : y1 - cy0, x0 - cx0 : x1 - cx0].view(bool)
    return _largest_component(mask) if mask.any() else mask


def estimate_mask(rgb: np.ndarray, box: Box, *, method: str = DEFAULT_MASK_METHOD, seed: int = 0) -> np.ndarray:
    """The object's estimated mask (bool, the frame's size) inside ``box`` on the frame ``rgb``.

    ``method`` is a key of :data:`MASK_METHODS`; GrabCut is seeded with ``seed`` (OpenCV's RNG
    draws its initial colour models), so the same frame and box give the same mask. The mask is
    never empty.
    """
    if method not in MASK_METHODS:
        raise ValueError(f"unknown mask method {method!r}; choose one of {', '.join(MASK_METHODS)}")
    shape = rgb.shape[:2]
    corners = _clipped(box, shape)
    x0, y0, x1, y1 = corners
    if method == "box":
        mask = np.zeros(shape, bool)
        mask[y0:y1, x0:x1] = True
        return mask
    ellipse = _ellipse(shape, corners)
    if method == "ellipse" or min(x1 - x0, y1 - y0) < 4:
        return ellipse if ellipse.any() else estimate_mask(rgb, box, method="box")
    mask = _grabcut(rgb, corners, seed)
    return mask if mask.sum() >= MIN_SHARE * (x1 - x0) * (y1 - y0) else ellipse
