"""Typed generation and variation of brain programs (papers/001 §3.3, Figs. 5-6).

Every operator takes a ``numpy.random.Generator``; none uses the global
``random``. Generators never ask for a primitive of a type that has none
(the constant type has only terminals), the trap of DEAP's ``genFull``/``genGrow``
(its issues #7, #579). Subtree crossover and mutation only exchange subtrees of
the same type, so every tree stays well typed.
"""

from __future__ import annotations

from deap import gp

from brainprog.programs.trees import KIND_NAMES, Constant, Image, Program, constant_node, primitive_set

__all__ = [
    "generate_tree",
    "ramped_tree",
    "random_program",
    "copy_program",
    "crossover_chromosome",
    "crossover_subtree",
    "mutate_tree",
    "mutate_subtree",
    "mutate_point",
    "heights",
    "size",
]


def _terminals(pset, type_):
    return pset.terminals.get(type_, [])


def _primitives(pset, type_):
    return pset.primitives.get(type_, [])


def generate_tree(kind_name: str, rng, min_depth: int, max_depth: int, method: str, *, offered=()) -> gp.PrimitiveTree:
    """A random well-typed tree of height in [min_depth, max_depth] ('full' or 'grow').

    A type with no primitives (constants) always gets a terminal, whatever the depth.
    ``offered`` names the optional terminals offered too (``Iap``, ``CP``; see :func:`primitive_set`).
    """
    pset = primitive_set(kind_name, offered=offered)
    height = int(rng.integers(min_depth, max_depth + 1))
    nodes = []
    todo = [(Image, 0)]
    while todo:
        type_, depth = todo.pop()
        if type_ is Constant:
            nodes.append(constant_node(rng.random()))
            continue
        prims = _primitives(pset, type_)
        terms = _terminals(pset, type_)
        at_leaf = depth >= height or not prims
        if not at_leaf and method == "grow" and depth >= min_depth:
            at_leaf = rng.random() < len(terms) / (len(terms) + len(prims))
        if at_leaf:
            nodes.append(terms[int(rng.integers(len(terms)))])
        else:
            prim = prims[int(rng.integers(len(prims)))]
            nodes.append(prim)
            for arg in reversed(prim.args):
                todo.append((arg, depth + 1))
    return gp.PrimitiveTree(nodes)


def ramped_tree(kind_name: str, rng, min_depth: int, max_depth: int, *, offered=()) -> gp.PrimitiveTree:
    """Ramped half-and-half: 'full' or 'grow' with equal chance."""
    method = "full" if rng.random() < 0.5 else "grow"
    return generate_tree(kind_name, rng, min_depth, max_depth, method, offered=offered)


def random_program(rng, min_depth: int = 1, max_depth: int = 4, *, offered=()) -> Program:
    """A random program: one ramped half-and-half tree per kind."""
    return Program([ramped_tree(kind, rng, min_depth, max_depth, offered=offered) for kind in KIND_NAMES])


def copy_program(program: Program) -> Program:
    return Program([gp.PrimitiveTree(list(tree)) for tree in program.trees])


def _node_type(node):
    return node.ret


def _pick_node(tree, rng, type_=None) -> int | None:
    """Index of a random node (of ``type_`` if given); image nodes only when no type is given."""
    wanted = Image if type_ is None else type_
    candidates = [i for i, node in enumerate(tree) if _node_type(node) is wanted]
    return candidates[int(rng.integers(len(candidates)))] if candidates else None


def crossover_chromosome(a: Program, b: Program, rng) -> tuple[Program, Program]:
    """One-point crossover of the lists of trees (a cut between two tree kinds)."""
    cut = int(rng.integers(1, len(KIND_NAMES)))
    return (Program(a.trees[:cut] + b.trees[cut:]), Program(b.trees[:cut] + a.trees[cut:]))


def crossover_subtree(a: Program, b: Program, rng) -> tuple[Program, Program]:
    """Classic subtree crossover inside one tree kind, exchanging subtrees of the same type."""
    index = int(rng.integers(len(KIND_NAMES)))
    ta, tb = a.trees[index], b.trees[index]
    type_ = Constant if rng.random() < 0.1 and _pick_node(ta, rng, Constant) is not None else Image
    ia, ib = _pick_node(ta, rng, type_), _pick_node(tb, rng, type_)
    if ia is None or ib is None:
        return a, b
    sa, sb = ta.searchSubtree(ia), tb.searchSubtree(ib)
    new_a = gp.PrimitiveTree(ta[: sa.start] + tb[sb] + ta[sa.stop :])
    new_b = gp.PrimitiveTree(tb[: sb.start] + ta[sa] + tb[sb.stop :])
    trees_a, trees_b = list(a.trees), list(b.trees)
    trees_a[index], trees_b[index] = new_a, new_b
    return Program(trees_a), Program(trees_b)


def mutate_tree(program: Program, rng, min_depth: int, max_depth: int, *, offered=()) -> Program:
    """Chromosome-level mutation: one whole tree replaced by a new random one."""
    index = int(rng.integers(len(KIND_NAMES)))
    trees = list(program.trees)
    trees[index] = ramped_tree(KIND_NAMES[index], rng, min_depth, max_depth, offered=offered)
    return Program(trees)


def mutate_subtree(program: Program, rng, max_subtree_depth: int, *, offered=()) -> Program:
    """Gene-level subtree mutation: a random image subtree replaced by a new grown one."""
    index = int(rng.integers(len(KIND_NAMES)))
    tree = program.trees[index]
    at = _pick_node(tree, rng)
    span = tree.searchSubtree(at)
    fresh = generate_tree(KIND_NAMES[index], rng, 0, max_subtree_depth, "grow", offered=offered)
    trees = list(program.trees)
    trees[index] = gp.PrimitiveTree(tree[: span.start] + list(fresh) + tree[span.stop :])
    return Program(trees)


def mutate_point(program: Program, rng, *, offered=()) -> Program:
    """Gene-level point mutation: one node replaced by another of the same signature.

    A constant is redrawn; a terminal becomes another terminal; a primitive another
    primitive with the same argument types.
    """
    index = int(rng.integers(len(KIND_NAMES)))
    pset = primitive_set(KIND_NAMES[index], offered=offered)
    tree = list(program.trees[index])
    at = int(rng.integers(len(tree)))
    node = tree[at]
    if node.ret is Constant:
        tree[at] = constant_node(rng.random())
    elif isinstance(node, gp.Terminal):
        terms = _terminals(pset, node.ret)
        tree[at] = terms[int(rng.integers(len(terms)))]
    else:
        same = [p for p in _primitives(pset, node.ret) if p.args == node.args]
        tree[at] = same[int(rng.integers(len(same)))]
    trees = list(program.trees)
    trees[index] = gp.PrimitiveTree(tree)
    return Program(trees)


def heights(program: Program) -> list[int]:
    return [tree.height for tree in program.trees]


def size(program: Program) -> int:
    return sum(len(tree) for tree in program.trees)
