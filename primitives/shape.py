"""EVO_S: the shape operator (papers/001 Table 3, plus perim of Table 7)."""

from brainprog.primitives.catalogue import COLOUR_CHANNELS
from brainprog.primitives.registry import TreeKind

__all__ = ["FUNCTIONS", "TERMINALS", "KIND"]

FUNCTIONS = (
    "add",
    "sub",
    "mul",
    "div",
    "round",
    "floor",
    "ceil",
    "dilate_diamond",
    "dilate_square",
    "dilate_disk",
    "erode_diamond",
    "erode_square",
    "erode_disk",
    "skeleton",
    "boundary",
    "perim",
    "hitmiss_diamond",
    "hitmiss_square",
    "hitmiss_disk",
    "top_hat",
    "bottom_hat",
    "open",
    "close",
)
TERMINALS = tuple(COLOUR_CHANNELS)

KIND = TreeKind("EVO_S", "shape visual map VM_S from the colour channels", FUNCTIONS, TERMINALS)
