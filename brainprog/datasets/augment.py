"""Training images altered the way video frames differ from photographs: scale, off-centre crops, blur, brightness.

A photograph shows its object large and central, sharp and well exposed; a frame of a video shows
it at any size, anywhere, often blurred by motion and under another light. :func:`augmented`
adds, for every image, copies with those four departures drawn at random (each copy: one zoom,
one shift, one blur, one gain), the mask warped with the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["Augmentation", "altered", "augmented"]


@dataclass(frozen=True)
class Augmentation:
    """How far a copy departs from its image (every departure drawn uniformly up to its bound).

    Attributes
    ----------
    copies : int
        Altered copies per image (0: none, the images as they are).
    scale : float
        Zoom drawn in [1 / (1 + scale), 1 + scale] about the image centre: the object smaller or larger.
    shift : float
        Translation up to this share of the image's width and height, each way: the object off-centre.
    blur : float
        Gaussian blur sigma up to this many pixels of the evaluation resolution (motion, focus).
    brightness : float
        Pixel values multiplied by a gain in [1 - brightness, 1 + brightness].
    """

    copies: int = 0
    scale: float = 0.5
    shift: float = 0.25
    blur: float = 1.5
    brightness: float = 0.3

    def __post_init__(self):
        if not 0 <= self.copies <= 16:
            raise ValueError(f"augment.copies must lie in [0, 16], got {self.copies}")
        for name, high in (("scale", 4.0), ("shift", 0.5), ("blur", 10.0), ("brightness", 0.9)):
            if not 0.0 <= getattr(self, name) <= high:
                raise ValueError(f"augment.{name} must lie in [0, {high}], got {getattr(self, name)}")


def altered(rgb: np.ndarray, mask: np.ndarray, params: Augmentation, rng: np.random.Generator):
    """One altered copy of ``rgb`` (H x W x 3 uint8) and its ``mask`` (H x W bool), drawn with ``rng``.

    The image's border is repeated where the warp uncovers it; the mask is empty there.
    """
    height, width = mask.shape
    zoom = float(np.exp(rng.uniform(-1.0, 1.0) * np.log1p(params.scale)))
    dx, dy = rng.uniform(-params.shift, params.shift, size=2) * (width, height)
    cx, cy = (width - 1) / 2, (height - 1) / 2
    warp = np.array([[zoom, 0.0, cx - zoom * cx + dx], [0.0, zoom, cy - zoom * cy + dy]])
    image = cv2.warpAffine(rgb, warp, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    moved = cv2.warpAffine(
        mask.astype(np.uint8), warp, (width, height), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT
    )
    sigma = rng.uniform(0.0, params.blur)
    if sigma >= 0.3:
        image = cv2.GaussianBlur(image, (0, 0), sigmaX=sigma, sigmaY=sigma)
    gain = rng.uniform(1.0 - params.brightness, 1.0 + params.brightness)
    image = np.clip(image.astype(np.float32) * gain, 0, 255).astype(np.uint8)
    return image, moved.astype(bool)


def augmented(images: list, masks: list, params: Augmentation, *, rng) -> tuple[list, list]:
    """``images`` and ``masks`` followed by ``params.copies`` altered copies of each (see :func:`altered`).

    A copy whose mask the warp emptied is drawn again (up to ten times, then kept as it is).
    ``rng`` is a seed or a ``numpy.random.Generator``: the same seed gives the same copies.

    Examples
    --------
    >>> import numpy as np
    >>> rgb, mask = np.zeros((40, 60, 3), np.uint8), np.zeros((40, 60), bool)
    >>> mask[10:30, 20:40] = True
    >>> images, masks = augmented([rgb], [mask], Augmentation(copies=2), rng=0)
    >>> len(images), masks[1].shape, bool(masks[2].any())
    (3, (40, 60), True)
    """
    rng = np.random.default_rng(rng)
    extra_images, extra_masks = [], []
    for _ in range(params.copies):
        for rgb, mask in zip(images, masks):
            for _ in range(10):
                image, moved = altered(rgb, mask, params, rng)
                if moved.any() or not mask.any():
                    break
            extra_images.append(image)
            extra_masks.append(moved)
    return list(images) + extra_images, list(masks) + extra_masks
