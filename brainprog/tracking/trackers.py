"""Trackers behind one interface (DESIGN.md §5, papers/001 §4).

Brain-programming (BP) trackers run a detector (an artificial dorsal stream) on every frame
and need **no initial box**:

* ``open`` — the position is the centroid of the proto-object (papers/001 Eq. 9-10);
* ``closed`` — the centroid corrected by the prediction filter of papers/001 Eq. 11-13;
* ``kalman`` — the centroid filtered by OpenCV's constant-velocity Kalman filter.

With ``reacquire=True`` a BP tracker checks each detection against its prediction. When
the detection jumps implausibly far, or its peak saliency collapses below a share of its
running level, the tracker first runs the detector on a window around the prediction and,
if nothing convincing is there, makes saccades over the whole frame: fixations are chosen
as the mode of P_fix ∝ |S| · (1 − IOR) (papers/002 Eq. 1 and 7), where the inhibition-of-
return map IOR is raised by a Gaussian at each location looked at in vain and decays every
frame; the first fixation whose detection is salient enough restarts the filter there.

The baselines ``mil``, ``csrt`` and ``kcf`` are OpenCV's trackers, initialised with the
first frame's ground-truth box (they cannot start without one).

Every tracker reports per frame a position ``(x, y)``, a box ``(x, y, w, h)`` (the
proto-object's bounding box for BP trackers), a mask when it has one (the proto-object), a
lost flag and the time it spent (see :func:`track`).
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import ClassVar, Protocol

import cv2
import numpy as np

from brainprog.datasets.videos import Box, Frame, VideoSource, centre
from brainprog.errors import DataError

TRACKERS = ("open", "closed", "kalman", "mil", "csrt", "kcf")
"""Names accepted by :func:`make_tracker`."""
BP_TRACKERS = ("open", "closed", "kalman")
"""The trackers driven by a detector (no initial box needed)."""

DEFAULT_KGAIN = 0.5
"""Default kGain of papers/001 Eq. 13. As t grows kW_t tends to kGain, so the closed loop
becomes exponential smoothing with weight kGain on each new centroid: 0.5 cuts white
centroid noise to a third of its variance for a lag of about one frame's motion."""
DEFAULT_K0 = 1.0
"""Initial k_t of Eq. 13 (the paper initialises it without giving the value)."""


class DetectionLike(Protocol):
    """What a detector returns for one frame (see ``brainprog.detectors.Detection``)."""

    saliency: np.ndarray  # float32 map, any size (scaled to the frame when needed)
    proto_object: np.ndarray  # bool, frame height x width
    peak: tuple[int, int]  # (x, y) of max |saliency| in frame pixels
    peak_value: float  # max |saliency|


class Detector(Protocol):
    """Anything with ``detect(rgb) -> DetectionLike`` (rgb: H x W x 3 uint8)."""

    def detect(self, rgb: np.ndarray) -> DetectionLike: ...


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

    def init(self, rgb: np.ndarray, box: Box) -> Estimate:
        """Start on ``rgb`` with the object's box (trackers that need one)."""
        raise NotImplementedError(f"tracker {self.name!r} takes no initial box")

    @abstractmethod
    def update(self, rgb: np.ndarray) -> Estimate:
        """Process one frame and estimate the object."""


def track(tracker: Tracker, frames: Iterable[Frame]) -> Iterator[tuple[Frame, TrackStep]]:
    """Run ``tracker`` over ``frames``, yielding each frame with its :class:`TrackStep`.

    Raises
    ------
    DataError
        The tracker needs an initial box and the first frame has no ground-truth object.
    """
    started = False
    for frame in frames:
        begin = time.perf_counter()
        if tracker.needs_initial_box and not started:
            if frame.truth.box is None:
                where = f"{frames.path}: " if isinstance(frames, VideoSource) else ""
                raise DataError(
                    f"{where}tracker {tracker.name!r} needs an initial box but "
                    f"the first frame ({frame.index}) has no ground-truth object"
                )
            estimate = tracker.init(frame.rgb, frame.truth.box)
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


# -- brain-programming trackers --------------------------------------------------------------


