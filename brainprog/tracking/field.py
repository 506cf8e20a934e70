"""A dynamic neural field: the temporal stage between a saliency map and the proto-object.

papers/000 §3-4 accumulates saliency across frames in "a two-dimensional lattice of neurons
with Mexican-hat shaped lateral coupling (Amari, 1977)" of leaky integrators, which
"implements a spatio-temporal smoothing filter" (evaporation through the leak, spatial
competition through the coupling). Amari's equation, per lattice site x,

    τ du/dt = −u + h + S + w ∗ f(u),

with u the activity, h the resting level, S the input map, f(u) = clip(u, 0, 1) the firing
rate and w a difference of Gaussians, w = a_e·G(σ_e) − a_i·G(σ_i) (each G of unit sum), is
integrated with one Euler step per frame (dt = 1 frame). The convolution w ∗ f(u) is two
separable Gaussian blurs (``cv2.GaussianBlur``) on the conspicuity lattice (the resolution of
the conspicuity maps, ``ads.cm_level`` octaves below the evaluation resolution), so a step
costs a few blurs of a small map. The field's output, the map the proto-object is sought in,
is f(u).

papers/000 motion-compensates its field with a homography between frames; this field does not,
so its memory lags a moving camera by about τ frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from brainprog.ads.saliency import Detection, detection_from_saliency

__all__ = ["FieldParams", "firing_rate", "NeuralField", "FieldDetector"]


@dataclass(frozen=True)
class FieldParams:
    """Parameters of the neural field (widths as shares of the map's width, so they hold at any resolution).

    Attributes
    ----------
    tau : float
        Time constant τ in frames (≥ 1; 1 makes the field follow its input with no memory
        but the lateral coupling).
    resting : float
        Resting level h (≤ 0: a negative level silences sites with weak input).
    excite_sigma, inhibit_sigma : float
        σ_e and σ_i of the Mexican hat, as shares of the map's width (σ_e < σ_i).
    excite, inhibit : float
        Weights a_e and a_i of the excitatory and inhibitory Gaussians (≥ 0).
    """

    tau: float = 3.0
    resting: float = -0.05
    excite_sigma: float = 0.02
    inhibit_sigma: float = 0.1
    excite: float = 0.5
    inhibit: float = 0.5

    def __post_init__(self):
        if not 1.0 <= self.tau <= 1000.0:
            raise ValueError(f"field tau must lie in [1, 1000] frames, got {self.tau}")
        if not -1.0 <= self.resting <= 0.0:
            raise ValueError(f"field resting level must lie in [-1, 0], got {self.resting}")
        if not 0.0 < self.excite_sigma < self.inhibit_sigma <= 1.0:
            raise ValueError(
                "field widths must satisfy 0 < excite_sigma < inhibit_sigma <= 1 (shares of the map's width), "
                f"got {self.excite_sigma} and {self.inhibit_sigma}"
            )
        for name in ("excite", "inhibit"):
            if not 0.0 <= getattr(self, name) <= 10.0:
                raise ValueError(f"field {name} weight must lie in [0, 10], got {getattr(self, name)}")


def firing_rate(activity: np.ndarray) -> np.ndarray:
    """f(u) = clip(u, 0, 1), the field's output."""
    return np.clip(activity, np.float32(0), np.float32(1))


class NeuralField:
    """The state u of one field, advanced one Euler step per frame by :meth:`step`.

    The first input (and any input of a new shape) sets u = h + S, so the first frame's output
    is the clipped input itself; :meth:`reset` forgets the state.
    """

    def __init__(self, params: FieldParams = FieldParams()):
        self.params = params
        self._u: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the activity (the next input starts the field afresh)."""
        self._u = None

    def _blur(self, rate: np.ndarray, sigma_share: float) -> np.ndarray:
        sigma = max(0.3, sigma_share * rate.shape[1])
        return cv2.GaussianBlur(rate, (0, 0), sigmaX=sigma, sigmaY=sigma, borderType=cv2.BORDER_REPLICATE)

    def step(self, stimulus: np.ndarray) -> np.ndarray:
        """Advance the field by one frame with input ``stimulus`` (float, H x W, values in [0, 1]); return f(u)."""
        params = self.params
        stimulus = np.asarray(stimulus, np.float32)
        if self._u is None or self._u.shape != stimulus.shape:
            self._u = stimulus + np.float32(params.resting)
            return firing_rate(self._u)
        rate = firing_rate(self._u)
        lateral = np.float32(params.excite) * self._blur(rate, params.excite_sigma)
        lateral -= np.float32(params.inhibit) * self._blur(rate, params.inhibit_sigma)
        self._u += np.float32(1.0 / params.tau) * (-self._u + np.float32(params.resting) + stimulus + lateral)
        return firing_rate(self._u)

    def filter(self, values: np.ndarray, *, level: int = 0) -> np.ndarray:
        """:meth:`step` on a lattice ``level`` pyramid octaves coarser than ``values`` (area-averaged),
        the output brought back to ``values``' size; ``level`` 0 is :meth:`step` itself."""
        if level == 0:
            return self.step(values)
        height, width = values.shape
        for _ in range(level):
            height, width = max(1, (height + 1) // 2), max(1, (width + 1) // 2)
        lattice = cv2.resize(values, (width, height), interpolation=cv2.INTER_AREA)
        return cv2.resize(self.step(lattice), (values.shape[1], values.shape[0]), interpolation=cv2.INTER_LINEAR)


class FieldDetector:
    """A detector whose saliency map passes through a :class:`NeuralField` before the proto-object.

    Wraps an :class:`~brainprog.tracking.detectors.ADSDetector`: each frame's |SM| (at the
    conspicuity resolution), scaled to [0, 1], is the field's input S, and the proto-object is
    spread on the field's output f(u) at the detector's evaluation resolution, then brought to
    the frame's size, as the ADS does. A degenerate map is passed on unchanged and leaves the
    field as it was.
    """

    def __init__(self, detector, params: FieldParams = FieldParams()):
        self.detector = detector
        self.name = detector.name
        self.resolution = detector.resolution
        self.field = NeuralField(params)

    def detect(self, rgb: np.ndarray) -> Detection:
        found = self.detector.detect_at_resolution(rgb)
        if not found.degenerate:
            magnitude = np.abs(found.saliency.astype(np.float32))
            activity = self.field.step(magnitude / np.float32(magnitude.max()))
            found = detection_from_saliency(activity, found.proto_object.shape, self.detector.params, found.conspicuity)
        return self.detector.to_frame(found, (rgb.shape[1], rgb.shape[0]))
