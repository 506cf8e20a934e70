"""Reading data: image sets, videos, and fold splits."""

__all__ = ["folds", "images", "readers", "videos"]
