"""Trackers behind one interface (DESIGN.md §5, papers/001 §4).

A brain-programming (BP) tracker, :class:`BPTracker`, composes three parts: a detector (an
artificial dorsal stream run on every frame, :mod:`brainprog.tracking.detectors`), a position
filter (:mod:`brainprog.tracking.filters`) and, optionally, re-acquisition
(:mod:`brainprog.tracking.reacquisition`). It needs **no initial box**. The registry
:data:`TRACKERS` names every tracker:

* ``open``, ``closed``, ``kalman`` — BP trackers with the open-loop, closed-loop
  (papers/001 Eq. 11-13) and Kalman filters;
* ``mil``, ``csrt``, ``kcf``, ``boosting``, ``mosse``, ``medianflow``, ``tld`` — OpenCV's
  trackers that need no downloaded weights, initialised with the first frame's ground-truth
  box (they cannot start without one).

Beside them, the references every comparison shows (:mod:`brainprog.tracking.references`): the
floors :class:`FixedBoxTracker` (the frame centre, the frozen first box), the oracles
:class:`TruthTracker` (reading each frame's truth).

Every tracker reports per frame a position ``(x, y)``, a box ``(x, y, w, h)`` (the
proto-object's bounding box for BP trackers), a mask when it has one (the proto-object), a
lost flag and the time it spent (see :func:`track`).
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import ClassVar

import cv2
import numpy as np

from brainprog.datasets.videos import Frame, GroundTruth, VideoSource
from brainprog.errors import ConfigError, DataError
from brainprog.geometry import Box, centre
from brainprog.programs.committee import committee_to_dict
from brainprog.tracking.attention import (
    COMBINATIONS,
    FRAME_RESIZES,
    GAZE_POINTS,
    Attention,
    load_model,
    model_path,
    with_settings,
)
from brainprog.tracking.detectors import Detector, Measurement, load_detectors, measure_detection
from brainprog.tracking.field import FieldDetector, FieldParams
from brainprog.tracking.filters import ClosedLoop, Kalman, OpenLoop, PositionFilter
from brainprog.tracking.prior import PredictionPrior
from brainprog.tracking.reacquisition import Reacquirer, Reacquisition
from brainprog.tracking.registry import BP_TRACKERS, DEFAULT_KGAIN, TRACKERS

__all__ = [
    "Estimate",
    "TrackStep",
    "Tracker",
    "track",
    "BPTracker",
    "FixedBoxTracker",
    "ORACLES",
    "TruthTracker",
    "OPENCV_TRACKERS",
    "OpenCVTracker",
    "make_tracker",
    "tracker_for",
    "chosen_tracker",
]


@dataclass(frozen=True)
class Estimate:
    """A tracker's output for one frame (see :class:`TrackStep`)."""

    position: tuple[float, float] | None
    box: Box | None
    mask: np.ndarray | None
    lost: bool
    mode: str


@dataclass(frozen=True)
class TrackStep:
    """The output for one frame.

    Attributes
    ----------
    index : int
        The frame's index in its sequence.
    position : (float, float) or None
        Estimated ``(x, y)``; None until the tracker has found the object once.
    box : (x, y, w, h) or None
        Estimated box; None when lost.
    mask : bool array or None
        Estimated object mask (BP trackers: the proto-object); None when unavailable.
    lost : bool
        True when the tracker has no fresh measurement of the object on this frame.
    seconds : float
        Wall time the tracker spent on the frame (detection included, decoding excluded).
    mode : str
        How the estimate came about: ``init`` (ground-truth box), ``detect``, ``window``
        (window search), ``saccade`` (saccade with IOR), ``track`` (OpenCV update) or
        ``lost``.
    """

    index: int
    position: tuple[float, float] | None
    box: Box | None
    mask: np.ndarray | None
    lost: bool
    seconds: float
    mode: str


