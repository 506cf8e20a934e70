"""Re-acquisition of a lost object: a window search around the prediction, then saccades with IOR.

A BP tracker with a :class:`Reacquirer` checks each detection against its prediction. When
the detection jumps implausibly far, or its peak saliency collapses below a share of its
running level, the reacquirer first runs the detector on a window around the prediction and,
if nothing convincing is there, makes saccades over the whole frame: fixations are chosen
as the mode of P_fix ∝ |S| · (1 − IOR) (papers/002 Eq. 1 and 7, by
:func:`brainprog.tracking.fixations.next_fixation`), where the inhibition-of-return map
(:class:`~brainprog.tracking.fixations.IORMap`) is raised by a Gaussian at each location
looked at in vain and decays every frame; the first fixation whose detection is salient
enough restarts the tracker there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from brainprog.ads.saliency import Detection
from brainprog.tracking.detectors import Detector, Measurement, measure_detection
from brainprog.tracking.fixations import IORMap, next_fixation

__all__ = ["Reacquisition", "Reacquirer"]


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


class Reacquirer:
    """Running object level and size, the IOR map, and the window and saccade searches.

    ``crop_detector`` runs on search windows after they are resized by ``crop_scale``
    (sx, sy): give a native-size detector and the scale of the tracker's detector's
    evaluation resolution, so that windows are seen at the frames' scale.
    """

    def __init__(
        self,
        crop_detector: Detector,
        *,
        params: Reacquisition = Reacquisition(),
        crop_scale: tuple[float, float] = (1, 1),
    ):
        if not (crop_scale[0] > 0 and crop_scale[1] > 0):
            raise ValueError(f"crop_scale must be positive, got {crop_scale}")
        self.crop_detector = crop_detector
        self.crop_scale = (float(crop_scale[0]), float(crop_scale[1]))
        self.params = params
        self._level = 0.0  # running saliency support of accepted measurements
        self._size = 0.0  # running object diagonal
        self._side = 0.0  # running larger side of the object's box
        self._since_good = 0
        self._ior: IORMap | None = None

    def reset(self, found: Measurement) -> None:
        """Take ``found`` as the object's running level and size (a (re)start of the tracker)."""
        self._level, self._size, self._side = found.support, found.diagonal, max(found.box[2:])
        self._since_good = 0

    def step(
        self, rgb: np.ndarray, detection: Detection, found: Measurement | None, prediction
    ) -> tuple[Measurement, str] | None:
        """The measurement to use on this frame and how it was found (``detect``, ``window`` or
        ``saccade``, the last meaning "restart there"); None when the object is lost."""
        self._decay_ior(detection.saliency.shape, rgb.shape)
        if found is not None and self._plausible(found, prediction):
            self._accept(found)
            return found, "detect"
        window = self._search_window(rgb, prediction, detection.saliency)
        if window is not None:
            self._accept(window)
            return window, "window"
        self._inhibit(prediction)
        fixated = self._saccade(rgb, detection.saliency)
        if fixated is not None:
            self.reset(fixated)
            return fixated, "saccade"
        self._since_good += 1
        self._level *= 1.0 - self.params.rate
        return None

    def _accept(self, found: Measurement) -> None:
        rate = self.params.rate
        self._level += rate * (found.support - self._level)
        self._size += rate * (found.diagonal - self._size)
        self._side += rate * (max(found.box[2:]) - self._side)
        self._since_good = 0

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
            local = measure_detection(found, proto)
            peak = (found.peak[0] / self.crop_scale[0], found.peak[1] / self.crop_scale[1])
        else:
            local = measure_detection(self.crop_detector.detect(crop))
            peak = None if local is None else local.peak
        if local is None:
            return None
        mask = np.zeros((height, width), bool)
        mask[y0:y1, x0:x1] = local.mask
        box = (local.box[0] + x0, local.box[1] + y0, local.box[2], local.box[3])
        position = (local.position[0] + x0, local.position[1] + y0)
        peak = (min(peak[0], x1 - x0 - 1) + x0, min(peak[1], y1 - y0 - 1) + y0)
        return Measurement(position, box, mask, self._support(saliency, rgb.shape, box), peak)

    def _search_window(self, rgb, prediction, saliency) -> Measurement | None:
        found = self._detect_around(rgb, prediction, saliency)
        if found is not None and self._plausible(found, prediction):
            return found
        return None

    def _saccade(self, rgb: np.ndarray, saliency: np.ndarray) -> Measurement | None:
        """Fixate the mode of P_fix ∝ |S|·(1 − IOR) until a fixation finds the object."""
        threshold = self.params.collapse * self._level
        for _ in range(self.params.saccades):
            fixation = next_fixation(saliency, ior=self._ior, frame_shape=rgb.shape[:2])
            if fixation is None or fixation.saliency < threshold:
                return None
            found = self._detect_around(rgb, fixation.position, saliency)
            if found is not None and found.support >= threshold:
                return found
            self._inhibit(fixation.position)
        return None

    def _decay_ior(self, shape, frame_shape) -> None:
        if self._ior is None or self._ior.shape != tuple(shape):
            self._ior = IORMap(shape, frame_shape=frame_shape[:2], decay=self.params.ior_decay)
        else:
            self._ior.decay()

    def _inhibit(self, at) -> None:
        """Raise IOR to a Gaussian of ``ior_sigma`` running object sizes centred on ``at`` (frame pixels)."""
        self._ior.reinforce(at, max(1.0, self.params.ior_sigma * self._side * self._ior.scale[0]))
