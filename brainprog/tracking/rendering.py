"""Pictures of what a detector and a tracker saw: maps as PNG, overlays, annotated frames, video and strip.

Colours (BGR, the same everywhere, each explained by a legend band under the picture): ground
truth green, the tracker's estimate red, the proto-object yellow, the saliency peak cyan.
"""

from __future__ import annotations

import contextlib
import functools
import os
import queue
import tempfile
import threading
from pathlib import Path

import cv2
import numpy as np

from brainprog.datasets.readers import write_png
from brainprog.datasets.videos import Frame
from brainprog.tracking.trackers import TrackStep

__all__ = [
    "TRUTH",
    "ESTIMATE",
    "PROTO_OBJECT",
    "PEAK",
    "TRACKING_LEGEND",
    "FIXATION",
    "SCANPATH",
    "FIXATION_LEGEND",
    "BROWSER_CODECS",
    "browser_codec",
    "legend_band",
    "with_legend",
    "to_png",
    "outline",
    "overlay",
    "annotate",
    "OverlayVideo",
    "draw_fixations",
    "AnnotatedVideo",
    "VIDEO_WIDTH",
]

TRUTH = (0, 200, 0)
ESTIMATE = (0, 0, 255)
PROTO_OBJECT = (0, 230, 255)
PEAK = (255, 255, 0)
TRACKING_LEGEND = (
    ("ground truth", TRUTH),
    ("estimate (box, cross)", ESTIMATE),
    ("proto-object", PROTO_OBJECT),
)
"""The legend of annotated frames and strips."""

FIXATION = (255, 0, 255)
SCANPATH = (255, 160, 0)
FIXATION_LEGEND = (
    ("ground truth", TRUTH),
    ("fixation", FIXATION),
    ("earlier fixations (scanpath)", SCANPATH),
    ("inhibition of return", (0, 0, 160)),
)
"""The legend of fixation overlays."""

BROWSER_CODECS = (("avc1", ".mp4", "H.264"), ("VP80", ".webm", "VP8"))
"""Browser-playable codecs, in order of preference (VP9 is left out: libvpx-vp9 through OpenCV
takes minutes for a short clip)."""


@contextlib.contextmanager
def _quiet_native_stderr():
    """Send what native code (FFmpeg) writes to standard error to the null device meanwhile."""
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _video_writer(path: str | Path, fourcc: str, fps: float, size: tuple[int, int]) -> cv2.VideoWriter:
    with _quiet_native_stderr():
        return cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, tuple(size))


@functools.cache
def browser_codec() -> tuple[str, str, str]:
    """The first of :data:`BROWSER_CODECS` the installed OpenCV can write: (fourcc, suffix, name).

    Probed once per process by writing a tiny clip in a temporary folder (FFmpeg's complaints
    about a missing encoder go to the null device). ``("mp4v", ".mp4", "MPEG-4 Part 2")``, not
    playable in browsers, when none works.
    """
    with tempfile.TemporaryDirectory() as folder:
        for fourcc, suffix, name in BROWSER_CODECS:
            path = os.path.join(folder, f"probe{suffix}")
            writer = _video_writer(path, fourcc, 10.0, (16, 16))
            opened = writer.isOpened()
            if opened:
                writer.write(np.zeros((16, 16, 3), np.uint8))
            writer.release()
            if opened and os.path.getsize(path) > 0:
                return fourcc, suffix, name
    return "mp4v", ".mp4", "MPEG-4 Part 2"


