"""The pixel classifier: what an image analyst would train instead of evolving a program.

scikit-image's ``multiscale_basic_features`` (intensity, edges, texture at several scales, per colour
channel) and a scikit-learn random forest, trained on the pixels of the training fold. Its object
mask (probability >= 0.5) is scored as a plain mask F, not through the proto-object.
"""

from __future__ import annotations

import time

import numpy as np
from skimage.feature import multiscale_basic_features
from sklearn.ensemble import RandomForestClassifier

from brainprog.evolution.stacks import ImageStack

__all__ = ["PIXELS_PER_IMAGE", "FOREST", "pixel_features", "train_pixel_classifier", "pixel_classifier_masks"]

PIXELS_PER_IMAGE = 500
"""Training pixels drawn per training image (half from the object where it has that many)."""
FOREST = {"n_estimators": 20, "max_depth": 12, "min_samples_leaf": 5}
"""Random-forest settings of the pixel classifier."""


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
