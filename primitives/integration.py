"""EFI: feature integration of the conspicuity maps (papers/001 Table 4, plus exp(x, k) of Table 7).

The centre prior ``CP`` is an optional terminal, a departure from papers/001 (``gp.centre_prior``).
"""

from brainprog.primitives.catalogue import CONSPICUITY_MAPS, INTEGRATION_DERIVATIVES, PRIORS
from brainprog.primitives.orientation import FUNCTIONS
from brainprog.primitives.registry import TreeKind

__all__ = ["TERMINALS", "KIND"]

TERMINALS = tuple(CONSPICUITY_MAPS) + tuple(f"{d}_{m}" for d in INTEGRATION_DERIVATIVES for m in CONSPICUITY_MAPS)

KIND = TreeKind("EFI", "saliency map SM from the conspicuity maps", FUNCTIONS, TERMINALS, tuple(PRIORS))
