"""A tracker on a live source: one :class:`LiveStep` per processed frame, the form a robot's controller reads.

:class:`LiveTracking` drives any tracker of :mod:`brainprog.tracking.trackers` with the same
per-frame step as a recorded video (:func:`~brainprog.tracking.trackers.track`) over the frames of
a :class:`~brainprog.datasets.streams.LiveSource`, which drops the frames that arrive while the
tracker is busy. It stops after ``max_frames`` processed frames, after ``duration`` seconds, at
the end of a video file, or when its consumer stops iterating (Ctrl-C).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from brainprog.datasets.streams import LiveSource
from brainprog.geometry import Box
from brainprog.tracking.trackers import Tracker, track

__all__ = ["LiveStep", "LiveTracking", "summary_line"]


@dataclass(frozen=True)
class LiveStep:
    """The tracker's output for one processed frame of a live source.

    Attributes
    ----------
    frame : int
        The frame's index among those the source delivered (dropped ones included).
    captured : float
        When the frame became available, Unix seconds (``time.time()``).
    latency : float
        Seconds from the frame's arrival to this result (waiting, decoding excluded, and the step).
    seconds : float
        Seconds the tracker's step took.
    point : (float, float) or None
        The gaze point ``(x, y)`` in frame pixels; None before the object was first found.
    box : (x, y, w, h) or None
        The object's box; None when lost.
    lost : bool
        No fresh measurement of the object on this frame.
    dropped : int
        Frames the source dropped so far.
    """

    frame: int
    captured: float
    latency: float
    seconds: float
    point: tuple[float, float] | None
    box: Box | None
    lost: bool
    dropped: int

    def as_json(self) -> dict:
        """The step as one JSON object: times in ms, positions rounded to 0.01 px."""
        return {
            "frame": self.frame,
            "captured": round(self.captured, 6),
            "latency_ms": round(1e3 * self.latency, 3),
            "step_ms": round(1e3 * self.seconds, 3),
            "point": None if self.point is None else [round(float(v), 2) for v in self.point],
            "box": None if self.box is None else [round(float(v), 2) for v in self.box],
            "lost": bool(self.lost),
            "dropped": self.dropped,
        }


class LiveTracking:
    """``tracker`` following ``source``: iterate it once for the :class:`LiveStep` of every processed frame.

    ``start_box`` is a box on the first processed frame for the trackers that need one (OpenCV's);
    ``max_frames`` and ``duration`` (seconds from the start) end the run. After the iteration,
    :attr:`ended` says why it ended (``max-frames``, ``duration``, ``end of file`` or ``interrupted``) and
    :meth:`summary` gives the counts and latencies.
    """

    def __init__(
        self,
        tracker: Tracker,
        source: LiveSource,
        *,
        start_box: Box | None = None,
        max_frames: int | None = None,
        duration: float | None = None,
    ):
        if max_frames is not None and max_frames < 1:
            raise ValueError(f"max_frames must be >= 1, got {max_frames}")
        if duration is not None and not duration > 0:
            raise ValueError(f"duration must be > 0 seconds, got {duration}")
        self.tracker = tracker
        self.source = source
        self.start_box = start_box
        self.max_frames = max_frames
        self.duration = duration
        self.ended: str | None = None
        self._latencies: list[float] = []
        self._seconds: list[float] = []
        self._started: float | None = None
        self._stopped: float | None = None

    def __iter__(self) -> Iterator[LiveStep]:
        if self._started is not None:
            raise RuntimeError("a live run is iterated once")
        self._started = time.perf_counter()
        frames = self.source.frames()
        try:
            for frame, step in track(self.tracker, frames, start_box=self.start_box):
                done = time.perf_counter()
                self._latencies.append(done - frame.arrival)
                self._seconds.append(step.seconds)
                yield LiveStep(
                    frame.index,
                    frame.captured,
                    done - frame.arrival,
                    step.seconds,
                    step.position,
                    step.box,
                    step.lost,
                    self.source.dropped,
                )
                if self.max_frames is not None and len(self._seconds) >= self.max_frames:
                    self.ended = "max-frames"
                    return
                if self.duration is not None and time.perf_counter() - self._started >= self.duration:
                    self.ended = "duration"
                    return
            self.ended = "end of file"
        except GeneratorExit:
            self.ended = self.ended or "interrupted"
            raise
        except KeyboardInterrupt:
            self.ended = "interrupted"
            raise
        finally:
            self._stopped = time.perf_counter()
            frames.close()

    def summary(self) -> dict:
        """Frames read, processed and dropped, seconds, fps and latencies (median, p95) of the run so far."""
        stopped = self._stopped if self._stopped is not None else time.perf_counter()
        seconds = 0.0 if self._started is None else stopped - self._started
        processed = len(self._seconds)

        def spread(values: list[float]) -> dict:
            if not values:
                return {"median": None, "p95": None}
            return {"median": 1e3 * float(np.median(values)), "p95": 1e3 * float(np.percentile(values, 95))}

        return {
            "source": self.source.spec,
            "kind": self.source.kind,
            "size": list(self.source.size),
            "tracker": self.tracker.name,
            "ended": self.ended,
            "read": self.source.read,
            "processed": processed,
            "dropped": self.source.dropped,
            "seconds": seconds,
            "fps": processed / seconds if seconds > 0 else None,
            "latency_ms": spread(self._latencies),
            "step_ms": spread(self._seconds),
        }


def summary_line(summary: dict) -> str:
    """One readable line of a :meth:`LiveTracking.summary`."""

    def ms(values: dict) -> str:
        return "-" if values["median"] is None else f"median {values['median']:.1f} ms, p95 {values['p95']:.1f} ms"

    fps = "" if summary["fps"] is None else f", {summary['fps']:.1f} fps"
    return (
        f"{summary['source']}: {summary['processed']} of {summary['read']} frames tracked "
        f"({summary['dropped']} dropped) in {summary['seconds']:.2f} s{fps}; "
        f"latency {ms(summary['latency_ms'])}; step {ms(summary['step_ms'])}; ended: {summary['ended']}"
    )
