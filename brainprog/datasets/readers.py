"""Reading data files, one rule each: images, masks, folders of them, DAVIS sequences, bad items.

Every problem with a file is a :class:`ItemError` (a :class:`~brainprog.errors.DataError`)
whose message is one line: the file's path, a colon, and what is wrong with it. Where the
user asked to skip bad items (``on_error="skip"``), an :class:`ErrorPolicy` records and warns
instead of raising.
"""

from __future__ import annotations

import os
import re
import struct
import warnings
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from brainprog.errors import DataError
from brainprog.safety import MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, check_regular_file, quiet_stderr, write_atomic

__all__ = [
    "IMAGE_SUFFIXES",
    "VIDEO_SUFFIXES",
    "OTB_FRAMES",
    "OnError",
    "ItemError",
    "SkippedItemWarning",
    "ErrorPolicy",
    "natural_key",
    "list_images",
    "is_sequence",
    "find_sequences",
    "write_png",
    "REDUCTIONS",
    "read_rgb",
    "read_mask",
]

os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # FFmpeg's own lines (AV_LOG_QUIET): brainprog says what is wrong

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
"""File suffixes (case-insensitive) recognised as images or masks."""
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".wmv")
"""File suffixes (case-insensitive) opened as video files."""
SEQUENCE_FRAMES, SEQUENCE_MASKS = "frames", "masks"
"""A DAVIS-style sequence is a folder with ``frames/`` and ``masks/`` (same stems)."""
OTB_FRAMES = "img"
"""An OTB sequence is a folder with ``img/`` and ``groundtruth_rect.txt``."""

OnError = Literal["raise", "skip"]

REDUCTIONS = {
    1: cv2.IMREAD_COLOR,
    2: cv2.IMREAD_REDUCED_COLOR_2,
    4: cv2.IMREAD_REDUCED_COLOR_4,
    8: cv2.IMREAD_REDUCED_COLOR_8,
}
"""How many times smaller a side :func:`read_rgb` may decode an image, and OpenCV's flag for each."""

_JPEG_SOI = b"\xff\xd8"
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_MAX_FILE_BYTES = 1024 * 1024 * 1024
"""Largest image or mask file read (1 GB)."""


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
        check_regular_file(path, what="image file", error=DataError, limit=_MAX_FILE_BYTES)
    except DataError as exc:
        raise ItemError(path, str(exc).split(": ", 1)[-1]) from None
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ItemError(path, f"cannot read file ({exc.strerror or exc})") from exc
    if not data:
        raise ItemError(path, "file is empty (0 bytes)")
    return data


def _jpeg_info(data: bytes) -> tuple[tuple[int, int] | None, bool]:
    """``((width, height) or None, complete)`` of a JPEG, walking its markers (bytes after the end are ignored)."""
    size, position, end = None, 2, len(data)
    while position + 2 <= end:
        if data[position] != 0xFF:
            return size, False
        marker = data[position + 1]
        if marker == 0xFF:  # fill byte
            position += 1
            continue
        if marker == 0xD9:  # end of image
            return size, True
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:  # standalone markers
            position += 2
            continue
        if position + 4 > end:
            return size, False
        length = struct.unpack(">H", data[position + 2 : position + 4])[0]
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC) and position + 9 <= end:
            height, width = struct.unpack(">HH", data[position + 5 : position + 9])
            size = (width, height)
        position += 2 + length
        if marker == 0xDA:  # start of scan: entropy-coded data up to the next marker that is not RSTn or FF00
            while True:
                position = data.find(b"\xff", position)
                if position < 0 or position + 1 >= end:
                    return size, False
                following = data[position + 1]
                if following == 0x00 or 0xD0 <= following <= 0xD7 or following == 0xFF:
                    position += 1 if following == 0xFF else 2
                    continue
                break
    return size, False


