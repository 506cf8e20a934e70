"""Trackers: detectors, trackers, and their scoring on videos."""

__all__ = [
    "appearance",
    "attention",
    "bench",
    "box_masks",
    "detectors",
    "field",
    "filters",
    "fixations",
    "live",
    "outputs",
    "plots",
    "prior",
    "reacquisition",
    "references",
    "registry",
    "rendering",
    "runner",
    "scoring",
    "tables",
    "trackers",
]