class Tracker(ABC):
    """One tracker: :meth:`init` on the first frame if :attr:`needs_initial_box`, then
    :meth:`update` on every following frame (use :func:`track` to drive it)."""

    name: ClassVar[str]
    needs_initial_box: ClassVar[bool] = False
    accepts_initial_box: bool = False
    """True for trackers that can start from a given box (``track(start_frame=N)`` gives frame N − 1's)."""
    reads_truth: ClassVar[bool] = False
    """True for the oracles: :func:`track` sets their ``truth`` to each frame's before updating them."""

    def init(self, rgb: np.ndarray, box: Box) -> Estimate:
        """Start on ``rgb`` with the object's box (trackers that need one)."""
        raise NotImplementedError(f"tracker {self.name!r} takes no initial box")

    @abstractmethod
    def update(self, rgb: np.ndarray) -> Estimate:
        """Process one frame and estimate the object."""


def track(
    tracker: Tracker, frames: Iterable[Frame], *, start_frame: int = 0, start_box: Box | None = None
) -> Iterator[tuple[Frame, TrackStep]]:
    """Run ``tracker`` over ``frames``, yielding each frame with its :class:`TrackStep`.

    With ``start_frame`` N ≥ 1, frames before N are not tracked and not yielded; a tracker
    that accepts an initial box is given ``start_box`` (a box the user drew on frame N − 1; from
    frame 0, on frame 0 for the trackers that need one) or else that frame's ground-truth box
    (for a taught model, the last teaching frame's), so every tracker is scored on the same
    frames from N.

    Raises
    ------
    DataError
        The tracker needs an initial box and the first frame (frame N − 1 with ``start_frame``
        N) has no ground-truth object.
    """
    if start_frame < 0:
        raise ValueError(f"start_frame must be >= 0, got {start_frame}")
    started = False
    read = frames.frames(start=max(start_frame - 1, 0)) if isinstance(frames, VideoSource) else frames
    for frame in read:
        if frame.index < start_frame - 1:
            continue
        if frame.index == start_frame - 1:
            if tracker.accepts_initial_box:
                box = start_box if start_box is not None else frame.truth.box
                if box is None:
                    raise DataError(_no_box(tracker, frames, frame))
                tracker.init(frame.rgb, box)
                started = True
            continue
        if tracker.reads_truth:
            tracker.truth = frame.truth
        begin = time.perf_counter()
        if tracker.needs_initial_box and not started:
            box = start_box if start_box is not None else frame.truth.box
            if box is None:
                raise DataError(_no_box(tracker, frames, frame))
            estimate = tracker.init(frame.rgb, box)
        else:
            estimate = tracker.update(frame.rgb)
        seconds = time.perf_counter() - begin
        started = True
        yield (
            frame,
            TrackStep(
                frame.index, estimate.position, estimate.box, estimate.mask, estimate.lost, seconds, estimate.mode
            ),
        )


def _no_box(tracker: Tracker, frames, frame: Frame) -> str:
    where = f"{frames.path}: " if isinstance(frames, VideoSource) else ""
    return (
        f"{where}tracker {tracker.name!r} needs an initial box but "
        f"the first frame ({frame.index}) has no ground-truth object"
    )


# -- brain-programming trackers --------------------------------------------------------------


