"""EVO_O: the orientation operator (papers/001 Table 1, plus supr and exp(x, k))."""

from brainprog.primitives.catalogue import COLOUR_CHANNELS, ORIENTATION_DERIVATIVES
from brainprog.primitives.registry import TreeKind

__all__ = ["FUNCTIONS", "TERMINALS", "KIND"]

FUNCTIONS = (
    "add",
    "abs_add",
    "sub",
    "abs_sub",
    "abs",
    "mul",
    "div",
    "square",
    "sqrt",
    "log2",
    "half",
    "Dx",
    "Dy",
    "G1",
    "G2",
    "supr",
    "exp_k",
)
TERMINALS = tuple(COLOUR_CHANNELS) + tuple(f"{d}_{c}" for d in ORIENTATION_DERIVATIVES for c in COLOUR_CHANNELS)

KIND = TreeKind("EVO_O", "orientation visual map VM_O from the colour channels", FUNCTIONS, TERMINALS)
