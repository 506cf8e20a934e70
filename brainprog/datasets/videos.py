"""Video input: frame sources with per-frame ground truth, streamed one frame at a time.

Three layouts open with :func:`open_video`:

* a **DAVIS folder** ``<seq>/frames/*.jpg`` + ``<seq>/masks/*.png`` (same stems);
* an **OTB folder** ``<seq>/img/*.jpg`` + ``<seq>/groundtruth_rect.txt`` (one ``x,y,w,h`` line
  per frame, comma or whitespace separated);
* a **video file** OpenCV reads (``.mp4``, ``.avi``, ...) or a plain folder of frames, with a
  mask folder (``masks=``; for a folder of frames a mask belongs to the frame of the same stem,
  for a video file the i-th mask in name order to the i-th frame) or a CSV of
  boxes (``boxes=``; header ``frame,x,y,w,h``, ``frame`` counted from 0). Without either, a
  sidecar ``<stem>.csv`` or ``<stem>_masks/`` next to the video file is used when present;
  otherwise the frames have no ground truth.

Masks hold 0 (background) and one object value (255 or 1). An empty mask is allowed (the
object is absent, e.g. occluded); such a frame has ``truth.box is None``. A box with a
non-positive width or height, or NaN (OTB's way to mark an absent target), means the same.

Errors are :class:`~brainprog.errors.DataError` naming the file. With ``on_error="skip"``
a frame with an unreadable file or a missing or bad annotation is dropped with a
:class:`~brainprog.datasets.readers.SkippedItemWarning` and counted in :attr:`VideoSource.skipped`.
"""

from __future__ import annotations

import copy
import csv
import io
import math
import re
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from brainprog.datasets.readers import (
    OTB_FRAMES,
    SEQUENCE_FRAMES,
    SEQUENCE_MASKS,
    VIDEO_SUFFIXES,
    ErrorPolicy,
    ItemError,
    OnError,
    is_sequence,
    list_images,
    read_mask,
    read_rgb,
)
from brainprog.errors import DataError
from brainprog.geometry import Box, box_from_mask, centre, mask_centroid
from brainprog.metrics import box_mask
from brainprog.safety import read_text

__all__ = [
    "GroundTruth",
    "Frame",
    "MAX_BOX_COORDINATE",
    "read_boxes_csv",
    "read_otb_groundtruth",
    "read_box_file",
    "drawn_box",
    "box_in_frame",
    "Annotation",
    "VideoSource",
    "FolderSource",
    "FileSource",
    "open_video",
]


@dataclass(frozen=True)
class GroundTruth:
    """The annotation of one frame: an object mask, a box, both, or neither."""

    mask: np.ndarray | None = None
    box: Box | None = None

    @classmethod
    def from_mask(cls, mask: np.ndarray) -> GroundTruth:
        """Truth from a mask; the box is the mask's bounding box (None if empty)."""
        return cls(mask=mask, box=box_from_mask(mask))

    @property
    def has_object(self) -> bool:
        """True when the frame is annotated and the object is present."""
        return self.box is not None

    @property
    def centre(self) -> tuple[float, float] | None:
        """The object's centre: the mask centroid if there is a mask, else the box centre."""
        if self.mask is not None:
            return mask_centroid(self.mask)
        return None if self.box is None else centre(self.box)

    def region(self, shape: tuple[int, int]) -> np.ndarray:
        """The object's pixels in a frame of ``shape`` (H, W): the mask, else the box filled."""
        return self.mask if self.mask is not None else box_mask(self.box, shape)


@dataclass(frozen=True)
class Frame:
    """One decoded frame: its index in the sequence, RGB pixels and ground truth."""

    index: int
    rgb: np.ndarray
    truth: GroundTruth


MAX_BOX_COORDINATE = 1.0e6
"""Largest magnitude of a box coordinate or size, in pixels (finite values beyond it are errors)."""


def _valid_box(values: Sequence[float], where: str = "") -> Box | None:
    x, y, w, h = (float(v) for v in values)
    if not all(math.isfinite(v) for v in (x, y, w, h)) or w <= 0 or h <= 0:
        return None
    if max(abs(x), abs(y), w, h) > MAX_BOX_COORDINATE:
        raise DataError(f"{where}box {x:g},{y:g},{w:g},{h:g} lies beyond +-{MAX_BOX_COORDINATE:g} pixels")
    return x, y, w, h


