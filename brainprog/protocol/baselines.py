"""Non-evolved references scored on the same test folds: Itti-Koch and a central ellipse."""

from __future__ import annotations

import cv2
import numpy as np

from brainprog.ads.itti import itti_detect
from brainprog.ads.saliency import StreamParams
from brainprog.evolution.stacks import ImageStack
from brainprog.metrics import f_measure


def central_ellipse(shape) -> np.ndarray:
    """The sanity floor: a centred ellipse half the image's width and half its height."""
    height, width = shape
    mask = np.zeros(shape, np.uint8)
    cv2.ellipse(mask, (width // 2, height // 2), (max(1, width // 4), max(1, height // 4)), 0, 0, 360, 1, -1)
    return mask.astype(bool)


def baseline_scores(stack: ImageStack, params: StreamParams) -> dict:
    """Mean test F of Itti-Koch and of the central ellipse on an image stack."""
    images, masks = stack.arrays()
    itti = [
        f_measure(itti_detect(np.asarray(img), params).proto_object, np.asarray(m))[0] for img, m in zip(images, masks)
    ]
    ellipse = [f_measure(central_ellipse(m.shape), np.asarray(m))[0] for m in masks]
    return {"itti_test_f": float(np.mean(itti)), "ellipse_test_f": float(np.mean(ellipse))}
