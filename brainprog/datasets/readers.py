"""Reading data files, one rule each: images, masks, folders of them, DAVIS sequences, bad items.

Every problem with a file is a :class:`ItemError` (a :class:`~brainprog.errors.DataError`)
whose message is one line: the file's path, a colon, and what is wrong with it. Where the
user asked to skip bad items (``on_error="skip"``), an :class:`ErrorPolicy` records and warns
instead of raising.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from brainprog.errors import DataError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
"""File suffixes (case-insensitive) recognised as images or masks."""
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".wmv")
"""File suffixes (case-insensitive) opened as video files."""
SEQUENCE_FRAMES, SEQUENCE_MASKS = "frames", "masks"
"""A DAVIS-style sequence is a folder with ``frames/`` and ``masks/`` (same stems)."""
OTB_FRAMES = "img"
"""An OTB sequence is a folder with ``img/`` and ``groundtruth_rect.txt``."""

OnError = Literal["raise", "skip"]

_JPEG_SOI = b"\xff\xd8"
_JPEG_EOI = b"\xff\xd9"
# Bytes that may legitimately follow a JPEG's end-of-image marker (padding, camera trailers).
_JPEG_TRAILER_WINDOW = 4096


class ItemError(DataError):
    """A problem with one file of a data set.

    Parameters
    ----------
    path : Path
        The offending file.
    reason : str
        What is wrong with it, one line.
    """

    def __init__(self, path: Path, reason: str):
        super().__init__(f"{path}: {reason}")
        self.path = Path(path)
        self.reason = reason


class SkippedItemWarning(UserWarning):
    """An item of a data set was dropped because ``on_error="skip"``."""


class ErrorPolicy:
    """Raise a data error, or (``on_error="skip"``) record it in :attr:`skipped` and warn."""

    def __init__(self, on_error: OnError = "raise"):
        if on_error not in ("raise", "skip"):
            raise ValueError(f"on_error must be 'raise' or 'skip', got {on_error!r}")
        self.on_error: OnError = on_error
        self.skipped: list[tuple[Path | None, str]] = []

    def fail(self, error: DataError, *, count: int = 1) -> None:
        """Raise ``error``, or record it (as ``count`` skipped items) and warn."""
        if self.on_error == "raise":
            raise error
        where, reason = (error.path, error.reason) if isinstance(error, ItemError) else (None, str(error))
        self.skipped.extend([(where, reason)] * count)
        warnings.warn(f"skipping {error}", SkippedItemWarning, stacklevel=3)


def natural_key(path: Path) -> list:
    """Sort key that orders ``frame2`` before ``frame10``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def list_images(folder: Path) -> list[Path]:
    """The image files of ``folder`` in natural name order (hidden files and other suffixes ignored).

    Raises
    ------
    DataError
        ``folder`` is not a folder.
    """
    if not folder.is_dir():
        raise DataError(f"{folder}: folder not found")
    files = [
        p for p in folder.iterdir() if p.is_file() and not p.name.startswith(".") and p.suffix.lower() in IMAGE_SUFFIXES
    ]
    return sorted(files, key=natural_key)


def is_sequence(path: Path) -> bool:
    """Whether ``path`` is a DAVIS-style sequence folder (it has ``frames/``)."""
    return (path / SEQUENCE_FRAMES).is_dir()


def find_sequences(folder: Path) -> list[Path]:
    """Sequences in ``folder``: DAVIS or OTB sub-folders and video files, in name order.

    Raises
    ------
    DataError
        ``folder`` is missing or holds no sequence.
    """
    if not folder.is_dir():
        raise DataError(f"{folder}: videos folder not found")
    found = sorted(
        p
        for p in folder.iterdir()
        if (p.is_dir() and (is_sequence(p) or (p / OTB_FRAMES).is_dir()))
        or (p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES)
    )
    if not found:
        raise DataError(f"{folder}: no sequence (sub-folder with {SEQUENCE_FRAMES}/ or {OTB_FRAMES}/, or video file)")
    return found