def _header_size(data: bytes) -> tuple[int, int] | None:
    """``(width, height)`` from a PNG, JPEG or BMP header; None for other formats."""
    if data.startswith(_PNG_SIGNATURE) and len(data) >= 24:
        return struct.unpack(">II", data[16:24])
    if data.startswith(b"BM") and len(data) >= 26:
        width, height = struct.unpack("<ii", data[18:26])
        return abs(width), abs(height)
    if data.startswith(_JPEG_SOI):
        return _jpeg_info(data)[0]
    return None


def _check_size(path: Path, width: int, height: int) -> None:
    if max(width, height) > MAX_IMAGE_SIDE or width * height > MAX_IMAGE_PIXELS:
        raise ItemError(
            path,
            f"image is {width}x{height}, beyond the limits of {MAX_IMAGE_SIDE} pixels a side and "
            f"{MAX_IMAGE_PIXELS // 1_000_000} Mpixel (brainprog.safety)",
        )


def _decode(path: Path, flags: int) -> np.ndarray:
    data = _read_bytes(path)
    if data.startswith(_JPEG_SOI) and not _jpeg_info(data)[1]:
        raise ItemError(path, "JPEG file is truncated (no end-of-image marker)")
    size = _header_size(data)
    if size is not None:
        _check_size(path, *size)
    try:
        with quiet_stderr():  # libpng and libjpeg print their own line on a damaged file
            image = cv2.imdecode(np.frombuffer(data, np.uint8), flags | cv2.IMREAD_IGNORE_ORIENTATION)
    except cv2.error:
        image = None
    if image is None or image.size == 0:
        raise ItemError(path, "cannot decode image (corrupt file, not an image, or too large)")
    _check_size(path, image.shape[1], image.shape[0])
    return image


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write ``image`` (BGR or grey, as OpenCV holds it) as a PNG, atomically (:func:`~brainprog.safety.write_atomic`).

    It is encoded in memory, so a full disk is an OSError naming ``path``, never a silent failure
    or libpng's own line.
    """
    ok, png = cv2.imencode(".png", image)
    if not ok:
        raise ValueError(f"{path}: OpenCV cannot encode this image as PNG")
    return write_atomic(path, png.tobytes())


def read_rgb(path: str | Path, *, reduction: int = 1) -> np.ndarray:
    """Read an image file as RGB.

    Grayscale files are replicated to three channels, an alpha channel is dropped and
    16-bit files are scaled to 8 bits. EXIF orientation is ignored, so the pixels are
    those stored in the file, in the same layout as their mask.

    Parameters
    ----------
    path : str or Path
        Any format OpenCV decodes (see :data:`IMAGE_SUFFIXES`).
    reduction : int
        A key of :data:`REDUCTIONS`: decode each side that many times smaller (rounded up), a JPEG
        in its DCT domain by libjpeg (cheaper than a full decode; other pixels than a resize of it).

    Returns
    -------
    numpy.ndarray
        ``uint8`` array of shape ``(H, W, 3)``, channels in RGB order.

    Raises
    ------
    DataError
        The file is missing, empty, truncated or cannot be decoded.
    """
    if reduction not in REDUCTIONS:
        raise ValueError(f"reduction must be one of {', '.join(map(str, REDUCTIONS))}, got {reduction!r}")
    bgr = _decode(Path(path), REDUCTIONS[reduction])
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
    # The distinct values from a 256-bin histogram: the same as np.unique, 4-5x faster on a video frame.
    values = np.flatnonzero(cv2.calcHist([raw], [0], None, [256], [0, 256]).ravel()).tolist()
    if not (set(values) <= {0, 255} or set(values) <= {0, 1}):
        listing = "" if len(values) > 4 else f" ({', '.join(map(str, values))})"
        raise ItemError(
            path,
            f"mask is not binary: it has {len(values)} distinct values{listing}; expected 0 and 255 (or 0 and 1)",
        )
    if values == [0] and not allow_empty:
        raise ItemError(path, "mask is empty (no object pixels)")
    return raw > 0
