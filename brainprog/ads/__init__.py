"""The artificial dorsal stream: the fixed skeleton, its parameters and terminals, Itti-Koch, its top-down weights."""

__all__ = ["itti", "saliency", "skeleton", "topdown"]