class BPTracker(Tracker):
    """A detector, a position filter and, optionally, a reacquirer, composed into a tracker.

    With ``attention`` (a taught model's :class:`~brainprog.tracking.attention.Attention`) the
    object is sought in the combined bottom-up/top-down map, gated by the filter's prediction,
    instead of the detector's proto-object; such a tracker accepts an initial box (the last
    taught one) and otherwise starts by searching the whole frame.

    ``gaze`` is the point of the proto-object the filter follows and the tracker reports: its
    centroid (papers/001 Eq. 9), or its peak, the saliency maximum it was spread from (the point an
    experiment's ``peak_inside`` scores). A proto-object that takes in the object with its shadow or
    the ground around it moves its centroid off the object but not its peak. A taught model's gaze
    is its own (:class:`~brainprog.tracking.attention.Localisation`).
    """

    def __init__(
        self,
        name: str,
        detector: Detector | None,
        position_filter: PositionFilter,
        *,
        reacquirer: Reacquirer | None = None,
        attention: Attention | None = None,
        gaze: str = "centroid",
    ):
        if (detector is None) == (attention is None):
            raise ValueError("a BP tracker runs either a detector or a taught model's attention")
        if gaze not in GAZE_POINTS:
            raise ValueError(f"gaze must be one of {', '.join(GAZE_POINTS)}, got {gaze!r}")
        if attention is not None and gaze != "centroid":
            raise ValueError("a taught model's gaze is its localisation's (Localisation.gaze); drop gaze")
        if attention is not None and reacquirer is not None:
            raise ValueError("a taught model re-acquires by itself (whole-frame search); drop reacquire")
        self.name = name
        self.detector = detector
        self.filter = position_filter
        self.reacquirer = reacquirer
        self.attention = attention
        self.gaze = gaze
        self.accepts_initial_box = attention is not None
        self._started = False

    def init(self, rgb: np.ndarray, box: Box) -> Estimate:
        """Start a taught tracker on ``rgb`` at ``box``: the filter starts at the box's centre."""
        if self.attention is None:
            return super().init(rgb, box)
        self.attention.start(box, (rgb.shape[1], rgb.shape[0]))
        self.filter.start(centre(box))
        self._started = True
        return Estimate(centre(box), tuple(box), None, False, "init")

    def _attend(self, rgb: np.ndarray) -> Estimate:
        prediction = self.filter.predict() if self._started else None
        found = self.attention.measure(rgb, prediction)
        if found is None:
            return Estimate(prediction, None, None, True, "lost")
        if not self._started or self.attention.searched:
            self._restart(found)
            return _estimate(found, found.position, "search")
        return _estimate(found, self.filter.correct(found.position), "detect")

    def update(self, rgb: np.ndarray) -> Estimate:
        if self.attention is not None:
            return self._attend(rgb)
        prediction = self.filter.predict() if self._started else None
        if isinstance(self.detector, PredictionPrior):
            self.detector.expect(prediction)
        detection = self.detector.detect(rgb)
        found = measure_detection(detection)
        if not self._started:
            if found is None:
                return Estimate(None, None, None, True, "lost")
            self._restart(found)
            return _estimate(found, self._point(found), "detect")
        if self.reacquirer is None:
            if found is None:
                return Estimate(prediction, None, None, True, "lost")
            return _estimate(found, self.filter.correct(self._point(found)), "detect")
        outcome = self.reacquirer.step(rgb, detection, found, prediction)
        if outcome is None:
            return Estimate(prediction, None, None, True, "lost")
        found, mode = outcome
        if mode == "saccade":
            self._restart(found)
            return _estimate(found, self._point(found), mode)
        return _estimate(found, self.filter.correct(self._point(found)), mode)

    def _point(self, found: Measurement) -> tuple[float, float]:
        """The gaze point of a measurement: its peak with ``gaze='peak'`` (when known), else its centroid."""
        return found.peak if self.gaze == "peak" and found.peak is not None else found.position

    def _restart(self, found: Measurement) -> None:
        self.filter.start(self._point(found))
        self._started = True
        if self.reacquirer is not None:
            self.reacquirer.reset(found)


def _estimate(found: Measurement, position, mode: str) -> Estimate:
    return Estimate((float(position[0]), float(position[1])), found.box, found.mask, False, mode)


# -- baselines -------------------------------------------------------------------------------


class FixedBoxTracker(Tracker):
    """A floor: the same box on every frame (the frozen start box, or a box of its size at the
    frame centre); its gaze point is the box's centre."""

    def __init__(self, name: str, box: Box):
        self.name = name
        self.box = tuple(float(v) for v in box)
        self.point = centre(self.box)

    def update(self, rgb):
        return Estimate(self.point, self.box, None, False, "fixed")


