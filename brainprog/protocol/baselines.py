"""Non-evolved references scored on the same test folds: Itti-Koch, a central ellipse and a pixel classifier.

The pixel classifier is what an image analyst would train instead: scikit-image's
``multiscale_basic_features`` (intensity, edges, texture at several scales, per colour
channel) and a scikit-learn random forest, trained on the pixels of the training fold.
Its object mask (probability >= 0.5) is scored as a plain mask F, not through the
proto-object.
"""

from __future__ import annotations

import time

import cv2
import numpy as np
from skimage.feature import multiscale_basic_features
from sklearn.ensemble import RandomForestClassifier

from brainprog.ads.itti import itti_detect
from brainprog.ads.saliency import StreamParams
from brainprog.evolution.fitness import centroid_inside
from brainprog.evolution.stacks import ImageStack
from brainprog.metrics import f_measure

PIXELS_PER_IMAGE = 500
"""Training pixels drawn per training image (half from the object where it has that many)."""
FOREST = {"n_estimators": 20, "max_depth": 12, "min_samples_leaf": 5}
"""Random-forest settings of the pixel classifier."""


def central_ellipse(shape) -> np.ndarray:
    """The sanity floor: a centred ellipse half the image's width and half its height."""
    height, width = shape
    mask = np.zeros(shape, np.uint8)
    cv2.ellipse(mask, (width // 2, height // 2), (max(1, width // 4), max(1, height // 4)), 0, 0, 360, 1, -1)
    return mask.astype(bool)


def pixel_features(rgb: np.ndarray) -> np.ndarray:
    """Per-pixel features of an HxWx3 uint8 image (H x W x features, float32)."""
    return multiscale_basic_features(rgb, channel_axis=-1, sigma_min=1, sigma_max=8).astype(np.float32)


def train_pixel_classifier(stack: ImageStack, *, seed: int, jobs: int = 1) -> RandomForestClassifier:
    """A random forest on :data:`PIXELS_PER_IMAGE` pixels of every image of ``stack``, grown on ``jobs`` cores.

    The forest is the same whatever ``jobs``; it predicts on one core (its ms per image is one core's).
    """
    rng = np.random.default_rng(seed)
    images, masks = stack.arrays()
    rows, labels = [], []
    for rgb, mask in zip(images, masks):
        features = pixel_features(np.asarray(rgb))
        features = features.reshape(-1, features.shape[-1])
        truth = np.asarray(mask).ravel()
        inside, outside = np.flatnonzero(truth), np.flatnonzero(~truth)
        half = PIXELS_PER_IMAGE // 2
        picks = np.concatenate(
            [rng.choice(inside, min(half, inside.size), replace=False), rng.choice(outside, half, replace=False)]
        )
        rows.append(features[picks])
        labels.append(truth[picks])
    forest = RandomForestClassifier(**FOREST, random_state=seed, n_jobs=jobs)
    return forest.fit(np.concatenate(rows), np.concatenate(labels)).set_params(n_jobs=1)


def pixel_classifier_masks(forest: RandomForestClassifier, stack: ImageStack) -> tuple[list, float]:
    """The classifier's object masks of every image of ``stack`` and its mean ms per image (features + forest)."""
    images, _ = stack.arrays()
    masks = []
    started = time.perf_counter()
    for rgb in images:
        features = pixel_features(np.asarray(rgb))
        probability = forest.predict_proba(features.reshape(-1, features.shape[-1]))[:, 1]
        masks.append(probability.reshape(features.shape[:2]) >= 0.5)
    return masks, 1000.0 * (time.perf_counter() - started) / max(1, len(images))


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