@dataclass(frozen=True)
class Measurement:
    """A proto-object measured in frame coordinates, with its saliency support."""

    position: tuple[float, float]
    box: tuple[int, int, int, int]
    mask: np.ndarray
    support: float

    @property
    def diagonal(self) -> float:
        return math.hypot(self.box[2], self.box[3])


def measure(mask: np.ndarray, support: float) -> Measurement | None:
    """Centroid (Eq. 9) and bounding box of a proto-object; None if empty or unsupported."""
    if not (math.isfinite(support) and support > 0.0):
        return None
    mask8 = mask.view(np.uint8) if mask.dtype == np.bool_ else (mask > 0).astype(np.uint8)
    moments = cv2.moments(mask8, binaryImage=True)
    if moments["m00"] <= 0:
        return None
    position = (moments["m10"] / moments["m00"], moments["m01"] / moments["m00"])
    return Measurement(
        position, tuple(int(v) for v in cv2.boundingRect(mask8)), mask.astype(bool, copy=False), float(support)
    )


def _measure_detection(
    detection: DetectionLike,
    proto_object: np.ndarray | None = None,
) -> Measurement | None:
    """Measure ``detection`` (its proto-object, or ``proto_object`` if given)."""
    # brainprog's own detections flag maps that cannot define a proto-object.
    if getattr(detection, "degenerate", False):
        return None
    return measure(detection.proto_object if proto_object is None else proto_object, float(detection.peak_value))