ORACLES = {
    "truth box": "the frame's truth box; gaze at its centre",
    "truth centroid": "gaze at the truth mask's centroid; a box of the start box's size centred there",
    "truth mask": "the truth mask and its box; gaze at the mask's pixel nearest its centroid",
}
"""The oracles by name. ``truth mask`` scores the top of every measure but the distance to the
centroid (its gaze stays inside the mask, which a concave object's centroid can leave), where
``truth centroid`` does; the others show what a tracker outputting a box or a point can reach."""


def _inside_point(truth: GroundTruth) -> tuple[float, float]:
    """The truth's centroid if it lies in the mask, else the mask pixel nearest it (the box centre without a mask)."""
    cx, cy = truth.centre
    if truth.mask is None:
        return cx, cy
    row, col = int(round(cy)), int(round(cx))
    height, width = truth.mask.shape
    if 0 <= row < height and 0 <= col < width and truth.mask[row, col]:
        return cx, cy
    ys, xs = np.nonzero(truth.mask)
    nearest = int(np.argmin((xs - cx) ** 2 + (ys - cy) ** 2))
    return float(xs[nearest]), float(ys[nearest])


class TruthTracker(Tracker):
    """An oracle (:data:`ORACLES`): it reads each frame's ground truth (see :func:`track`)."""

    accepts_initial_box = True
    reads_truth = True

    def __init__(self, name: str):
        if name not in ORACLES:
            raise ValueError(f"unknown oracle {name!r}; choose one of {', '.join(ORACLES)}")
        self.name = name
        self.truth: GroundTruth | None = None
        self._size: tuple[float, float] | None = None

    def init(self, rgb, box):
        self._size = (float(box[2]), float(box[3]))
        return Estimate(centre(box), tuple(box), None, False, "init")

    def update(self, rgb):
        truth = self.truth
        if truth is None or not truth.has_object:
            return Estimate(None, None, None, True, "lost")
        if self.name == "truth box":
            return Estimate(centre(truth.box), truth.box, None, False, "oracle")
        if self.name == "truth mask":
            return Estimate(_inside_point(truth), truth.box, truth.mask, False, "oracle")
        point = truth.centre
        width, height = self._size or truth.box[2:]
        box = (point[0] - (width - 1) / 2, point[1] - (height - 1) / 2, width, height)
        return Estimate(point, box, None, False, "oracle")


_OPENCV_FACTORIES: dict[str, Callable[[], cv2.Tracker]] = {
    "mil": cv2.TrackerMIL_create,
    "csrt": cv2.TrackerCSRT_create,
    "kcf": cv2.TrackerKCF_create,
    "boosting": cv2.legacy.TrackerBoosting_create,
    "mosse": cv2.legacy.TrackerMOSSE_create,
    "medianflow": cv2.legacy.TrackerMedianFlow_create,
    "tld": cv2.legacy.TrackerTLD_create,
}
OPENCV_TRACKERS = tuple(_OPENCV_FACTORIES)
"""OpenCV's trackers that run without downloaded weights (the legacy module's among them)."""


