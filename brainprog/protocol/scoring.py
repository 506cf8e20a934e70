"""Scoring a detector on an image set exactly as the protocol scores a test fold.

Images and masks are brought to the detector's evaluation resolution the way training
stacks are (:meth:`brainprog.datasets.images.ImageSet.load`), and an evolved program is
scored by the fitness function itself, so re-scoring a run's best program on its test
fold gives the test F the run recorded.
"""

from __future__ import annotations

import numpy as np

from brainprog.ads.saliency import Detection
from brainprog.datasets.images import ImageSet
from brainprog.evolution.fitness import image_scores
from brainprog.metrics import f_measure
from brainprog.tracking.detectors import ADSDetector

__all__ = ["detection_scores", "detector_scores", "score_image_set"]


def detection_scores(detection: Detection, truth: np.ndarray) -> tuple[float, float, float]:
    """(F, precision, recall) of a detection's proto-object; all 0 for a degenerate map, as in training."""
    return (0.0, 0.0, 0.0) if detection.degenerate else f_measure(detection.proto_object, truth)


def detector_scores(detector: ADSDetector, rgb: np.ndarray, truth: np.ndarray) -> tuple[float, float, float]:
    """(F, precision, recall) of one image already at the detector's evaluation resolution."""
    if detector.program is not None:
        return image_scores(detector.program, rgb, truth, detector.params)
    return detection_scores(detector.detect(rgb), truth)


def score_image_set(detector: ADSDetector, image_set: ImageSet) -> dict:
    """Per-image and mean F, precision and recall of a detector on an image set.

    Returns
    -------
    dict
        ``program``, ``resolution`` (None: each image's own size), ``n``, ``mean_f``,
        ``mean_precision``, ``mean_recall``, ``skipped`` and ``images`` (one row per image).
    """
    rows = []
    for index, item in enumerate(image_set):
        rgb, truth = image_set.load(index, resolution=detector.resolution)
        f, p, r = detector_scores(detector, rgb, truth)
        rows.append({"image": item.stem, "f": f, "precision": p, "recall": r})
    n = len(rows)
    return {
        "program": detector.name,
        "resolution": None if detector.resolution is None else list(detector.resolution),
        "n": n,
        # np.mean, as the protocol averages a run's per-image scores, so the means agree to the last bit
        "mean_f": float(np.mean([r["f"] for r in rows])),
        "mean_precision": float(np.mean([r["precision"] for r in rows])),
        "mean_recall": float(np.mean([r["recall"] for r in rows])),
        "skipped": len(image_set.skipped),
        "images": rows,
    }
