"""Simplification of programs on export: exact rewrites and removal of dead trees.

Every rule preserves the interpreter's output value for value (tests/programs/test_simplify.py
checks each on real images). Our type system has no image-valued constant
subtrees (every image subtree reads a terminal), so constant folding is limited
to the one constant-argument case, ``exp(x, 1.0) -> exp(x)``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from brainprog import primitives
from brainprog.primitives.catalogue import COLOUR_CHANNELS, CONSPICUITY_MAPS
from brainprog.programs.json_form import tree_from_nested, tree_to_nested
from brainprog.programs.trees import CM_OF_KIND, KIND_NAMES, Program, used_maps

__all__ = [
    "ALWAYS_NONNEGATIVE",
    "NONNEGATIVE_IF_ARGS",
    "NONNEGATIVE_TERMINALS",
    "INTEGER_VALUED",
    "EVEN_OF_ABS",
    "IDEMPOTENT",
    "nonnegative",
    "Rule",
    "RULES",
    "Removal",
    "Simplified",
    "simplify",
]

ALWAYS_NONNEGATIVE = frozenset({"abs", "abs_add", "abs_sub", "square", "sqrt", "exp_k"})
"""Primitives whose output is >= 0 whatever their input."""
NONNEGATIVE_IF_ARGS = frozenset({"add", "mul", "div", "half"})
"""Primitives whose output is >= 0 when all their image arguments are."""
NONNEGATIVE_TERMINALS = frozenset(COLOUR_CHANNELS) | frozenset(CONSPICUITY_MAPS)
"""Terminals with values >= 0 (colour channels in [0, 1]; conspicuity maps are normalised to [0, 1])."""
INTEGER_VALUED = frozenset({"round", "floor", "ceil", "perim", "skeleton"})
"""Primitives whose output holds only integers."""
EVEN_OF_ABS = frozenset({"sqrt", "log2", "square"})
"""Primitives with f(|x|) == f(x) exactly (sqrt and log2 take |x| themselves; (-x)^2 == x^2)."""
IDEMPOTENT = frozenset({"open", "close"})
"""Primitives with f(f(x)) == f(x) (opening and closing by a symmetric element, mirrored borders)."""


def _head(node):
    return node[0] if isinstance(node, list) else None


def nonnegative(node) -> bool:
    """True when a nested-form subtree's value is >= 0 at every pixel of every image."""
    if isinstance(node, str):
        return node in NONNEGATIVE_TERMINALS
    name, args = node[0], [a for a in node[1:] if not isinstance(a, float)]
    if name in ALWAYS_NONNEGATIVE:
        return True
    if name == "supr":
        return any(nonnegative(a) for a in args)
    return name in NONNEGATIVE_IF_ARGS and all(nonnegative(a) for a in args)


@dataclass(frozen=True)
class Rule:
    """A rewrite: ``apply(node, functions)`` returns the replacement, or None where it does not apply."""

    name: str
    apply: Callable


RULES = (
    Rule("abs(x) -> x for x >= 0", lambda n, f: n[1] if n[0] == "abs" and nonnegative(n[1]) else None),
    Rule(
        "f(|x|) -> f(x) for f in sqrt, log2, square",
        lambda n, f: [n[0], n[1][1]] if n[0] in EVEN_OF_ABS and _head(n[1]) == "abs" else None,
    ),
    Rule("supr(x, x) -> x", lambda n, f: n[1] if n[0] == "supr" and n[1] == n[2] else None),
    Rule(
        "round/floor/ceil(x) -> x for integer-valued x",
        lambda n, f: n[1] if n[0] in ("round", "floor", "ceil") and _head(n[1]) in INTEGER_VALUED else None,
    ),
    Rule(
        "open(open(x)) -> open(x), close(close(x)) -> close(x)",
        lambda n, f: n[1] if n[0] in IDEMPOTENT and _head(n[1]) == n[0] else None,
    ),
    Rule(
        "exp(x, 1.0) -> exp(x)", lambda n, f: ["exp", n[1]] if n[0] == "exp_k" and n[2] == 1.0 and "exp" in f else None
    ),
)


@dataclass(frozen=True)
class Removal:
    """One simplification step: in which tree, what was done, how many nodes it removed."""

    kind: str
    what: str
    nodes: int


@dataclass
class Simplified:
    """A simplified program and what was removed from it."""

    program: Program
    removals: list[Removal] = field(default_factory=list)

    def nodes_removed(self) -> int:
        return sum(r.nodes for r in self.removals)

    def lines(self) -> list[str]:
        """One line per (tree, rule): how often it applied and the nodes it removed."""
        counts, nodes = Counter(), Counter()
        for removal in self.removals:
            counts[removal.kind, removal.what] += 1
            nodes[removal.kind, removal.what] += removal.nodes
        return [
            f"{kind}: {what}"
            + (f" (x{counts[kind, what]})" if counts[kind, what] > 1 else "")
            + f", {nodes[kind, what]} node(s) removed"
            for kind, what in counts
        ]


def _size(node) -> int:
    return 1 + sum(_size(a) for a in node[1:]) if isinstance(node, list) else 1


def _rewrite(node, functions: frozenset, kind: str, removals: list):
    """Apply RULES bottom-up until none applies (each rule shrinks the tree, so this ends)."""
    if not isinstance(node, list):
        return node
    node = [node[0]] + [_rewrite(a, functions, kind, removals) for a in node[1:]]
    while isinstance(node, list):
        for rule in RULES:
            out = rule.apply(node, functions)
            if out is not None:
                removals.append(Removal(kind, rule.name, _size(node) - _size(out)))
                node = out
                break
        else:
            break
    return node


def simplify(program: Program, *, dead_trees: bool = True) -> Simplified:
    """Apply the exact rewrites to every tree; with ``dead_trees`` replace each visual-map tree
    whose conspicuity map the EFI does not read by the kind's first terminal (``Ir``)."""
    removals: list[Removal] = []
    trees = []
    for kind_name, tree in zip(KIND_NAMES, program.trees):
        kind = primitives.KINDS_BY_NAME[kind_name]
        nested = _rewrite(tree_to_nested(tree), frozenset(kind.functions), kind_name, removals)
        trees.append(tree_from_nested(nested, kind_name))
    if dead_trees:
        used = used_maps(trees[KIND_NAMES.index("EFI")])
        for index, kind_name in enumerate(KIND_NAMES):
            cm = CM_OF_KIND.get(kind_name)
            if cm is not None and cm not in used and len(trees[index]) > 1:
                removals.append(Removal(kind_name, f"unused tree (the EFI does not read {cm})", len(trees[index]) - 1))
                first = primitives.KINDS_BY_NAME[kind_name].terminals[0]
                trees[index] = tree_from_nested(first, kind_name)
    return Simplified(Program(trees), removals)
