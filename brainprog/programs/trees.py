"""Programs: four typed trees [EVO_O, EVO_C, EVO_S, EFI] over DEAP's gp module.

Trees are :class:`deap.gp.PrimitiveTree` objects over one
:class:`deap.gp.PrimitiveSetTyped` per tree kind. They are run by a small
interpreter (:func:`evaluate_tree`), never compiled through ``eval``.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from functools import cache

import numpy as np
from deap import gp

from brainprog import primitives
from brainprog.primitives import CONSTANT, IMAGE, PRIMITIVES, TREE_KINDS, TreeKind
from brainprog.primitives.catalogue import APPEARANCE, CONSPICUITY_MAPS, PRIORS

__all__ = [
    "Image",
    "Constant",
    "TYPE_TOKENS",
    "KIND_NAMES",
    "CM_OF_KIND",
    "primitive_set",
    "constant_node",
    "is_constant",
    "evaluate_tree",
    "tree_text",
    "tree_key",
    "terminal_names",
    "used_maps",
    "reads_prior",
    "Program",
    "Step",
    "tree_steps",
]


class Image:
    """DEAP type token of image-valued nodes."""


class Constant:
    """DEAP type token of ephemeral constants (floats in [0, 1])."""


TYPE_TOKENS = {IMAGE: Image, CONSTANT: Constant}
KIND_NAMES = tuple(kind.name for kind in TREE_KINDS)
CM_OF_KIND = {"EVO_O": "CM_O", "EVO_C": "CM_C", "EVO_S": "CM_S"}
"""The conspicuity map each visual-map tree feeds."""


def primitive_set(kind_name: str, *, offered=()) -> gp.PrimitiveSetTyped:
    """The DEAP primitive set of one tree kind (built once), with its optional terminals among ``offered``.

    ``offered`` names optional terminals of any kind (``Iap``, ``CP``); the set takes those of
    ``kind_name``. Every set of a kind shares every node object, so a tree built from one is
    well formed in the others.
    """
    extra = primitives.KINDS_BY_NAME[kind_name].offered_terminals(offered)
    return _extended_set(kind_name, extra) if extra else _plain_set(kind_name)


@cache
def _plain_set(kind_name: str) -> gp.PrimitiveSetTyped:
    kind: TreeKind = primitives.KINDS_BY_NAME[kind_name]
    pset = gp.PrimitiveSetTyped(kind_name, [], Image)
    for prim in kind.primitives():
        pset.addPrimitive(prim, [TYPE_TOKENS[t] for t in prim.arg_types], Image, name=prim.name)
    for name in kind.terminals:
        pset.addTerminal(name, Image, name=name)
    return pset


@cache
def _extended_set(kind_name: str, extra: tuple[str, ...]) -> gp.PrimitiveSetTyped:
    plain = _plain_set(kind_name)
    pset = gp.PrimitiveSetTyped(kind_name, [], Image)
    pset.primitives = defaultdict(list, {k: list(v) for k, v in plain.primitives.items()})
    pset.terminals = defaultdict(list, {k: list(v) for k, v in plain.terminals.items()})
    pset.mapping, pset.context = dict(plain.mapping), dict(plain.context)
    pset.prims_count, pset.terms_count = plain.prims_count, plain.terms_count
    for name in extra:
        pset.addTerminal(name, Image, name=name)
    return pset


def constant_node(value: float) -> gp.Terminal:
    """A constant leaf holding ``value`` (rounded to two decimals for readable programs)."""
    return gp.Terminal(round(float(value), 2), False, Constant)


def is_constant(node) -> bool:
    return isinstance(node, gp.Terminal) and node.ret is Constant


def evaluate_tree(tree, environment, *, stacked: bool = False):
    """Run a tree: terminals are looked up in ``environment`` (a mapping name -> image).

    ``stacked``: the terminals are stacks of images (N x H x W), and so is the result; image ``i``
    of it is the tree run on image ``i`` of each terminal, bit for bit.
    """
    stack = []
    apply = "apply_stack" if stacked else "apply"
    with np.errstate(all="ignore"):
        for node in reversed(tree):
            if isinstance(node, gp.Terminal):
                stack.append(node.value if node.ret is Constant else environment[node.name])
            elif node.arity == 1:
                stack.append(getattr(PRIMITIVES[node.name], apply)(stack.pop()))
            else:
                args = [stack.pop() for _ in range(node.arity)]
                stack.append(getattr(PRIMITIVES[node.name], apply)(*args))
    return stack[0]


def tree_text(tree) -> str:
    """Readable form of a tree, with each primitive's template (papers/001 Table 7 style)."""
    stack = []
    for node in reversed(tree):
        if isinstance(node, gp.Terminal):
            stack.append(repr(node.value) if node.ret is Constant else primitives.TERMINALS[node.name].text)
        else:
            args = [stack.pop() for _ in range(node.arity)]
            stack.append(PRIMITIVES[node.name].text.format(*args))
    text = stack[0]
    return text[1:-1] if text.startswith("(") and text.endswith(")") and _balanced(text[1:-1]) else text


