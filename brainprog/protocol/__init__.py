"""Experiments: configs, the protocol, tables and baselines."""

__all__ = [
    "baselines",
    "chain",
    "committees",
    "comparison",
    "config",
    "detect_images",
    "experiment",
    "fronts",
    "locking",
    "picking",
    "pixel_classifier",
    "results",
    "scoring",
    "sweep",
    "tables",
    "teach_video",
    "teaching",
]
