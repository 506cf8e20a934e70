"""Reading data: image sets, videos, and fold splits."""

__all__ = ["augment", "folds", "images", "readers", "streams", "videos"]
