"""The trackers by name, and their defaults (standard library only, so the CLI can list them fast)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DEFAULT_KGAIN", "DEFAULT_K0", "TrackerEntry", "TRACKERS", "BP_TRACKERS"]

DEFAULT_KGAIN = 0.5
"""Default kGain of papers/001 Eq. 13. As t grows kW_t tends to kGain, so the closed loop
becomes exponential smoothing with weight kGain on each new centroid: 0.5 cuts white
centroid noise to a third of its variance for a lag of about one frame's motion."""
DEFAULT_K0 = 1.0
"""Initial k_t of Eq. 13 (the paper initialises it without giving the value)."""


@dataclass(frozen=True)
class TrackerEntry:
    """One tracker of the registry: what it is and whether it runs a detector."""

    summary: str
    needs_detector: bool


TRACKERS: dict[str, TrackerEntry] = {
    "open": TrackerEntry("the proto-object's centroid on every frame (papers/001 Eq. 9-10)", True),
    "closed": TrackerEntry("the prediction filter of papers/001 Eq. 11-13", True),
    "kalman": TrackerEntry("a constant-velocity Kalman filter on the centroid", True),
    "mil": TrackerEntry("OpenCV's MIL tracker, given the first frame's box", False),
    "csrt": TrackerEntry("OpenCV's CSRT tracker, given the first frame's box", False),
    "kcf": TrackerEntry("OpenCV's KCF tracker, given the first frame's box", False),
    "boosting": TrackerEntry("OpenCV's Boosting tracker (legacy module), given the first frame's box", False),
    "mosse": TrackerEntry("OpenCV's MOSSE tracker (legacy module), given the first frame's box", False),
    "medianflow": TrackerEntry("OpenCV's MedianFlow tracker (legacy module), given the first frame's box", False),
    "tld": TrackerEntry("OpenCV's TLD tracker (legacy module), given the first frame's box", False),
}
"""Every tracker by name, for :func:`make_tracker` and the CLI."""
BP_TRACKERS = tuple(name for name, entry in TRACKERS.items() if entry.needs_detector)
"""The trackers driven by a detector (no initial box needed)."""
