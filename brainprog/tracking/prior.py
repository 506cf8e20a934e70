"""The tracker's prediction as a position prior: the centre prior moved to where the object is expected.

The centre prior ``CP`` (``gp.centre_prior``) is a Gaussian at the frame's centre, sigma a sixth
of each side: right for a photograph's central object, wrong for one that crosses the frame. A
tracker knows better where to look: :class:`PredictionPrior` weights a detector's |SM| by the
same Gaussian centred on the tracker's predicted position before the proto-object is spread,
so the most salient place near the prediction wins over a more salient one far from it. Before
the first position (or without a prediction) the map is left as it is.

Two more ways to use the prediction: a gate (``window``), which keeps the map only inside a box
around the prediction, the search window of a tracker that looks where it last saw the object;
and the centre prior on the start alone (``centre_start``): before the first position the map is
weighted by the centre prior's Gaussian, so the tracker starts on the most central salient place
and then follows the object wherever it goes.
"""

from __future__ import annotations

import numpy as np

from brainprog.ads.saliency import Detection, detection_from_saliency
from brainprog.ads.skeleton import centre_prior

__all__ = ["gaussian_at", "window_at", "PredictionPrior"]


def gaussian_at(shape: tuple[int, int], at: tuple[float, float], sigma: float) -> np.ndarray:
    """A Gaussian of peak 1 on a (height, width) map at ``at`` (x, y in map pixels), sigma ``sigma`` x each side.

    Examples
    --------
    >>> weights = gaussian_at((12, 18), (3.0, 4.0), 1 / 6)
    >>> weights.shape, float(weights[4, 3]), int(weights.argmax()) == 4 * 18 + 3
    ((12, 18), 1.0, True)
    """
    height, width = shape
    y = (np.arange(height, dtype=np.float64) - at[1]) / (sigma * height)
    x = (np.arange(width, dtype=np.float64) - at[0]) / (sigma * width)
    return np.exp(-0.5 * (y[:, None] ** 2 + x[None, :] ** 2)).astype(np.float32)


def window_at(shape: tuple[int, int], at: tuple[float, float], half: float) -> np.ndarray:
    """1 inside the box of half-sides ``half`` x each side around ``at`` (x, y in map pixels), 0 outside.

    Examples
    --------
    >>> gate = window_at((10, 20), (5.0, 5.0), 0.2)
    >>> int(gate.sum()), float(gate[5, 9]), float(gate[5, 10])
    (45, 1.0, 0.0)
    """
    height, width = shape
    y = np.abs(np.arange(height, dtype=np.float64) - at[1]) <= half * height
    x = np.abs(np.arange(width, dtype=np.float64) - at[0]) <= half * width
    return (y[:, None] & x[None, :]).astype(np.float32)


class PredictionPrior:
    """A detector (an :class:`~brainprog.tracking.detectors.ADSDetector`) whose |SM| is weighted by
    :func:`gaussian_at` the position set by :meth:`expect` (frame pixels) before the proto-object.

    ``sigma`` is the Gaussian's standard deviation as a share of each side (the centre prior's: 1/6),
    None: no Gaussian. ``window``: also keep the map only within :func:`window_at` that position,
    half-sides ``window`` x each side (None: no gate). ``centre_start``: before the first position,
    weight the map by the centre prior (:func:`~brainprog.ads.skeleton.centre_prior`). A BP tracker
    calls :meth:`expect` with its prediction before each frame.
    """

    def __init__(
        self, detector, *, sigma: float | None = 1 / 6, window: float | None = None, centre_start: bool = False
    ):
        for name, value in (("sigma", sigma), ("window", window)):
            if value is not None and not 0.0 < value <= 10.0:
                raise ValueError(f"the prediction prior's {name} must lie in (0, 10] (a share of a side), got {value}")
        self.detector = detector
        self.name = detector.name
        self.resolution = detector.resolution
        self.sigma = None if sigma is None else float(sigma)
        self.window = None if window is None else float(window)
        self.centre_start = centre_start
        self.expected: tuple[float, float] | None = None

    def expect(self, position: tuple[float, float] | None) -> None:
        """Where the next frame's object is expected (frame pixels), or None: no prior."""
        self.expected = None if position is None else (float(position[0]), float(position[1]))

    def weights(self, shape: tuple[int, int], frame_size: tuple[int, int]) -> np.ndarray | None:
        """The weights of a (height, width) map of a frame of ``frame_size`` (w, h), or None: the map as it is."""
        height, width = shape
        if self.expected is None:
            return centre_prior(shape) if self.centre_start else None
        at = (self.expected[0] * width / frame_size[0], self.expected[1] * height / frame_size[1])
        weights = None if self.sigma is None else gaussian_at(shape, at, self.sigma)
        if self.window is not None:
            gate = window_at(shape, at, self.window)
            weights = gate if weights is None else weights * gate
        return weights

    def detect(self, rgb: np.ndarray) -> Detection:
        found = self.detector.detect_at_resolution(rgb)
        weights = None if found.degenerate else self.weights(found.saliency.shape, (rgb.shape[1], rgb.shape[0]))
        if weights is not None:
            weighted = np.abs(found.saliency.astype(np.float32)) * weights
            if weighted.max() > 0:
                found = detection_from_saliency(
                    weighted, found.proto_object.shape, self.detector.params, found.conspicuity
                )
        return self.detector.to_frame(found, (rgb.shape[1], rgb.shape[0]))
