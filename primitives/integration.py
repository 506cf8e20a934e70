"""EFI: feature integration of the conspicuity maps (papers/001 Table 4, plus exp(x, k) of Table 7)."""

from brainprog.primitives.catalogue import CONSPICUITY_MAPS, INTEGRATION_DERIVATIVES
from brainprog.primitives.orientation import FUNCTIONS
from brainprog.primitives.registry import TreeKind

TERMINALS = tuple(CONSPICUITY_MAPS) + tuple(f"{d}_{m}" for d in INTEGRATION_DERIVATIVES for m in CONSPICUITY_MAPS)

KIND = TreeKind("EFI", "saliency map SM from the conspicuity maps", FUNCTIONS, TERMINALS)