def read_boxes_csv(path: Path) -> dict[int, Box | None]:
    """Read a CSV of boxes with header ``frame,x,y,w,h``; the key is the frame index."""
    if not path.is_file():
        raise DataError(f"{path}: boxes CSV not found")
    boxes: dict[int, Box | None] = {}
    text = read_text(path, what="boxes CSV", error=DataError)
    with io.StringIO(text, newline="") as handle:
        reader = csv.reader(handle)
        header = [cell.strip().lower() for cell in next(reader, [])]
        if header != ["frame", "x", "y", "w", "h"]:
            raise DataError(f"{path}: line 1: expected the header 'frame,x,y,w,h', got {','.join(header)!r}")
        for row in reader:
            line = reader.line_num
            if not row or all(not cell.strip() for cell in row):
                continue
            try:
                if len(row) != 5:
                    raise ValueError
                if len(row[0].strip()) > 12:
                    raise ValueError
                frame = int(row[0])
                values = [float(cell) for cell in row[1:]]
            except ValueError:
                raise DataError(
                    f"{path}: line {line}: expected 'frame,x,y,w,h' with an integer "
                    f"frame and four numbers, got {','.join(row)!r}"
                ) from None
            if frame < 0:
                raise DataError(f"{path}: line {line}: frame index {frame} is negative")
            if frame in boxes:
                raise DataError(f"{path}: line {line}: frame {frame} appears twice")
            boxes[frame] = _valid_box(values, f"{path}: line {line}: ")
    return boxes


def read_otb_groundtruth(path: Path) -> list[Box | None]:
    """Read OTB's ``groundtruth_rect.txt``: one ``x,y,w,h`` line per frame."""
    if not path.is_file():
        raise DataError(f"{path}: ground-truth file not found")
    boxes: list[Box | None] = []
    text = read_text(path, what="ground-truth file", error=DataError)
    for line_number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        cells = [c for c in re.split(r"[,\s]+", line.strip()) if c]
        try:
            if len(cells) != 4:
                raise ValueError
            values = [float(c) for c in cells]
        except ValueError:
            raise DataError(
                f"{path}: line {line_number}: expected four numbers x,y,w,h, got {line.strip()!r}"
            ) from None
        boxes.append(_valid_box(values, f"{path}: line {line_number}: "))
    return boxes


def read_box_file(path: Path) -> dict[int, Box | None]:
    """Boxes by frame index from a CSV with header ``frame,x,y,w,h`` or an OTB-style
    ``groundtruth_rect.txt`` (one ``x,y,w,h`` line per frame from frame 0); a box of zero size is
    None (the object absent)."""
    text = read_text(Path(path), what="box file", error=DataError)
    first = next((line for line in text.splitlines() if line.strip()), "")
    if first.strip().lower().startswith("frame"):
        return read_boxes_csv(Path(path))
    return dict(enumerate(read_otb_groundtruth(Path(path))))


def drawn_box(values, *, where: str) -> Box:
    """A box a user gave (four finite numbers ``x, y, w, h``, or their text ``"X,Y,W,H"``) with
    ``w, h > 0``; DataError naming ``where`` otherwise."""
    cells = values.split(",") if isinstance(values, str) else values
    try:
        box = tuple(float(v) for v in cells)
    except (TypeError, ValueError):
        box = ()
    if len(box) != 4 or not all(math.isfinite(v) for v in box):
        raise DataError(f"{where}: a box is four finite numbers X,Y,W,H, got {values!r}")
    if box[2] <= 0 or box[3] <= 0:
        raise DataError(f"{where}: a box's width and height must be > 0, got {values!r}")
    return box


def box_in_frame(box: Box, size: tuple[int, int], *, where: str) -> Box:
    """``box`` clipped to a frame of ``size`` (w, h); DataError (``where``: what gave it) when less
    than 2x2 pixels of it lie in the frame."""
    width, height = size
    x0, y0 = max(0.0, box[0]), max(0.0, box[1])
    x1, y1 = min(float(width), box[0] + box[2]), min(float(height), box[1] + box[3])
    if x1 - x0 < 2 or y1 - y0 < 2:
        shown = ",".join(f"{v:g}" for v in box)
        raise DataError(f"{where}: box {shown} lies outside the {width}x{height} frame")
    return x0, y0, x1 - x0, y1 - y0


