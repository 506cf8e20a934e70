"""EVO_C: the colour operator (papers/001 Table 2, plus exp(x, k) of Table 7)."""

from brainprog.primitives.catalogue import APPEARANCE, COLOUR_CHANNELS, OPPONENTS
from brainprog.primitives.registry import TreeKind

__all__ = ["FUNCTIONS", "TERMINALS", "KIND"]

FUNCTIONS = (
    "add",
    "sub",
    "mul",
    "div",
    "abs_add",
    "abs_sub",
    "sqrt",
    "square",
    "log2",
    "exp",
    "exp_k",
    "complement",
    "thresh",
)
TERMINALS = tuple(COLOUR_CHANNELS) + tuple(OPPONENTS)

KIND = TreeKind(
    "EVO_C", "colour visual map VM_C from the colour channels and opponencies", FUNCTIONS, TERMINALS, tuple(APPEARANCE)
)
