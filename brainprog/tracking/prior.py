"""The tracker's prediction as a position prior: the centre prior moved to where the object is expected.

The centre prior ``CP`` (``gp.centre_prior``) is a Gaussian at the frame's centre, sigma a sixth
of each side: right for a photograph's central object, wrong for one that crosses the frame. A
tracker knows better where to look: :class:`PredictionPrior` weights a detector's |SM| by the
same Gaussian centred on the tracker's predicted position before the proto-object is spread,
so the most salient place near the prediction wins over a more salient one far from it. Before
the first position (or without a prediction) the map is left as it is.
"""

from __future__ import annotations

import numpy as np

from brainprog.ads.saliency import Detection, detection_from_saliency

__all__ = ["gaussian_at", "PredictionPrior"]


def gaussian_at(shape: tuple[int, int], at: tuple[float, float], sigma: float) -> np.ndarray:
    """A Gaussian of peak 1 on a (height, width) map at ``at`` (x, y in map pixels), sigma ``sigma`` x each side.

    Examples
    --------
    >>> weights = gaussian_at((12, 18), (3.0, 4.0), 1 / 6)
    >>> weights.shape, float(weights[4, 3]), weights.argmax() == 4 * 18 + 3
    ((12, 18), 1.0, True)
    """
    height, width = shape
    y = (np.arange(height, dtype=np.float64) - at[1]) / (sigma * height)
    x = (np.arange(width, dtype=np.float64) - at[0]) / (sigma * width)
    return np.exp(-0.5 * (y[:, None] ** 2 + x[None, :] ** 2)).astype(np.float32)


class PredictionPrior:
    """A detector (an :class:`~brainprog.tracking.detectors.ADSDetector`) whose |SM| is weighted by
    :func:`gaussian_at` the position set by :meth:`expect` (frame pixels) before the proto-object.

    ``sigma`` is the Gaussian's standard deviation as a share of each side (the centre prior's: 1/6).
    A BP tracker calls :meth:`expect` with its prediction before each frame.
    """

    def __init__(self, detector, *, sigma: float = 1 / 6):
        if not 0.0 < sigma <= 10.0:
            raise ValueError(f"the prediction prior's sigma must lie in (0, 10] (a share of each side), got {sigma}")
        self.detector = detector
        self.name = detector.name
        self.resolution = detector.resolution
        self.sigma = float(sigma)
        self.expected: tuple[float, float] | None = None

    def expect(self, position: tuple[float, float] | None) -> None:
        """Where the next frame's object is expected (frame pixels), or None: no prior."""
        self.expected = None if position is None else (float(position[0]), float(position[1]))

    def detect(self, rgb: np.ndarray) -> Detection:
        found = self.detector.detect_at_resolution(rgb)
        if self.expected is not None and not found.degenerate:
            height, width = found.saliency.shape
            at = (self.expected[0] * width / rgb.shape[1], self.expected[1] * height / rgb.shape[0])
            weighted = np.abs(found.saliency.astype(np.float32)) * gaussian_at((height, width), at, self.sigma)
            if weighted.max() > 0:
                found = detection_from_saliency(
                    weighted, found.proto_object.shape, self.detector.params, found.conspicuity
                )
        return self.detector.to_frame(found, (rgb.shape[1], rgb.shape[0]))