# An annotation is loaded lazily: a callable taking the frame shape (H, W).
Annotation = Callable[[tuple[int, int]], GroundTruth]


def _no_truth(shape: tuple[int, int]) -> GroundTruth:
    return GroundTruth()


def _mask_truth(path: Path) -> Annotation:
    return lambda shape: GroundTruth.from_mask(read_mask(path, shape=shape, allow_empty=True))


def _box_truth(box: Box | None) -> Annotation:
    return lambda shape: GroundTruth(box=box)


class VideoSource(ABC):
    """A sequence of :class:`Frame` read one at a time (iterate it; it can be iterated again).

    Attributes
    ----------
    name : str
        The sequence name (folder or file stem).
    path : Path
        What was opened.
    size : (int, int)
        Frame ``(width, height)``.
    annotated : bool
        Whether the frames carry ground truth.
    skipped : int
        Frames dropped with ``on_error="skip"``: those found bad when opening plus, after an
        iteration, those found bad while reading.
    """

    def __init__(
        self, path: Path, annotations: dict[int, Annotation], *, annotated: bool, on_error: OnError, skipped: int
    ):
        self.path = path
        self.name = path.stem if path.is_file() else path.name
        self.annotated = annotated
        self.errors = ErrorPolicy(on_error)
        self._annotations = dict(sorted(annotations.items()))
        self._skipped_at_open = skipped
        self.skipped = skipped
        if not self._annotations:
            raise DataError(f"{path}: no frames" + (f" left ({skipped} skipped)" if skipped else ""))
        self.size = self._probe_size()

    def __len__(self) -> int:
        return len(self._annotations)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({str(self.path)!r}, {len(self)} frames, "
            f"{self.size[0]}x{self.size[1]}, {self.skipped} skipped)"
        )

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()

    def twin(self) -> VideoSource:
        """Another reader of the same frames, with its own :attr:`skipped` and error record, for
        another thread to iterate meanwhile."""
        twin = copy.copy(self)
        twin.errors = ErrorPolicy(self.on_error)
        return twin

    def frames(self, *, start: int = 0) -> Iterator[Frame]:
        """The frames from index ``start`` on (those before are not decoded; iterating the source is
        ``frames(start=0)``); :attr:`skipped` then counts the bad ones among those read."""
        self.skipped = self._skipped_at_open
        shape = (self.size[1], self.size[0])
        for index, rgb in self._read_frames(start):
            if rgb is None:
                continue
            try:
                if rgb.shape[:2] != shape:
                    raise ItemError(
                        self._frame_label(index),
                        f"frame is {rgb.shape[1]}x{rgb.shape[0]} but the sequence is {self.size[0]}x{self.size[1]}",
                    )
                truth = self._annotations[index](shape)
            except DataError as exc:
                self._fail(exc)
                continue
            yield Frame(index, rgb, truth)

    @property
    def on_error(self) -> OnError:
        return self.errors.on_error

    def _fail(self, error: DataError, count: int = 1) -> None:
        self.errors.fail(error, count=count)
        self.skipped += count

    @abstractmethod
    def _probe_size(self) -> tuple[int, int]:
        """Frame ``(width, height)``, found when the source is opened."""

    @abstractmethod
    def _read_frames(self, start: int) -> Iterator[tuple[int, np.ndarray | None]]:
        """Yield ``(index, rgb)`` per annotated frame from ``start`` on, ``(index, None)`` after a skipped error."""

    @abstractmethod
    def _frame_label(self, index: int) -> str:
        """How error messages name frame ``index``."""


