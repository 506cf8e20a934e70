"""What ``brainprog detect`` writes: a detector run on image files, every stage of the stream as a PNG.

For an image ``NAME``: ``NAME_saliency.png`` (|SM|), ``NAME_{I,O,C,S}.png`` (the conspicuity maps),
``NAME_proto.png`` (the proto-object) and ``NAME_overlay.png`` (the proto-object and peak over
the image, with the ground truth and F when the image has a mask in an image set).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

import cv2
import numpy as np

from brainprog.datasets.readers import list_images, read_mask, read_rgb, write_png
from brainprog.errors import DataError, RunDirError
from brainprog.protocol.scoring import detection_scores
from brainprog.tracking.detectors import ADSDetector
from brainprog.tracking.rendering import overlay, to_png

__all__ = ["detect_to_folder", "image_paths"]


def image_paths(inputs: list[str | Path]) -> list[Path]:
    """The image files of ``inputs``: image files, image folders, or image sets (``images/`` + ``masks/``).

    Raises
    ------
    DataError
        An input that does not exist, or a folder without images.
    """
    paths = []
    for item in map(Path, inputs):
        if item.is_dir() and (item / "images").is_dir() and not list_images(item):
            item = item / "images"
        if item.is_dir():
            found = list_images(item)
            if not found:
                raise DataError(f"{item}: no images in this folder")
            paths += found
        elif item.exists():
            paths.append(item)
        else:
            raise DataError(f"{item}: no such file or folder")
    return paths


def _mask_of(image: Path) -> Path | None:
    """The mask of an image in an image set (``../masks/<stem>.*`` beside ``images/``), or None."""
    masks = image.parent.parent / "masks"
    if image.parent.name != "images" or not masks.is_dir():
        return None
    return next((path for path in list_images(masks) if path.stem == image.stem), None)


def _write_png(path: Path, image) -> None:
    """Write a PNG; a file that could not be written is a one-line error, never a silent success."""
    try:
        write_png(path, image)
    except OSError as exc:
        raise RunDirError(f"{path}: could not be written ({exc.strerror or exc})") from None


def detect_to_folder(paths: list[Path], detector: ADSDetector, out: Path, *, report: TextIO = sys.stdout) -> list[dict]:
    """Run ``detector`` (built with ``all_maps``) on every image of ``paths`` and write its PNGs into ``out``.

    Parameters
    ----------
    paths : list of Path
        Image files (:func:`image_paths`).
    detector : ADSDetector
        The program, with every conspicuity map computed.
    out : Path
        An existing folder.
    report : text stream
        One line per image: its peak, proto-object size and F against its mask.

    Returns
    -------
    list of dict
        Per image: its path, peak, proto-object pixels, whether the saliency map was degenerate,
        its mask and F (None without a mask).
    """
    rows = []
    for path in paths:
        rgb = read_rgb(path)
        found = detector.detect(rgb)
        size = (rgb.shape[1], rgb.shape[0])
        _write_png(
            out / f"{path.stem}_saliency.png",
            cv2.resize(to_png(np.abs(found.saliency)), size, interpolation=cv2.INTER_LINEAR),
        )
        for name, cmap in found.conspicuity.items():
            _write_png(out / f"{path.stem}_{name}.png", cv2.resize(to_png(cmap), size, interpolation=cv2.INTER_LINEAR))
        _write_png(out / f"{path.stem}_proto.png", found.proto_object.astype(np.uint8) * 255)
        mask_path = _mask_of(path)
        truth = None if mask_path is None else read_mask(mask_path, shape=rgb.shape)
        f = None if truth is None else detection_scores(found, truth)[0]
        _write_png(out / f"{path.stem}_overlay.png", overlay(rgb, found.proto_object, found.peak, truth=truth, f=f))
        pixels = int(found.proto_object.sum())
        rows.append(
            {
                "image": str(path),
                "peak": list(found.peak),
                "proto_pixels": pixels,
                "degenerate": found.degenerate,
                "mask": None if mask_path is None else str(mask_path),
                "f": f,
            }
        )
        print(
            f"{path.name}: peak at {found.peak}, proto-object {pixels} px"
            + ("" if f is None else f", F {f:.3f} against {mask_path.name}")
            + (" (degenerate saliency map)" if found.degenerate else ""),
            file=report,
        )
    return rows