@dataclass(frozen=True)
class Step:
    """One named line of an exported tree (see :func:`tree_steps`).

    Attributes
    ----------
    variable : str
        The name the line's value gets: a terminal's own name, or the tree's prefix and a number.
    primitive : Primitive or None
        The primitive applied, or None for a terminal read.
    args : tuple of str
        The primitive's arguments: earlier variables or constants' literals, in order.
    """

    variable: str
    primitive: primitives.Primitive | None = None
    args: tuple[str, ...] = ()


def tree_steps(tree, prefix: str, *, literal=repr) -> tuple[list[Step], str]:
    """The lines that compute ``tree``, in evaluation order, and the expression of its result.

    Each terminal is read once, at its first use; each primitive node is one line, its variable
    ``prefix`` 1, 2, ... in that order; constants are inlined as ``literal(value)``. The Python and
    the C++ exports both write their trees from these steps.
    """
    steps: list[Step] = []
    seen: set[str] = set()
    count = 0

    def walk(index: int) -> tuple[str, int]:
        nonlocal count
        node = tree[index]
        if is_constant(node):
            return literal(node.value), index + 1
        if isinstance(node, gp.Terminal):
            if node.name not in seen:
                seen.add(node.name)
                steps.append(Step(node.name))
            return node.name, index + 1
        prim = PRIMITIVES[node.name]
        args, after = [], index + 1
        for _ in range(prim.arity):
            arg, after = walk(after)
            args.append(arg)
        count += 1
        steps.append(Step(f"{prefix}{count}", prim, tuple(args)))
        return steps[-1].variable, after

    result, _ = walk(0)
    return steps, result


def _balanced(text: str) -> bool:
    depth = 0
    for char in text:
        depth += {"(": 1, ")": -1}.get(char, 0)
        if depth < 0:
            return False
    return depth == 0


def tree_key(tree) -> str:
    """A string identifying a tree's structure and constants exactly."""
    return " ".join(repr(n.value) if is_constant(n) else n.name for n in tree)


def terminal_names(tree) -> set[str]:
    """The names of the image terminals a tree reads (constants left out)."""
    return {n.name for n in tree if isinstance(n, gp.Terminal) and not is_constant(n)}


def used_maps(efi_tree) -> set[str]:
    """The conspicuity maps (CM_I, CM_O, CM_C, CM_S) an EFI tree reads."""
    return {primitives.TERMINALS[name].base for name in terminal_names(efi_tree)} & CONSPICUITY_MAPS.keys()


def reads_prior(efi_tree) -> bool:
    """True when an EFI tree reads the centre prior ``CP``."""
    return not terminal_names(efi_tree).isdisjoint(PRIORS)


@dataclass
class Program:
    """A brain program: one tree per kind, in the order EVO_O, EVO_C, EVO_S, EFI."""

    trees: list

    def __post_init__(self):
        if len(self.trees) != len(KIND_NAMES):
            raise ValueError(f"a program has {len(KIND_NAMES)} trees, got {len(self.trees)}")

    def tree(self, kind_name: str):
        return self.trees[KIND_NAMES.index(kind_name)]

    def used_kinds(self) -> list[str]:
        """The visual-map trees whose conspicuity map the EFI uses."""
        maps = used_maps(self.tree("EFI"))
        return [kind for kind, cm in CM_OF_KIND.items() if cm in maps]

    @property
    def reads_appearance(self) -> bool:
        """True when a tree the EFI uses reads a taught terminal (``Iap``): it needs an appearance model."""
        return any(not terminal_names(self.tree(kind)).isdisjoint(APPEARANCE) for kind in self.used_kinds())

    def key(self) -> str:
        return " | ".join(tree_key(t) for t in self.trees)

    def text_lines(self) -> list[str]:
        """The four lines of papers/001 Table 7, unused trees marked."""
        used = set(self.used_kinds()) | {"EFI"}
        return [
            f"{kind:<5} = {tree_text(tree)}" + ("" if kind in used else "    [unused]")
            for kind, tree in zip(KIND_NAMES, self.trees)
        ]
