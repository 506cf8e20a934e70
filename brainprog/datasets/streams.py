"""Live frame sources: a camera, a stream URL or a video file played at its own frame rate.

:func:`open_stream` takes a SPEC: a camera index (``0``), a stream URL (anything with ``://``:
``rtsp://``, ``http://`` MJPEG, ``file://``), or a video file, which is played in real time — frame
*i* becomes available ``i / fps`` seconds after the first, as a camera would deliver it. A reader
thread takes each frame as it comes. The consumer asks for the next frame when it is free; a
frame that arrives while it is still busy with the previous one is **dropped** and counted
(:attr:`LiveSource.dropped`), so the consumer always works on the newest frame and never falls
behind the source.

A camera or a stream that ends, or that delivers no frame for ``timeout`` seconds (it stalled),
is a :class:`~brainprog.errors.DataError` naming the source; the end of a video file ends the
frames quietly.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2

from brainprog.datasets.readers import VIDEO_SUFFIXES
from brainprog.datasets.videos import Frame, GroundTruth
from brainprog.errors import DataError
from brainprog.safety import STALL_SECONDS

__all__ = ["CapturedFrame", "source_kind", "LiveSource", "open_stream"]


@dataclass(frozen=True)
class CapturedFrame(Frame):
    """A :class:`~brainprog.datasets.videos.Frame` of a live source, with when it arrived.

    Attributes
    ----------
    captured : float
        Wall-clock time (``time.time()``, Unix seconds) the frame became available.
    arrival : float
        The same moment on ``time.perf_counter()``'s clock, for measuring latencies.
    """

    captured: float
    arrival: float


def source_kind(spec: str) -> str:
    """``camera`` (an integer), ``stream`` (a URL: ``://`` in it) or ``file`` (anything else)."""
    text = str(spec).strip()
    if text.isdigit():
        return "camera"
    return "stream" if "://" in text else "file"


class LiveSource:
    """Frames of a camera, stream or video file, read as they come (use :func:`open_stream`).

    Iterate :meth:`frames` once; each :class:`CapturedFrame` carries its index among the frames
    the source delivered (dropped ones included), so gaps show what was dropped.

    Attributes
    ----------
    spec : str
        The SPEC as given.
    kind : str
        ``camera``, ``stream`` or ``file`` (see :func:`source_kind`).
    size : (int, int)
        Frame ``(width, height)`` as the source declares it.
    fps : float or None
        A video file's frame rate (the pace it is played at); None for cameras and streams.
    timeout : float
        Seconds without a frame after which the source counts as stalled.
    read, dropped : int
        Frames delivered by the source so far, and those of them dropped.
    """

    def __init__(self, spec: str, capture: cv2.VideoCapture, *, kind: str, fps: float | None, timeout: float):
        self.spec = str(spec)
        self.kind = kind
        self.fps = fps
        self.timeout = timeout
        self.size = (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        if min(self.size) <= 0:
            capture.release()
            raise DataError(f"{self.spec}: the source declares no frame size")
        self.read = 0
        self.dropped = 0
        self._capture = capture
        self._lock = threading.Condition()
        self._waiting = False  # the consumer is free and waits for a frame
        self._frame: CapturedFrame | None = None
        self._ended: str | None = None  # why the reader stopped, once it has
        self._stop = threading.Event()
        self._reader: threading.Thread | None = None

    def __repr__(self) -> str:
        return f"LiveSource({self.spec!r}, {self.kind}, {self.size[0]}x{self.size[1]})"

    def frames(self) -> Iterator[CapturedFrame]:
        """Start the reader and yield each frame the consumer takes, until :meth:`close` or the file's end.

        Raises
        ------
        DataError
            A camera or stream ended, or no frame came for :attr:`timeout` seconds.
        """
        if self._reader is not None:
            raise RuntimeError("a live source is read once")
        self._reader = threading.Thread(target=self._read, name=f"brainprog-reader {self.spec}", daemon=True)
        self._reader.start()
        try:
            while True:
                frame = self._next()
                if frame is None:
                    return
                yield frame
        finally:
            self.close()

    def close(self) -> None:
        """Stop the reader (it releases the capture when it leaves its current read)."""
        self._stop.set()
        if self._reader is not None and self._reader is not threading.current_thread():
            self._reader.join(timeout=min(1.0, self.timeout))

    def _next(self) -> CapturedFrame | None:
        with self._lock:
            self._waiting = True
            try:
                arrived = self._lock.wait_for(lambda: self._frame is not None or self._ended, self.timeout)
            finally:
                self._waiting = False
            frame, self._frame = self._frame, None
            ended = self._ended
        if frame is not None:
            return frame
        if not arrived:
            raise DataError(
                f"{self.spec}: no frame for {self.timeout:g} s after {self.read} frame(s): the {self.kind} stalled"
            )
        if self.kind == "file":
            return None
        raise DataError(f"{self.spec}: the {self.kind} ended after {self.read} frame(s) ({ended})")

    def _read(self) -> None:
        """The reader thread: hand each frame to a waiting consumer, else drop it."""
        start = None
        try:
            while not self._stop.is_set():
                ok, bgr = self._capture.read()
                if not ok or bgr is None:
                    self._end("no more frames")
                    return
                if self.fps is not None:  # a file: frame i is due i / fps after the first
                    start = time.perf_counter() if start is None else start
                    delay = start + self.read / self.fps - time.perf_counter()
                    if delay > 0 and self._stop.wait(delay):
                        return
                arrival, captured = time.perf_counter(), time.time()
                rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
                with self._lock:
                    if self._stop.is_set():  # the consumer is gone: the frame is neither read nor dropped
                        return
                    index, self.read = self.read, self.read + 1
                    if self._waiting and self._frame is None:
                        self._frame = CapturedFrame(index, rgb, GroundTruth(), captured, arrival)
                        self._lock.notify_all()
                    else:
                        self.dropped += 1
        except cv2.error as exc:
            self._end(f"OpenCV: {str(exc).strip().splitlines()[-1]}")
        finally:
            self._capture.release()

    def _end(self, reason: str) -> None:
        with self._lock:
            self._ended = reason
            self._lock.notify_all()


def open_stream(spec: str | int | Path, *, timeout: float = STALL_SECONDS) -> LiveSource:
    """Open a camera index, a stream URL or a video file as a :class:`LiveSource` (see the module docstring).

    Parameters
    ----------
    spec : str, int or Path
        ``0`` (a camera), ``rtsp://...`` / ``http://...`` (a stream) or a video file's path.
    timeout : float
        Seconds without a frame after which the source counts as stalled (> 0).

    Raises
    ------
    DataError
        The source cannot be opened, or a file is missing, not a video or declares no frame rate.
    """
    if not (isinstance(timeout, (int, float)) and timeout > 0):
        raise ValueError(f"timeout must be > 0 seconds, got {timeout!r}")
    text = str(spec).strip()
    kind = source_kind(text)
    fps = None
    if kind == "camera":
        capture = cv2.VideoCapture(int(text))
    else:
        if kind == "file":
            path = Path(text)
            if not path.is_file():
                raise DataError(f"{text}: no such video file (a camera is an index, a stream a URL)")
            if path.suffix.lower() not in VIDEO_SUFFIXES:
                raise DataError(f"{text}: not a video file (expected one of {', '.join(VIDEO_SUFFIXES)})")
        # FFmpeg's own timeouts a little beyond ours, so that a stall is reported as one
        milliseconds = int(1000 * (timeout + 1))
        options = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, milliseconds, cv2.CAP_PROP_READ_TIMEOUT_MSEC, milliseconds]
        capture = cv2.VideoCapture(text, cv2.CAP_FFMPEG, options)
    if not capture.isOpened():
        capture.release()
        raise DataError(f"{text}: OpenCV cannot open this {kind}")
    if kind == "file":
        fps = float(capture.get(cv2.CAP_PROP_FPS))
        if not 0 < fps <= 1000:
            capture.release()
            raise DataError(f"{text}: the video declares no frame rate to play it at")
    return LiveSource(text, capture, kind=kind, fps=fps, timeout=float(timeout))
