"""Typed primitive sets of brain programming, one module per tree kind.

``TREE_KINDS`` lists them in genome order: EVO_O, EVO_C, EVO_S, EFI.
"""

from brainprog.primitives import catalogue  # noqa: F401  (registers every primitive)
from brainprog.primitives.colour import KIND as EVO_C
from brainprog.primitives.integration import KIND as EFI
from brainprog.primitives.orientation import KIND as EVO_O
from brainprog.primitives.registry import CONSTANT, IMAGE, PRIMITIVES, TERMINALS, Primitive, Terminal, TreeKind
from brainprog.primitives.shape import KIND as EVO_S

TREE_KINDS = (EVO_O, EVO_C, EVO_S, EFI)
KINDS_BY_NAME = {kind.name: kind for kind in TREE_KINDS}

__all__ = [
    "CONSTANT",
    "EFI",
    "EVO_C",
    "EVO_O",
    "EVO_S",
    "IMAGE",
    "KINDS_BY_NAME",
    "PRIMITIVES",
    "TERMINALS",
    "TREE_KINDS",
    "Primitive",
    "Terminal",
    "TreeKind",
]