def _read_bytes(path: Path) -> bytes:
    if not path.exists():
        raise ItemError(path, "file not found")
    if not path.is_file():
        raise ItemError(path, "not a file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ItemError(path, f"cannot read file ({exc.strerror or exc})") from exc
    if not data:
        raise ItemError(path, "file is empty (0 bytes)")
    return data


def _decode(path: Path, flags: int) -> np.ndarray:
    data = _read_bytes(path)
    if data.startswith(_JPEG_SOI) and _JPEG_EOI not in data[-_JPEG_TRAILER_WINDOW:]:
        raise ItemError(path, "JPEG file is truncated (no end-of-image marker)")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), flags | cv2.IMREAD_IGNORE_ORIENTATION)
    if image is None or image.size == 0:
        raise ItemError(path, "cannot decode image (corrupt file or not an image)")
    return image


def _decode(path: Path, flags: int) -> np.ndarray:
    data = _read_bytes(path)
    if data.startswith(_JPEG_SOI) and _JPEG_EOI not in data[-_JPEG_TRAILER_WINDOW:]:
        raise ItemError(path, "JPEG file is truncated (no end-of-image marker)")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), flags | cv2.IMREAD_IGNORE_ORIENTATION)
    if image is None or image.size == 0:
        raise ItemError(path, "cannot decode image (corrupt file or not an image)")
    return image


def read_rgb(path: str | Path) -> np.ndarray:
    """Read an image file as RGB.

    Grayscale files are replicated to three channels, an alpha channel is dropped and
    16-bit files are scaled to 8 bits. EXIF orientation is ignored, so the pixels are
    those stored in the file, in the same layout as their mask.

    Parameters
    ----------
    path : str or Path
        Any format OpenCV decodes (see :data:`IMAGE_SUFFIXES`).

    Returns
    -------
    numpy.ndarray
        ``uint8`` array of shape ``(H, W, 3)``, channels in RGB order.

    Raises
    ------
    DataError
        The file is missing, empty, truncated or cannot be decoded.
    """
    bgr = _decode(Path(path), cv2.IMREAD_COLOR)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def read_mask(path: str | Path, *, shape: tuple[int, ...] | None = None, allow_empty: bool = False) -> np.ndarray:
    """Read a binary object mask.

    The file is read as 8-bit grayscale. Accepted values are 0 (background) and one
    object value, 255 or 1: a mask whose distinct values are a non-empty-object subset of
    {0, 255} or of {0, 1}. Anything else (JPEG compression noise, label maps, 1/255
    masks) is rejected rather than thresholded.

    Parameters
    ----------
    path : str or Path
        The mask file.
    shape : tuple of int, optional
        The image's ``(H, W[, C])`` shape; the mask must have the same height and width.
    allow_empty : bool
        Whether a mask without object pixels is valid: False for image sets (every image
        shows its object), True for video frames (an empty mask says the object is absent).

    Returns
    -------
    numpy.ndarray
        ``bool`` array of shape ``(H, W)``, True on the object.

    Raises
    ------
    DataError
        The file is missing or unreadable, its size differs from ``shape``, it is not
        binary, or it has no object pixels and ``allow_empty`` is False.
    """
    path = Path(path)
    raw = _decode(path, cv2.IMREAD_GRAYSCALE)
    height, width = raw.shape[:2]
    if shape is not None and (height, width) != tuple(shape[:2]):
        raise ItemError(path, f"mask is {width}x{height} but image is {shape[1]}x{shape[0]}")
    values = [int(v) for v in np.unique(raw)]
    if not (set(values) <= {0, 255} or set(values) <= {0, 1}):
        listing = "" if len(values) > 4 else f" ({', '.join(map(str, values))})"
        raise ItemError(
            path,
            f"mask is not binary: it has {len(values)} distinct values{listing}; expected 0 and 255 (or 0 and 1)",
        )
    if values == [0] and not allow_empty:
        raise ItemError(path, "mask is empty (no object pixels)")
    return raw > 0