@dataclass(frozen=True)
class Reacquisition:
    """Parameters of re-acquisition (sizes relative to the running object size).

    Attributes
    ----------
    max_jump : float
        Plausible displacement per frame, in running object diagonals; it grows by one such
        step per frame since the last good measurement.
    min_jump : float
        Floor of the plausible displacement, as a share of the frame diagonal.
    collapse : float
        A detection whose saliency support is below ``collapse`` × running level has collapsed.
    rate : float
        Update rate of the running level and object size (exponential moving average);
        while lost, the level decays by the same rate per frame.
    window : float
        Side of the search window, in running object sizes (larger of width and height).
    min_window : int
        Smallest window side in pixels.
    ior_sigma : float
        Standard deviation of the IOR Gaussian, in running object sizes.
    ior_decay : float
        Factor applied to the IOR map every frame.
    saccades : int
        Most fixations tried per frame.
    """

    max_jump: float = 1.0
    min_jump: float = 0.05
    collapse: float = 0.3
    rate: float = 0.2
    window: float = 3.0
    min_window: int = 32
    ior_sigma: float = 0.5
    ior_decay: float = 0.8
    saccades: int = 3

    def __post_init__(self):
        for name in ("max_jump", "min_jump", "window", "ior_sigma"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("collapse", "rate", "ior_decay"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {getattr(self, name)}")
        if self.saccades < 1 or self.min_window < 1:
            raise ValueError("saccades and min_window must be >= 1")


class BPTracker(Tracker):
    """A tracker driven by a detector; subclasses define the position filter."""

    def __init__(
        self,
        detector: Detector,
        *,
        reacquire: bool = False,
        reacquisition: Reacquisition = Reacquisition(),
        crop_detector: Detector | None = None,
        crop_scale: tuple[float, float] = (1, 1),
    ):
        """``crop_detector`` (default: ``detector``) runs on search windows after they are
        resized by ``crop_scale`` (sx, sy): give a native-size detector and the scale of
        ``detector``'s evaluation resolution, so that windows are seen at the frames' scale."""
        if not (crop_scale[0] > 0 and crop_scale[1] > 0):
            raise ValueError(f"crop_scale must be positive, got {crop_scale}")
        self.detector = detector
        self.crop_detector = detector if crop_detector is None else crop_detector
        self.crop_scale = (float(crop_scale[0]), float(crop_scale[1]))
        self.reacquire = reacquire
        self.params = reacquisition
        self._started = False
        self._level = 0.0  # running saliency support of accepted measurements
        self._size = 0.0  # running object diagonal
        self._side = 0.0  # running larger side of the object's box
        self._since_good = 0
        self._ior: np.ndarray | None = None

    # The filter: set up on a first measurement, predict, correct, coast.
    @abstractmethod
    def _start(self, position: tuple[float, float]) -> None:
        """(Re)initialise the filter at ``position``."""

    @abstractmethod
    def _predict(self) -> tuple[float, float]:
        """Advance one frame and return the predicted position."""

    @abstractmethod
    def _correct(self, position: tuple[float, float]) -> tuple[float, float]:
        """Fold in a measured position; return the estimate."""

    def update(self, rgb: np.ndarray) -> Estimate:
        detection = self.detector.detect(rgb)
        found = _measure_detection(detection)
        if not self._started:
            if found is None:
                return Estimate(None, None, None, True, "lost")
            self._restart(found)
            return self._estimate(found, found.position, "detect")
        prediction = self._predict()
        if not self.reacquire:
            if found is None:
                return Estimate(prediction, None, None, True, "lost")
            return self._estimate(found, self._correct(found.position), "detect")
        self._decay_ior(detection.saliency.shape)
        if found is not None and self._plausible(found, prediction):
            return self._accept(found, "detect")
        window = self._search_window(rgb, prediction, detection.saliency)
        if window is not None:
            return self._accept(window, "window")
        self._inhibit(prediction, detection.saliency.shape, rgb.shape)
        fixated = self._saccade(rgb, detection.saliency)
        if fixated is not None:
            self._restart(fixated)
            return self._estimate(fixated, fixated.position, "saccade")
        self._since_good += 1
        self._level *= 1.0 - self.params.rate
        return Estimate(prediction, None, None, True, "lost")

    # -- helpers ------------------------------------------------------------------------

    def _estimate(self, found: Measurement, position, mode: str) -> Estimate:
        return Estimate((float(position[0]), float(position[1])), found.box, found.mask, False, mode)

    def _restart(self, found: Measurement) -> None:
        self._start(found.position)
        self._started = True
        self._level, self._size, self._side = found.support, found.diagonal, max(found.box[2:])
        self._since_good = 0

    def _accept(self, found: Measurement, mode: str) -> Estimate:
        rate = self.params.rate
        self._level += rate * (found.support - self._level)
        self._size += rate * (found.diagonal - self._size)
        self._side += rate * (max(found.box[2:]) - self._side)
        self._since_good = 0
        return self._estimate(found, self._correct(found.position), mode)

    def _plausible(self, found: Measurement, prediction) -> bool:
        shape = found.mask.shape
        limit = max(self.params.max_jump * self._size, self.params.min_jump * math.hypot(shape[0], shape[1]))
        jump = math.dist(found.position, prediction)
        return jump <= limit * (1 + self._since_good) and found.support >= self.params.collapse * self._level

    def _support(self, saliency: np.ndarray, frame_shape, box) -> float:
        """Max |S| of the full-frame map inside ``box`` (frame pixels)."""
        sy, sx = saliency.shape[0] / frame_shape[0], saliency.shape[1] / frame_shape[1]
        x0, y0 = int(box[0] * sx), int(box[1] * sy)
        x1 = max(x0 + 1, int(math.ceil((box[0] + box[2]) * sx)))
        y1 = max(y0 + 1, int(math.ceil((box[1] + box[3]) * sy)))
        patch = saliency[y0:y1, x0:x1]
        return float(np.abs(patch).max()) if patch.size else 0.0

    def _detect_around(self, rgb: np.ndarray, at, saliency: np.ndarray) -> Measurement | None:
        """Run the detector on a window centred on ``at``; measure in frame coordinates."""
        height, width = rgb.shape[:2]
        side = max(self.params.min_window, int(round(self.params.window * self._side)))
        x0 = int(min(max(at[0] - side / 2, 0), max(width - side, 0)))
        y0 = int(min(max(at[1] - side / 2, 0), max(height - side, 0)))
        x1, y1 = min(width, x0 + side), min(height, y0 + side)
        crop = np.ascontiguousarray(rgb[y0:y1, x0:x1])
        if self.crop_scale != (1.0, 1.0):
            size = (max(1, round((x1 - x0) * self.crop_scale[0])), max(1, round((y1 - y0) * self.crop_scale[1])))
            found = self.crop_detector.detect(cv2.resize(crop, size, interpolation=cv2.INTER_AREA))
            proto = cv2.resize(
                found.proto_object.view(np.uint8), (x1 - x0, y1 - y0), interpolation=cv2.INTER_NEAREST
            ).view(bool)
            local = _measure_detection(found, proto)
        else:
            local = _measure_detection(self.crop_detector.detect(crop))
        if local is None:
            return None
        mask = np.zeros((height, width), bool)
        mask[y0:y1, x0:x1] = local.mask
        box = (local.box[0] + x0, local.box[1] + y0, local.box[2], local.box[3])
        position = (local.position[0] + x0, local.position[1] + y0)
        return Measurement(position, box, mask, self._support(saliency, rgb.shape, box))

    def _search_window(self, rgb, prediction, saliency) -> Measurement | None:
        found = self._detect_around(rgb, prediction, saliency)
        if found is not None and self._plausible(found, prediction):
            return found
        return None

    def _saccade(self, rgb: np.ndarray, saliency: np.ndarray) -> Measurement | None:
        """Fixate the mode of P_fix ∝ |S|·(1 − IOR) until a fixation finds the object."""
        magnitude = np.abs(saliency)
        threshold = self.params.collapse * self._level
        sy, sx = rgb.shape[0] / saliency.shape[0], rgb.shape[1] / saliency.shape[1]
        for _ in range(self.params.saccades):
            weighted = magnitude * (1.0 - self._ior)
            row, col = np.unravel_index(int(np.argmax(weighted)), weighted.shape)
            if not magnitude[row, col] > 0 or magnitude[row, col] < threshold:
                return None
            fixation = ((col + 0.5) * sx - 0.5, (row + 0.5) * sy - 0.5)
            found = self._detect_around(rgb, fixation, saliency)
            if found is not None and found.support >= threshold:
                return found
            self._inhibit(fixation, saliency.shape, rgb.shape)
        return None

    def _decay_ior(self, shape) -> None:
        if self._ior is None or self._ior.shape != tuple(shape):
            self._ior = np.zeros(shape, np.float32)
        else:
            self._ior *= np.float32(self.params.ior_decay)

    def _inhibit(self, at, saliency_shape, frame_shape) -> None:
        """Raise the IOR map to a unit Gaussian centred on ``at`` (frame pixels)."""
        sy, sx = saliency_shape[0] / frame_shape[0], saliency_shape[1] / frame_shape[1]
        sigma = max(1.0, self.params.ior_sigma * self._side * sx)
        ys = (np.arange(saliency_shape[0], dtype=np.float32) + 0.5 - (at[1] + 0.5) * sy) ** 2
        xs = (np.arange(saliency_shape[1], dtype=np.float32) + 0.5 - (at[0] + 0.5) * sx) ** 2
        bump = np.exp(-(ys[:, None] + xs[None, :]) / np.float32(2 * sigma * sigma))
        np.maximum(self._ior, bump, out=self._ior)


class OpenLoopTracker(BPTracker):
    """``open``: the proto-object's centroid on every frame (papers/001 Eq. 9-10)."""

    name = "open"

    def _start(self, position):
        self._position = position

    def _predict(self):
        return self._position

    def _correct(self, position):
        self._position = position
        return position


class ClosedLoopTracker(BPTracker):
    """``closed``: papers/001 Eq. 11-13, per axis

    r_t = r_{t-1} + kW_t (m_t - r_{t-1}),  kW_t = k_t / (k_t + 1) + kGain,  k_{t+1} = k_t / (k_t + 1).

    r starts at the first measurement and k at ``k0`` on the first update after it; a frame
    without measurement keeps r and k.
    """

    name = "closed"

    def __init__(self, detector: Detector, *, kgain: float = DEFAULT_KGAIN, k0: float = DEFAULT_K0, **kwargs):
        if not (math.isfinite(kgain) and 0.0 <= kgain <= 1.0):
            raise ValueError(f"kgain must lie in [0, 1], got {kgain}")
        if not (math.isfinite(k0) and k0 > 0):
            raise ValueError(f"k0 must be > 0, got {k0}")
        super().__init__(detector, **kwargs)
        self.kgain, self.k0 = float(kgain), float(k0)

    def _start(self, position):
        self._r = np.array(position, float)
        self._k = np.full(2, self.k0)

    def _predict(self):
        return float(self._r[0]), float(self._r[1])

    def _correct(self, position):
        weight = self._k / (self._k + 1.0) + self.kgain
        self._r = self._r + weight * (np.asarray(position, float) - self._r)
        self._k = self._k / (self._k + 1.0)
        return float(self._r[0]), float(self._r[1])


class KalmanTracker(BPTracker):
    """``kalman``: OpenCV's Kalman filter, state (x, y, vx, vy), constant velocity.

    Process noise is white acceleration of variance ``process_noise`` (px²/frame⁴);
    measurement noise has variance ``measurement_noise`` (px²) per axis. A frame without
    measurement keeps the prediction (the filter coasts at constant velocity).
    """

    name = "kalman"

    def __init__(self, detector: Detector, *, process_noise: float = 1.0, measurement_noise: float = 25.0, **kwargs):
        if not (process_noise > 0 and measurement_noise > 0):
            raise ValueError("process_noise and measurement_noise must be > 0")
        super().__init__(detector, **kwargs)
        self.process_noise, self.measurement_noise = float(process_noise), float(measurement_noise)

    def _start(self, position):
        kf = cv2.KalmanFilter(4, 2, 0, cv2.CV_64F)
        kf.transitionMatrix = np.array([[1, 0, 1, 0], [0, 1, 0, 1], [0, 0, 1, 0], [0, 0, 0, 1]], np.float64)
        kf.measurementMatrix = np.eye(2, 4, dtype=np.float64)
        g = np.array([[0.25, 0, 0.5, 0], [0, 0.25, 0, 0.5], [0.5, 0, 1, 0], [0, 0.5, 0, 1]])
        kf.processNoiseCov = self.process_noise * g
        kf.measurementNoiseCov = self.measurement_noise * np.eye(2)
        kf.errorCovPost = np.diag([self.measurement_noise, self.measurement_noise, 100.0, 100.0])
        kf.statePost = np.array([[position[0]], [position[1]], [0.0], [0.0]])
        self._kf = kf

    def _predict(self):
        state = self._kf.predict()
        return float(state[0, 0]), float(state[1, 0])

    def _correct(self, position):
        state = self._kf.correct(np.array([[position[0]], [position[1]]], np.float64))
        return float(state[0, 0]), float(state[1, 0])

    @property
    def velocity(self) -> tuple[float, float]:
        """The filter's current velocity estimate (px per frame)."""
        return float(self._kf.statePost[2, 0]), float(self._kf.statePost[3, 0])


# -- OpenCV baselines -------------------------------------------------------------------------


_OPENCV_FACTORIES: dict[str, Callable[[], cv2.Tracker]] = {
    "mil": cv2.TrackerMIL_create,
    "csrt": cv2.TrackerCSRT_create,
    "kcf": cv2.TrackerKCF_create,
}


class OpenCVTracker(Tracker):
    """An OpenCV tracker (``mil``, ``csrt``, ``kcf``) started from a ground-truth box."""

    needs_initial_box = True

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
        box = tuple(int(v) for v in box)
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
) -> Tracker:
    """A tracker by name (see :data:`TRACKERS`); BP trackers need ``detector``.

    ``kgain`` applies to ``closed``; the other options to the BP trackers (see
    :class:`BPTracker`).
    """
    if name in _OPENCV_FACTORIES:
        return OpenCVTracker(name)
    classes = {"open": OpenLoopTracker, "closed": ClosedLoopTracker, "kalman": KalmanTracker}
    if name not in classes:
        raise ValueError(f"unknown tracker {name!r}; choose one of {', '.join(TRACKERS)}")
    if detector is None:
        raise ValueError(f"tracker {name!r} needs a detector")
    extra = {"kgain": kgain} if name == "closed" else {}
    return classes[name](
        detector,
        reacquire=reacquire,
        reacquisition=reacquisition,
        crop_detector=crop_detector,
        crop_scale=crop_scale,
        **extra,
    )