def legend_band(width: int, entries, *, text: str = "") -> np.ndarray:
    """A white band ``width`` px wide explaining ``entries`` ((label, BGR colour), ...) with
    coloured swatches, wrapped over as many rows as it needs; ``text`` follows the entries."""
    scale = float(np.clip(width / 900, 0.35, 0.55))
    font, thickness = cv2.FONT_HERSHEY_SIMPLEX, 1
    line = int(round(28 * scale / 0.55))
    swatch = int(round(line * 0.6))
    items = [(label, colour) for label, colour in entries] + ([(text, None)] if text else [])
    rows, row, used = [], [], 4
    for label, colour in items:
        needed = (swatch + 4 if colour is not None else 0) + cv2.getTextSize(label, font, scale, thickness)[0][0] + 14
        if row and used + needed > width:
            rows.append(row)
            row, used = [], 4
        row.append((label, colour, used))
        used += needed
    rows.append(row)
    band = np.full((line * len(rows) + 4, width, 3), 255, np.uint8)
    for number, row in enumerate(rows):
        middle = 2 + number * line + line // 2
        for label, colour, x in row:
            if colour is not None:
                cv2.rectangle(band, (x, middle - swatch // 2), (x + swatch, middle + swatch // 2), colour, -1)
                cv2.rectangle(band, (x, middle - swatch // 2), (x + swatch, middle + swatch // 2), (60, 60, 60), 1)
                x += swatch + 4
            baseline = middle + cv2.getTextSize(label, font, scale, thickness)[0][1] // 2
            cv2.putText(band, label, (x, baseline), font, scale, (0, 0, 0), thickness, cv2.LINE_AA)
    return band


def with_legend(image: np.ndarray, entries, *, text: str = "") -> np.ndarray:
    """``image`` (BGR) with :func:`legend_band` under it."""
    return np.vstack([image, legend_band(image.shape[1], entries, text=text)])


def to_png(image: np.ndarray) -> np.ndarray:
    """A float map scaled to 0-255 uint8 (constant maps give black)."""
    low, high = float(image.min()), float(image.max())
    scaled = (image - low) / (high - low) if high > low else np.zeros_like(image)
    return (scaled * 255).astype(np.uint8)


def outline(image: np.ndarray, mask: np.ndarray, colour, thickness: int) -> None:
    """Draw the outer contours of ``mask`` on ``image`` (BGR, in place)."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(image, contours, -1, colour, thickness)


def overlay(rgb: np.ndarray, mask: np.ndarray, peak, *, truth: np.ndarray | None = None, f: float | None = None):
    """The image with the proto-object tinted yellow and outlined, its peak marked, the ground
    truth outlined in green when given, and a legend band (with F when given) under it (BGR)."""
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    tinted = bgr.copy()
    tinted[mask] = (0.55 * tinted[mask] + 0.45 * np.array(PROTO_OBJECT)).astype(np.uint8)
    outline(tinted, mask, PROTO_OBJECT, 1)
    entries = [("proto-object", PROTO_OBJECT), ("saliency peak", PEAK)]
    if truth is not None:
        outline(tinted, truth, TRUTH, 2)
        entries.append(("ground truth", TRUTH))
    cv2.drawMarker(tinted, tuple(int(v) for v in peak), PEAK, cv2.MARKER_CROSS, 9, 2)
    return with_legend(tinted, entries, text="" if f is None else f"F = {f:.3f}")


def annotate(frame: Frame, step: TrackStep) -> np.ndarray:
    """The frame as BGR with the truth (green box / contour), the estimate (red box and
    cross, proto-object contour in yellow) and a status line."""
    image = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR)
    if frame.truth.mask is not None:
        outline(image, frame.truth.mask, TRUTH, 1)
    if frame.truth.box is not None:
        x, y, w, h = (int(round(v)) for v in frame.truth.box)
        cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), TRUTH, 2)
    if step.mask is not None:
        outline(image, step.mask, PROTO_OBJECT, 1)
    if step.box is not None:
        x, y, w, h = (int(round(v)) for v in step.box)
        cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), ESTIMATE, 2)
    if step.position is not None:
        cv2.drawMarker(
            image, (int(round(step.position[0])), int(round(step.position[1]))), ESTIMATE, cv2.MARKER_CROSS, 16, 2
        )
    status = f"#{frame.index} {step.mode}{' LOST' if step.lost else ''}"
    cv2.putText(image, status, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3)
    cv2.putText(image, status, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1)
    return image


VIDEO_WIDTH = 480
"""The widest video written (wider frames are scaled down): the VP8 encoder, the longest part of a
``track``, takes about 1.9× longer for a 640-wide frame than for a 480-wide one and 3.4× for an 854-wide
one (``python benchmarks/commands.py``; benchmarks/RESULTS.md, "The whole command, second round")."""


class OverlayVideo:
    """A video in a browser-playable codec (:func:`browser_codec`) of ``size`` (w, h) frames, scaled
    down to at most :data:`VIDEO_WIDTH` wide, with a legend band under each; the file is
    ``video_stem`` plus the codec's suffix (:attr:`path`). Frames are encoded by a thread of
    their own, so the caller goes on meanwhile; :meth:`close` waits for the last one."""

    def __init__(self, video_stem: str | Path, *, size: tuple[int, int], legend, fps: float = 10.0):
        fourcc, suffix, self.codec = browser_codec()
        self.path = Path(video_stem).with_suffix(suffix)
        width = min(size[0], VIDEO_WIDTH)
        self.size = (width, max(2, round(size[1] * width / size[0] / 2) * 2))
        self.band = legend_band(self.size[0], legend)
        self._writer = _video_writer(self.path, fourcc, fps, (self.size[0], self.size[1] + self.band.shape[0]))
        self._queue: queue.Queue = queue.Queue(maxsize=8)
        self._failure: BaseException | None = None
        self._thread = threading.Thread(target=self._encode, name="brainprog-video", daemon=True)
        self._thread.start()

    def add(self, image: np.ndarray) -> None:
        """Write one BGR frame of ``size`` (the legend band is added under it)."""
        if self._failure is not None:
            raise self._failure
        if image.shape[1] != self.size[0]:
            image = cv2.resize(image, self.size, interpolation=cv2.INTER_AREA)
        self._queue.put(np.vstack([image, self.band]))

    def close(self) -> None:
        """Encode what is queued and finish the file."""
        self._queue.put(None)
        self._thread.join()
        self._writer.release()
        if self._failure is not None:
            raise self._failure

    def _encode(self) -> None:
        while (frame := self._queue.get()) is not None:
            if self._failure is None:
                try:
                    self._writer.write(frame)
                except BaseException as exc:  # raised in the caller's thread by add() or close()
                    self._failure = exc


def draw_fixations(rgb: np.ndarray, path, *, ior: np.ndarray | None = None, truth: np.ndarray | None = None):
    """BGR picture of ``rgb`` with the IOR map tinted red, the ground truth outlined, the scanpath
    ``path`` ((x, y), ...) as numbered dots joined by lines, and its last point as the fixation."""
    image = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    if ior is not None:
        shade = cv2.resize(ior.astype(np.float32), (image.shape[1], image.shape[0]), interpolation=cv2.INTER_LINEAR)
        image[..., 2] = np.clip(image[..., 2] + 120 * shade, 0, 255).astype(np.uint8)
        image[..., :2] = (image[..., :2] * (1 - 0.4 * shade[..., None])).astype(np.uint8)
    if truth is not None:
        outline(image, truth, TRUTH, 2)
    points = [(int(round(x)), int(round(y))) for x, y in path]
    for start, end in zip(points, points[1:]):
        cv2.line(image, start, end, SCANPATH, 1, cv2.LINE_AA)
    for number, point in enumerate(points[:-1]):
        cv2.circle(image, point, 4, SCANPATH, -1, cv2.LINE_AA)
        if len(points) <= 40:
            cv2.putText(
                image, str(number + 1), (point[0] + 5, point[1] - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.4, SCANPATH, 1
            )
    if points:
        cv2.drawMarker(image, points[-1], FIXATION, cv2.MARKER_CROSS, 20, 2)
        cv2.circle(image, points[-1], 10, FIXATION, 2, cv2.LINE_AA)
    return image


class AnnotatedVideo:
    """Writes an annotated video in a browser-playable codec (:func:`browser_codec`; the file is
    ``video_stem`` plus the codec's suffix, see :attr:`video_path`) and a PNG strip of evenly
    spaced frames, frame by frame as tracking goes (nothing but the strip's thumbnails is kept in
    memory). Video frames and the strip carry the :data:`TRACKING_LEGEND` band."""

    def __init__(
        self,
        video_stem: str | Path | None,
        strip_path: str | Path | None,
        *,
        size: tuple[int, int],
        frames: int,
        fps: float = 10.0,
        strip_frames: int = 8,
        thumb_width: int = 320,
    ):
        self.strip_path = None if strip_path is None else Path(strip_path)
        self._writer = None
        self.video_path = None
        self.codec = None
        if video_stem is not None:
            self._writer = OverlayVideo(video_stem, size=size, legend=TRACKING_LEGEND, fps=fps)
            self.video_path, self.codec = self._writer.path, self._writer.codec
        count = min(strip_frames, frames)
        self._wanted = set(np.linspace(0, frames - 1, count).round().astype(int).tolist()) if count > 0 else set()
        self._thumb_size = (thumb_width, max(1, round(thumb_width * size[1] / size[0])))
        self._thumbs: list[np.ndarray] = []
        self._position = 0

    def add(self, frame: Frame, step: TrackStep) -> None:
        """Annotate and write one frame."""
        image = annotate(frame, step)
        if self._writer is not None:
            self._writer.add(image)
        if self._position in self._wanted:
            self._thumbs.append(cv2.resize(image, self._thumb_size, interpolation=cv2.INTER_AREA))
        self._position += 1

    def close(self) -> None:
        """Finish the video and write the strip (rows of four thumbnails, a legend band under them)."""
        if self._writer is not None:
            self._writer.close()
        if self.strip_path is not None and self._thumbs:
            per_row = 4
            blank = np.zeros_like(self._thumbs[0])
            rows = [self._thumbs[i : i + per_row] for i in range(0, len(self._thumbs), per_row)]
            rows = [np.hstack(row + [blank] * (per_row - len(row))) for row in rows]
            write_png(self.strip_path, with_legend(np.vstack(rows), TRACKING_LEGEND))