class OpenCVTracker(Tracker):
    """An OpenCV tracker (:data:`OPENCV_TRACKERS`) started from a ground-truth box."""

    needs_initial_box = True
    accepts_initial_box = True

    def __init__(self, name: str):
        if name not in _OPENCV_FACTORIES:
            raise ValueError(f"unknown OpenCV tracker {name!r}")
        self.name = name
        self._tracker: cv2.Tracker | None = None
        self._position: tuple[float, float] | None = None

    def init(self, rgb, box):
        height, width = rgb.shape[:2]
        x0, y0 = max(0, int(round(box[0]))), max(0, int(round(box[1])))
        x1 = min(width, max(x0 + 1, int(round(box[0] + box[2]))))
        y1 = min(height, max(y0 + 1, int(round(box[1] + box[3]))))
        start = (x0, y0, x1 - x0, y1 - y0)
        self._tracker = _OPENCV_FACTORIES[self.name]()
        self._tracker.init(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), start)
        self._position = centre(start)
        return Estimate(self._position, start, None, False, "init")

    def update(self, rgb):
        if self._tracker is None:
            raise RuntimeError(f"tracker {self.name!r} was updated before init")
        ok, box = self._tracker.update(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        if not ok or box[2] <= 0 or box[3] <= 0:
            return Estimate(self._position, None, None, True, "lost")
        box = tuple(int(round(v)) for v in box)
        self._position = centre(box)
        return Estimate(self._position, box, None, False, "track")


def make_tracker(
    name: str,
    detector: Detector | None = None,
    *,
    kgain: float = DEFAULT_KGAIN,
    reacquire: bool = False,
    reacquisition: Reacquisition = Reacquisition(),
    crop_detector: Detector | None = None,
    crop_scale: tuple[float, float] = (1, 1),
    attention: Attention | None = None,
    gaze: str = "centroid",
) -> Tracker:
    """A tracker by name (see :data:`TRACKERS`); BP trackers need ``detector`` or ``attention``.

    ``kgain`` applies to ``closed``; ``reacquire`` adds a :class:`Reacquirer` with
    ``reacquisition``, searching windows with ``crop_detector`` (default ``detector``) at
    ``crop_scale``; ``attention`` (a taught model) replaces the detector; ``gaze`` is a BP
    tracker's gaze point (:class:`BPTracker`).
    """
    if name not in TRACKERS:
        raise ValueError(f"unknown tracker {name!r}; choose one of {', '.join(TRACKERS)}")
    if not TRACKERS[name].needs_detector:
        return OpenCVTracker(name)
    if detector is None and attention is None:
        raise ValueError(f"tracker {name!r} needs a detector")
    position_filter = {"open": OpenLoop, "closed": lambda: ClosedLoop(kgain=kgain), "kalman": Kalman}[name]()
    reacquirer = None
    if reacquire:
        reacquirer = Reacquirer(
            detector if crop_detector is None else crop_detector, params=reacquisition, crop_scale=crop_scale
        )
    return BPTracker(name, detector, position_filter, reacquirer=reacquirer, attention=attention, gaze=gaze)


def tracker_for(
    name: str,
    detectors: tuple[Detector, Detector | None] | None,
    size: tuple[int, int],
    *,
    kgain: float = DEFAULT_KGAIN,
    reacquire: bool = False,
    neural_field: FieldParams | None = None,
    prior_sigma: float | None = None,
    window: float | None = None,
    centre_start: bool = False,
    gaze: str = "centroid",
) -> Tracker:
    """Tracker ``name`` for frames of ``size`` (w, h); BP trackers at a reduced resolution get
    search windows scaled like the frames. ``neural_field`` puts a dynamic neural field between
    the frame detector's saliency map and its proto-object (:class:`FieldDetector`); ``prior_sigma``
    weights that map by a Gaussian at the filter's prediction instead, ``window`` gates it by a box
    around the prediction, and ``centre_start`` weights it by the centre prior until the first
    position (:class:`PredictionPrior`; sigma and the box's half-sides a share of each side). Search
    windows are detected without any of them. ``gaze``: the proto-object's centroid or peak
    (:class:`BPTracker`)."""
    if detectors is None or name not in BP_TRACKERS:
        return make_tracker(name)
    detector, native = detectors
    prior = prior_sigma is not None or window is not None or centre_start
    if neural_field is not None and prior:
        raise ValueError("a BP tracker takes the neural field or the prediction prior, not both")
    if neural_field is not None or prior:
        native = detector if native is None else native
        detector = (
            FieldDetector(detector, neural_field)
            if neural_field is not None
            else PredictionPrior(detector, sigma=prior_sigma, window=window, centre_start=centre_start)
        )
    scale = (
        (1.0, 1.0)
        if detector.resolution is None
        else (detector.resolution[0] / size[0], detector.resolution[1] / size[1])
    )
    return make_tracker(
        name, detector, kgain=kgain, reacquire=reacquire, crop_detector=native, crop_scale=scale, gaze=gaze
    )


def chosen_tracker(
    name: str | None,
    size: tuple[int, int],
    *,
    program: str = "itti",
    model: str | Path | None = None,
    kgain: float = DEFAULT_KGAIN,
    reacquire: bool = False,
    neural_field: FieldParams | None = None,
    resolution: tuple[int, int] | None = None,
    combination: str | None = None,
    gate: bool | None = None,
    update: bool | None = None,
    frame_resize: str | None = None,
) -> tuple[Tracker, dict]:
    """The tracker ``brainprog track`` and :func:`brainprog.track` run, and the settings they record.

    Parameters
    ----------
    name : str or None
        A tracker of :data:`TRACKERS`; None: ``open`` with a ``model``, else ``closed``.
    size : (int, int)
        The frames' width and height.
    program : str
        The program of a BP tracker (:func:`~brainprog.tracking.detectors.load_detectors`): a built-in
        name, a program or committee file, a run folder; a committee is the tracker's detector as a
        single program is.
    model : str or Path, optional
        A taught model (a ``teach`` folder or its ``model.json``) driving a BP tracker instead.
    kgain, reacquire, neural_field, resolution
        The closed loop's kGain, re-acquisition by saccades (not with a model, which searches the
        whole frame itself), a neural field on the saliency map, the detector's resolution.
    combination, gate, update, frame_resize
        A taught model's overrides (None keeps the model's, and ``frame_resize`` the exact ``area``; see
        :func:`~brainprog.tracking.attention.with_settings`).

    Returns
    -------
    tracker : Tracker
    settings : dict
        What the run records of its tracker (``summary.json``'s ``settings``); of a committee
        ``program``, also the committee itself (``committee``, its JSON form: members and rule).

    Raises
    ------
    ConfigError
        An unknown tracker, combination or frame resize, a model with an OpenCV tracker or with re-acquisition,
        a frame resize without a model.
    """
    name = name or ("open" if model is not None else "closed")
    if name not in TRACKERS:
        raise ConfigError(f"unknown tracker {name!r}; choose one of {', '.join(TRACKERS)}")
    bp = name in BP_TRACKERS
    detectors = None
    if model is not None:
        if not bp:
            raise ConfigError(f"a taught model drives the BP trackers ({', '.join(BP_TRACKERS)}), not {name!r}")
        if reacquire:
            raise ConfigError("a taught model re-acquires by itself (whole-frame search); drop --reacquire (reacquire)")
        if combination is not None and combination not in COMBINATIONS:
            raise ConfigError(f"combination must be one of {', '.join(COMBINATIONS)}, got {combination!r}")
        if frame_resize is not None and frame_resize not in FRAME_RESIZES:
            raise ConfigError(
                f"frame resize (--frame-resize) must be one of {', '.join(FRAME_RESIZES)}, got {frame_resize!r}"
            )
        taught = load_model(model)
        overrides = with_settings(taught, combination=combination, gate=gate, update=update, resize=frame_resize)
        tracker = make_tracker(name, kgain=kgain, attention=Attention(taught, **overrides, neural_field=neural_field))
    else:
        if frame_resize is not None:
            raise ConfigError("--frame-resize applies to a taught model (--model)")
        detectors = load_detectors(str(program), resolution) if bp else None
        tracker = tracker_for(
            name, detectors, size, kgain=kgain, reacquire=reacquire, neural_field=neural_field if bp else None
        )
    settings = {
        "tracker": name,
        "program": str(program) if bp and model is None else None,
        "model": None if model is None else str(model_path(model)),
        "combination": tracker.attention.combination.mode if model is not None else None,
        "frame_resize": tracker.attention.resize if model is not None else None,
        "kgain": kgain if name == "closed" else None,
        "reacquire": reacquire if bp else None,
        "field": asdict(neural_field) if bp and neural_field is not None else None,
        "resolution": list(detectors[0].resolution) if detectors and detectors[0].resolution else None,
        "committee": committee_to_dict(detectors[0].committee) if detectors and detectors[0].committee else None,
    }
    return tracker, settings
