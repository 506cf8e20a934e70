"""Position filters of the brain-programming trackers (papers/001 §4).

A filter turns the per-frame centroid measurements into the tracker's estimate:

* :class:`OpenLoop` — the measurement itself (papers/001 Eq. 9-10);
* :class:`ClosedLoop` — the prediction filter of papers/001 Eq. 11-13;
* :class:`Kalman` — OpenCV's constant-velocity Kalman filter (the paper's stated future work).

Each is started at a first measurement, then asked to :meth:`~PositionFilter.predict` one
frame ahead and to :meth:`~PositionFilter.correct` with each new measurement.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import cv2
import numpy as np

from brainprog.tracking.registry import DEFAULT_K0, DEFAULT_KGAIN

__all__ = ["Point", "PositionFilter", "OpenLoop", "ClosedLoop", "Kalman"]

Point = tuple[float, float]


class PositionFilter(ABC):
    """Start at a measurement, predict one frame ahead, correct with a measurement."""

    @abstractmethod
    def start(self, position: Point) -> None:
        """(Re)initialise at ``position``."""

    @abstractmethod
    def predict(self) -> Point:
        """Advance one frame and return the predicted position."""

    @abstractmethod
    def correct(self, position: Point) -> Point:
        """Fold in a measured position; return the estimate."""


class OpenLoop(PositionFilter):
    """The measured centroid on every frame (papers/001 Eq. 9-10)."""

    def start(self, position):
        self._position = position

    def predict(self):
        return self._position

    def correct(self, position):
        self._position = position
        return position


class ClosedLoop(PositionFilter):
    """papers/001 Eq. 11-13, per axis.

    r_t = r_{t-1} + kW_t (m_t - r_{t-1}),  kW_t = k_t / (k_t + 1) + kGain,  k_{t+1} = k_t / (k_t + 1).

    r starts at the first measurement and k at ``k0`` on the first update after it; a frame
    without measurement keeps r and k.
    """

    def __init__(self, *, kgain: float = DEFAULT_KGAIN, k0: float = DEFAULT_K0):
        if not (math.isfinite(kgain) and 0.0 <= kgain <= 1.0):
            raise ValueError(f"kgain must lie in [0, 1], got {kgain}")
        if not (math.isfinite(k0) and k0 > 0):
            raise ValueError(f"k0 must be > 0, got {k0}")
        self.kgain, self.k0 = float(kgain), float(k0)

    def start(self, position):
        self._r = np.array(position, float)
        self._k = np.full(2, self.k0)

    def predict(self):
        return float(self._r[0]), float(self._r[1])

    def correct(self, position):
        weight = self._k / (self._k + 1.0) + self.kgain
        self._r = self._r + weight * (np.asarray(position, float) - self._r)
        self._k = self._k / (self._k + 1.0)
        return float(self._r[0]), float(self._r[1])


class Kalman(PositionFilter):
    """OpenCV's Kalman filter, state (x, y, vx, vy), constant velocity.

    Process noise is white acceleration of variance ``process_noise`` (px²/frame⁴);
    measurement noise has variance ``measurement_noise`` (px²) per axis. A frame without
    measurement keeps the prediction (the filter coasts at constant velocity).
    """

    def __init__(self, *, process_noise: float = 1.0, measurement_noise: float = 25.0):
        if not (process_noise > 0 and measurement_noise > 0):
            raise ValueError("process_noise and measurement_noise must be > 0")
        self.process_noise, self.measurement_noise = float(process_noise), float(measurement_noise)

    def start(self, position):
        kf = cv2.KalmanFilter(4, 2, 0, cv2.CV_64F)
        kf.transitionMatrix = np.array([[1, 0, 1, 0], [0, 1, 0, 1], [0, 0, 1, 0], [0, 0, 0, 1]], np.float64)
        kf.measurementMatrix = np.eye(2, 4, dtype=np.float64)
        g = np.array([[0.25, 0, 0.5, 0], [0, 0.25, 0, 0.5], [0.5, 0, 1, 0], [0, 0.5, 0, 1]])
        kf.processNoiseCov = self.process_noise * g
        kf.measurementNoiseCov = self.measurement_noise * np.eye(2)
        kf.errorCovPost = np.diag([self.measurement_noise, self.measurement_noise, 100.0, 100.0])
        kf.statePost = np.array([[position[0]], [position[1]], [0.0], [0.0]])
        self._kf = kf

    def predict(self):
        state = self._kf.predict()
        return float(state[0, 0]), float(state[1, 0])

    def correct(self, position):
        state = self._kf.correct(np.array([[position[0]], [position[1]]], np.float64))
        return float(state[0, 0]), float(state[1, 0])

    @property
    def velocity(self) -> Point:
        """The current velocity estimate (px per frame)."""
        return float(self._kf.statePost[2, 0]), float(self._kf.statePost[3, 0])