class FolderSource(VideoSource):
    """Frames stored as image files, one per frame (index = position in name order)."""

    def __init__(self, path: Path, frames: Sequence[Path], annotations: dict[int, Annotation], **kwargs):
        self._frames = list(frames)
        super().__init__(path, annotations, **kwargs)

    def _probe_size(self) -> tuple[int, int]:
        errors = []
        for index in self._annotations:
            try:
                rgb = read_rgb(self._frames[index])
            except DataError as exc:
                if self.on_error == "raise":
                    raise
                errors.append(exc)
                continue
            return rgb.shape[1], rgb.shape[0]
        raise DataError(f"{self.path}: no readable frame (first error: {errors[0]})")

    def _read_frames(self, start: int) -> Iterator[tuple[int, np.ndarray | None]]:
        for index in self._annotations:
            if index < start:
                continue
            try:
                rgb = read_rgb(self._frames[index])
            except DataError as exc:
                self._fail(exc)
                rgb = None
            yield index, rgb

    def _frame_label(self, index: int) -> str:
        return str(self._frames[index])


class FileSource(VideoSource):
    """Frames decoded from a video file with OpenCV (index = decoding order from 0)."""

    def __init__(self, path: Path, frame_count: int, annotations: dict[int, Annotation], **kwargs):
        self._count = frame_count
        super().__init__(path, annotations, **kwargs)

    def _probe_size(self) -> tuple[int, int]:
        capture = _open_capture(self.path)
        try:
            return (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        finally:
            capture.release()

    def _read_frames(self, start: int) -> Iterator[tuple[int, np.ndarray | None]]:
        capture = _open_capture(self.path)
        try:
            for index in range(self._count):
                if index < start:
                    ok, bgr = capture.grab(), True  # demuxed, not converted
                else:
                    ok, bgr = capture.read()
                if not ok or bgr is None:
                    lost = sum(1 for i in self._annotations if i >= index)
                    self._fail(
                        DataError(
                            f"{self.path}: cannot read frame {index} (the file "
                            f"declares {self._count} frames); {lost} frame(s) lost"
                        ),
                        count=lost,
                    )
                    return
                if index >= start and index in self._annotations:
                    yield index, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        finally:
            capture.release()

    def _frame_label(self, index: int) -> str:
        return f"{self.path} frame {index}"


def _open_capture(path: Path) -> cv2.VideoCapture:
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        capture.release()
        raise DataError(f"{path}: OpenCV cannot open this video file")
    return capture


def _warn_or_raise(message: str, on_error: OnError) -> None:
    ErrorPolicy(on_error).fail(DataError(message))


def _by_position(
    label: Path, count: int, truths: Sequence[Annotation], what: str, on_error: OnError
) -> tuple[dict[int, Annotation], int]:
    """Pair frame i with annotation i; return the annotations by frame index and the skips."""
    kept = min(count, len(truths))
    if count != len(truths):
        _warn_or_raise(
            f"{label}: {count} frames but {len(truths)} {what}; every frame needs exactly one annotation", on_error
        )
    return dict(enumerate(truths[:kept])), count - kept


def _by_stem(
    frames: Sequence[Path],
    masks_dir: Path,
    on_error: OnError,
) -> tuple[dict[int, Annotation], int]:
    """Pair frames with the masks of the same stem (DAVIS); return annotations and skips."""
    masks = {m.stem: m for m in list_images(masks_dir)}
    frame_stems = {f.stem for f in frames}
    orphans = sorted(stem for stem in masks if stem not in frame_stems)
    if orphans:
        _warn_or_raise(
            f"{masks[orphans[0]]}: mask has no frame with stem {orphans[0]!r} "
            f"({len(frames)} frames, {len(masks)} masks)",
            on_error,
        )
    annotations, skipped = {}, 0
    for index, frame in enumerate(frames):
        if frame.stem in masks:
            annotations[index] = _mask_truth(masks[frame.stem])
        else:
            _warn_or_raise(f"{frame}: missing annotation: no mask with stem {frame.stem!r} in {masks_dir}", on_error)
            skipped += 1
    return annotations, skipped


def _by_row(csv_path: Path, count: int, on_error: OnError) -> tuple[dict[int, Annotation], int]:
    """Pair frame indices 0..count-1 with the CSV's rows; return annotations and skips."""
    boxes = read_boxes_csv(csv_path)
    beyond = sorted(i for i in boxes if i >= count)
    if beyond:
        _warn_or_raise(
            f"{csv_path}: box for frame {beyond[0]} but the video has {count} frames (0..{count - 1})", on_error
        )
    annotations, skipped = {}, 0
    for index in range(count):
        if index in boxes:
            annotations[index] = _box_truth(boxes[index])
        else:
            _warn_or_raise(f"{csv_path}: missing annotation: no row for frame {index}", on_error)
            skipped += 1
    return annotations, skipped


def _sidecar(path: Path) -> tuple[Path | None, Path | None]:
    """``(<stem>_masks/, <stem>.csv)`` next to a video file, each None when absent."""
    masks = path.with_name(path.stem + "_masks")
    boxes = path.with_suffix(".csv")
    return (masks if masks.is_dir() else None), (boxes if boxes.is_file() else None)


def open_video(
    path: str | Path, *, masks: str | Path | None = None, boxes: str | Path | None = None, on_error: OnError = "raise"
) -> VideoSource:
    """Open a sequence for streaming (see the module docstring for the layouts).

    Parameters
    ----------
    path : str or Path
        A DAVIS or OTB sequence folder, a plain folder of frames, or a video file.
    masks : str or Path, optional
        A folder of per-frame masks (overrides the layout's own annotations).
    boxes : str or Path, optional
        A CSV of boxes ``frame,x,y,w,h`` (overrides the layout's own annotations).
    on_error : {"raise", "skip"}
        Whether a bad frame or annotation raises or is skipped and counted.

    Raises
    ------
    DataError
        The path is missing or unreadable, frame and annotation counts differ, an
        annotation is missing or malformed (``on_error="raise"``), or no frame is left.
    """
    if on_error not in ("raise", "skip"):
        raise ValueError(f"on_error must be 'raise' or 'skip', got {on_error!r}")
    if masks is not None and boxes is not None:
        raise DataError("give either masks or boxes for a video, not both")
    path = Path(path)
    masks = None if masks is None else Path(masks)
    boxes = None if boxes is None else Path(boxes)
    if path.is_file():
        if path.suffix.lower() not in VIDEO_SUFFIXES:
            raise DataError(
                f"{path}: not a video file (expected one of {', '.join(VIDEO_SUFFIXES)}) or a sequence folder"
            )
        capture = _open_capture(path)
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        capture.release()
        if count <= 0:
            raise DataError(f"{path}: the video declares no frames")
        if masks is None and boxes is None:
            masks, boxes = _sidecar(path)
            if masks is not None and boxes is not None:
                raise DataError(
                    f"{path}: both {masks.name}/ and {boxes.name} lie next to it; pass masks= or boxes= to choose"
                )
        if masks is not None:
            annotations, skipped = _by_position(
                masks, count, [_mask_truth(m) for m in list_images(masks)], "masks", on_error
            )
        elif boxes is not None:
            annotations, skipped = _by_row(boxes, count, on_error)
        else:
            annotations, skipped = dict.fromkeys(range(count), _no_truth), 0
        return FileSource(
            path,
            count,
            annotations,
            skipped=skipped,
            annotated=masks is not None or boxes is not None,
            on_error=on_error,
        )
    if not path.is_dir():
        raise DataError(f"{path}: no such video file or sequence folder")
    otb_truth = path / "groundtruth_rect.txt"
    if is_sequence(path):
        frames = list_images(path / SEQUENCE_FRAMES)
    elif (path / OTB_FRAMES).is_dir():
        frames = list_images(path / OTB_FRAMES)
    else:
        frames = list_images(path)
    if masks is not None:
        annotations, skipped = _by_stem(frames, masks, on_error)
    elif boxes is not None:
        annotations, skipped = _by_row(boxes, len(frames), on_error)
    elif is_sequence(path):
        annotations, skipped = _by_stem(frames, path / SEQUENCE_MASKS, on_error)
    elif (path / OTB_FRAMES).is_dir():
        annotations, skipped = _by_position(
            otb_truth, len(frames), [_box_truth(b) for b in read_otb_groundtruth(otb_truth)], "boxes", on_error
        )
    else:
        annotations, skipped = dict.fromkeys(range(len(frames)), _no_truth), 0
    return FolderSource(
        path, frames, annotations, annotated=_no_truth not in annotations.values(), skipped=skipped, on_error=on_error
    )
