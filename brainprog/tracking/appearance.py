"""Top-down appearance model of a taught object (papers/000 §5): colour histograms, back-projection, online update.

The model holds two normalised colour histograms, of the object's pixels and of the
background's, in a quantised colour space:

* ``c1c2c3`` (papers/000 §5.2; Gevers and Smeulders 1999): c1 = arctan(R / max(G, B)),
  c2 = arctan(G / max(R, B)), c3 = arctan(B / max(R, G)), each in [0, π/2], shadow and
  illumination invariant; pixels darker than ``dark`` (max channel, 0..255) have no
  reliable chromaticity and share one extra bin;
* ``hsv``: OpenCV's hue, saturation and value.

Back-projection gives every pixel P(object | colour) = h_o / (h_o + h_b) (0.5 where
neither histogram has mass, a colour never seen). The online update is papers/000 Eq. 4,
h(t) = (1 − β)·h(t − 1) + β·h′(t), for both histograms, from the region found in a frame
and the rest of it; a caller guards it (a lost frame must not teach the background).

Files: a versioned JSON document (``format`` = ``brainprog-appearance``), read by a
whitelist of keys and checked value by value; nothing in it is executed.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from brainprog.errors import DataError
from brainprog.records import check_header
from brainprog.safety import read_json_document, write_atomic

__all__ = [
    "FORMAT",
    "VERSION",
    "COLOUR_SPACES",
    "DEFAULT_SPACE",
    "DEFAULT_BINS",
    "DEFAULT_RATE",
    "DEFAULT_DARK",
    "MAX_BINS",
    "MAX_FILE_BYTES",
    "quantise",
    "AppearanceModel",
    "histogram_size",
    "model_from_dict",
    "load_appearance",
    "save_appearance",
]

FORMAT = "brainprog-appearance"
VERSION = 1
COLOUR_SPACES = ("c1c2c3", "hsv")
"""Colour spaces an appearance model may quantise."""
DEFAULT_SPACE = "c1c2c3"
DEFAULT_BINS = 16
"""Bins per channel (papers/000 §5.2: a 16 x 16 x 16 histogram)."""
DEFAULT_RATE = 0.05
"""β of papers/000 Eq. 4 (the paper does not print its value)."""
DEFAULT_DARK = 24
"""c1c2c3: pixels whose largest channel is below this (0..255) go to the dark bin."""
MAX_BINS = 64
MAX_FILE_BYTES = 64 * 1024 * 1024
_KEYS = {"format", "version", "space", "bins", "dark", "rate", "object", "background", "meta"}


def quantise(rgb: np.ndarray, *, space: str, bins: int, dark: int = DEFAULT_DARK) -> np.ndarray:
    """The histogram bin of every pixel of an HxWx3 uint8 RGB image (int32, H x W).

    Bins are ``0 .. bins**3 - 1``; in ``c1c2c3`` bin ``bins**3`` holds the dark pixels.
    """
    if space == "hsv":
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV).astype(np.int32)
        h = np.minimum(hsv[..., 0] * bins // 180, bins - 1)
        s = hsv[..., 1] * bins // 256
        v = hsv[..., 2] * bins // 256
        return (h * bins + s) * bins + v
    if space != "c1c2c3":
        raise ValueError(f"unknown colour space {space!r}; choose one of {', '.join(COLOUR_SPACES)}")
    channels = rgb.astype(np.float32)
    r, g, b = channels[..., 0], channels[..., 1], channels[..., 2]
    scale = np.float32(bins / (math.pi / 2))
    eps = np.float32(1.0)
    index = np.zeros(rgb.shape[:2], np.int32)
    for value, other in ((r, np.maximum(g, b)), (g, np.maximum(r, b)), (b, np.maximum(r, g))):
        c = np.minimum((np.arctan(value / np.maximum(other, eps)) * scale).astype(np.int32), bins - 1)
        index = index * bins + c
    index[rgb.max(axis=2) < dark] = bins**3
    return index


def _histogram(index: np.ndarray, weights: np.ndarray, size: int) -> np.ndarray:
    counts = np.bincount(index[weights], minlength=size).astype(np.float64)
    total = counts.sum()
    return counts / total if total > 0 else counts


@dataclass
class AppearanceModel:
    """Object and background colour histograms (normalised) and how to quantise a pixel.

    Attributes
    ----------
    space : str
        ``c1c2c3`` or ``hsv``.
    bins : int
        Bins per channel.
    dark : int
        Dark-pixel cut of ``c1c2c3`` (unused by ``hsv``).
    rate : float
        β of the online update.
    object, background : ndarray
        Normalised histograms (float64, one value per bin).
    """

    space: str
    bins: int
    dark: int
    rate: float
    object: np.ndarray
    background: np.ndarray

    @property
    def size(self) -> int:
        """Number of bins (``bins**3``, plus the dark bin in ``c1c2c3``)."""
        return histogram_size(self.space, self.bins)

    @classmethod
    def fit(
        cls,
        images: list[np.ndarray],
        masks: list[np.ndarray],
        *,
        space: str = DEFAULT_SPACE,
        bins: int = DEFAULT_BINS,
        dark: int = DEFAULT_DARK,
        rate: float = DEFAULT_RATE,
    ) -> AppearanceModel:
        """Learn the histograms from RGB images and their boolean object masks (same sizes)."""
        if not images or len(images) != len(masks):
            raise ValueError("fit needs as many masks as images, at least one")
        _check(space, bins, dark, rate)
        size = histogram_size(space, bins)
        obj, back = np.zeros(size), np.zeros(size)
        for rgb, mask in zip(images, masks):
            index = quantise(rgb, space=space, bins=bins, dark=dark)
            obj += np.bincount(index[mask], minlength=size)
            back += np.bincount(index[~mask], minlength=size)
        if obj.sum() == 0:
            raise ValueError("the masks hold no object pixel")
        return cls(space, bins, dark, rate, obj / obj.sum(), back / max(back.sum(), 1.0))

    def lookup(self) -> np.ndarray:
        """P(object | bin) for every bin (float32)."""
        total = self.object + self.background
        return np.where(total > 0, self.object / np.where(total > 0, total, 1.0), 0.5).astype(np.float32)

    def quantised(self, rgb: np.ndarray) -> np.ndarray:
        """The histogram bin of every pixel of an RGB image (:func:`quantise` with this model's settings)."""
        return quantise(rgb, space=self.space, bins=self.bins, dark=self.dark)

    def back_project(self, rgb: np.ndarray, *, index: np.ndarray | None = None) -> np.ndarray:
        """P(object | colour) of every pixel of an RGB image (float32 in [0, 1], H x W).

        ``index`` is the image's :meth:`quantised` bins when they are already known.
        """
        return self.lookup()[self.quantised(rgb) if index is None else index]

    def update(self, rgb: np.ndarray, region: np.ndarray, *, index: np.ndarray | None = None) -> None:
        """papers/000 Eq. 4 on both histograms, from ``region`` (object) and the rest of ``rgb``
        (``index``: as in :meth:`back_project`)."""
        index = self.quantised(rgb) if index is None else index
        if region.any():
            self.object = (1 - self.rate) * self.object + self.rate * _histogram(index, region, self.size)
        if not region.all():
            self.background = (1 - self.rate) * self.background + self.rate * _histogram(index, ~region, self.size)

    def copy(self) -> AppearanceModel:
        return AppearanceModel(self.space, self.bins, self.dark, self.rate, self.object.copy(), self.background.copy())

    def to_dict(self, *, meta: dict | None = None) -> dict:
        """The versioned JSON document of this model (histograms as lists)."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "space": self.space,
            "bins": self.bins,
            "dark": self.dark,
            "rate": self.rate,
            "object": [round(float(v), 9) for v in self.object],
            "background": [round(float(v), 9) for v in self.background],
            "meta": meta or {},
        }


def histogram_size(space: str, bins: int) -> int:
    """Bins of a histogram in ``space`` with ``bins`` per channel."""
    return bins**3 + (1 if space == "c1c2c3" else 0)


def _check(space, bins, dark, rate) -> None:
    if space not in COLOUR_SPACES:
        raise ValueError(f"space must be one of {', '.join(COLOUR_SPACES)}, got {space!r}")
    if not (isinstance(bins, int) and not isinstance(bins, bool) and 2 <= bins <= MAX_BINS):
        raise ValueError(f"bins must be an integer in [2, {MAX_BINS}], got {bins!r}")
    if not (isinstance(dark, int) and not isinstance(dark, bool) and 0 <= dark <= 255):
        raise ValueError(f"dark must be an integer in [0, 255], got {dark!r}")
    if not (isinstance(rate, (int, float)) and not isinstance(rate, bool) and 0.0 <= rate <= 1.0):
        raise ValueError(f"rate must be a number in [0, 1], got {rate!r}")


def _histogram_from_json(value, name: str, size: int) -> np.ndarray:
    if not isinstance(value, list) or len(value) != size:
        raise ValueError(f"{name!r} must be a list of {size} numbers")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise ValueError(f"{name!r} holds a value that is not a number")
    array = np.asarray(value, np.float64)
    if not np.isfinite(array).all() or (array < 0).any():
        raise ValueError(f"{name!r} holds a negative or non-finite value")
    if not abs(array.sum() - 1.0) < 1e-3:
        raise ValueError(f"{name!r} must sum to 1 (a normalised histogram), sums to {array.sum():.6g}")
    return array


def model_from_dict(data) -> AppearanceModel:
    """An :class:`AppearanceModel` from its JSON document; ValueError naming the problem."""
    check_header(
        data,
        label="an appearance model",
        what="an appearance model",
        fmt=FORMAT,
        version=VERSION,
        keys=_KEYS,
        optional={"meta"},
    )
    space, bins, dark, rate = data["space"], data["bins"], data["dark"], data["rate"]
    _check(space, bins, dark, rate)
    if not isinstance(data.get("meta", {}), dict):
        raise ValueError("'meta' must be a JSON object")
    size = histogram_size(space, bins)
    return AppearanceModel(
        space,
        bins,
        dark,
        float(rate),
        _histogram_from_json(data["object"], "object", size),
        _histogram_from_json(data["background"], "background", size),
    )


def load_appearance(path: str | Path) -> AppearanceModel:
    """Read an appearance model file; any problem is one :class:`DataError` line naming the file."""
    path = Path(path)
    data = read_json_document(path, what="appearance model", error=DataError, limit=MAX_FILE_BYTES)
    try:
        return model_from_dict(data)
    except ValueError as exc:
        raise DataError(f"{path}: {exc}") from None


def save_appearance(path: str | Path, model: AppearanceModel, *, meta: dict | None = None) -> Path:
    """Write ``model`` as its JSON document (one histogram per line), atomically."""
    document = model.to_dict(meta=meta)
    lines = [f"  {json.dumps(key)}: {json.dumps(value)}" for key, value in document.items()]
    return write_atomic(path, "{\n" + ",\n".join(lines) + "\n}\n")
