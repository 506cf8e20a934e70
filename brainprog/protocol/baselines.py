"""Non-evolved references scored on the same test folds: Itti-Koch, a central ellipse and a pixel classifier
(:mod:`brainprog.protocol.pixel_classifier`, imported only when it is wanted: scikit-learn takes a second to load).
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from brainprog.ads.itti import itti_detect
from brainprog.ads.saliency import StreamParams
from brainprog.evolution.fitness import centroid_inside
from brainprog.evolution.stacks import ImageStack
from brainprog.metrics import f_measure

__all__ = ["central_ellipse", "baseline_scores"]


def central_ellipse(shape) -> np.ndarray:
    """The sanity floor: a centred ellipse half the image's width and half its height."""
    height, width = shape
    mask = np.zeros(shape, np.uint8)
    cv2.ellipse(mask, (width // 2, height // 2), (max(1, width // 4), max(1, height // 4)), 0, 0, 360, 1, -1)
    return mask.astype(bool)


def baseline_scores(
    stack: ImageStack, params: StreamParams, *, train: ImageStack | None = None, seed: int = 0, jobs: int = 1
) -> dict:
    """Test-fold means of the baselines: F, and the |SM| peak / mask centroid inside the object.

    Itti-Koch and the central ellipse always; the pixel classifier (with its ms/image) when
    a ``train`` stack is given (its forest grown on ``jobs`` cores).
    """
    images, masks = stack.arrays()
    truths = [np.asarray(m) for m in masks]
    itti = [itti_detect(np.asarray(img), params) for img in images]
    ellipse = [central_ellipse(t.shape) for t in truths]
    scores = {
        "itti_test_f": float(np.mean([f_measure(d.proto_object, t)[0] for d, t in zip(itti, truths)])),
        "ellipse_test_f": float(np.mean([f_measure(e, t)[0] for e, t in zip(ellipse, truths)])),
        "itti_peak_inside": float(np.mean([t[d.peak[1], d.peak[0]] for d, t in zip(itti, truths)])),
        "itti_centroid_inside": float(np.mean([centroid_inside(d.proto_object, t) for d, t in zip(itti, truths)])),
        "ellipse_centroid_inside": float(np.mean([centroid_inside(e, t) for e, t in zip(ellipse, truths)])),
    }
    if train is not None:
        from brainprog.protocol.pixel_classifier import pixel_classifier_masks, train_pixel_classifier

        started = time.perf_counter()
        forest = train_pixel_classifier(train, seed=seed, jobs=jobs)
        training_seconds = time.perf_counter() - started
        predicted, ms = pixel_classifier_masks(forest, stack)
        scores |= {
            "pixel_classifier_test_f": float(np.mean([f_measure(p, t)[0] for p, t in zip(predicted, truths)])),
            "pixel_classifier_centroid_inside": float(
                np.mean([centroid_inside(p, t) for p, t in zip(predicted, truths)])
            ),
            "pixel_classifier_ms_per_image": round(ms, 2),
            "pixel_classifier_training_seconds": round(training_seconds, 2),
        }
    return scores
