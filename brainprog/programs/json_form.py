"""The JSON form of a program: a versioned dict, checked against the primitive whitelist.

A tree is a nested list, ``["supr", ["Dx", "Dx_Ib"], "Dy_Iy"]`` -- a primitive is
``[name, arg, ...]``, an image terminal is its name, a constant is a number. Reading checks
every name against the tree kind's whitelist, every arity and every argument type, and
raises ``ValueError`` with one line saying what is wrong; nothing is ever executed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from deap import gp

from brainprog import primitives
from brainprog.ads.saliency import StreamParams, is_resolution, params_from_dict
from brainprog.primitives import CONSTANT, IMAGE, PRIMITIVES
from brainprog.programs.trees import KIND_NAMES, Program, constant_node, is_constant, primitive_set
from brainprog.records import show_value
from brainprog.safety import MAX_RESOLUTION_SIDE, MAX_TREE_DEPTH, MIN_IMAGE_SIDE

__all__ = [
    "FORMAT",
    "VERSION",
    "MAX_NESTING",
    "MAX_CONSTANT",
    "LoadedProgram",
    "tree_to_nested",
    "tree_from_nested",
    "program_to_dict",
    "program_from_dict",
    "checked_meta",
    "one_line",
    "json_default",
]

FORMAT = "brainprog-program"
VERSION = 1
MAX_NESTING = MAX_TREE_DEPTH
"""Deepest tree a program file may hold (the GP engine's default hard maximum is far lower)."""
MAX_CONSTANT = 1.0e6
"""Largest magnitude of a constant (the primitives' output bound)."""


@dataclass
class LoadedProgram:
    """A program read from a file, with the skeleton parameters it was evolved with."""

    program: Program
    params: StreamParams = field(default_factory=StreamParams)
    meta: dict = field(default_factory=dict)


def tree_to_nested(tree) -> object:
    """The nested-list form of a DEAP tree."""
    stack = []
    for node in reversed(tree):
        if isinstance(node, gp.Terminal):
            stack.append(node.value if is_constant(node) else node.name)
        else:
            stack.append([node.name] + [stack.pop() for _ in range(node.arity)])
    return stack[0]


def tree_from_nested(data, kind_name: str) -> gp.PrimitiveTree:
    """Parse the nested-list form of one tree, checking names, arities and types.

    Raises ``ValueError`` with a message saying where the problem is.
    """
    kind = primitives.KINDS_BY_NAME[kind_name]
    pset = primitive_set(kind_name, offered=kind.optional_terminals)
    functions, terminals = set(kind.functions), set(kind.file_terminal_names())
    nodes = []
    todo = [(data, IMAGE, kind_name, 0)]
    while todo:
        item, expected, where, depth = todo.pop()
        if depth > MAX_NESTING:
            raise ValueError(f"{kind_name}: nested deeper than {MAX_NESTING} levels")
        if expected == CONSTANT:
            nodes.append(constant_node(_constant(item, where)))
        elif isinstance(item, str):
            if item not in terminals:
                raise ValueError(f"{_at(where)}: {show_value(item)} is not a terminal of {kind_name}")
            nodes.append(pset.mapping[item])
        elif isinstance(item, list) and item and isinstance(item[0], str):
            name, args = item[0], item[1:]
            if name not in functions:
                raise ValueError(f"{_at(where)}: {show_value(name)} is not a function of {kind_name}")
            prim = PRIMITIVES[name]
            if len(args) != prim.arity:
                raise ValueError(f"{_at(where)}: {name} takes {prim.arity} argument(s), got {len(args)}")
            nodes.append(pset.mapping[name])
            for index in reversed(range(prim.arity)):
                todo.append((args[index], prim.arg_types[index], f"{where}/{name}[{index}]", depth + 1))
        else:
            raise ValueError(
                f"{_at(where)}: expected an image (terminal name or [function, ...]), got {show_value(item)}"
            )
    return gp.PrimitiveTree(nodes)


def _constant(item, where: str) -> float:
    """A constant's value, or ``ValueError``: a finite number of magnitude <= MAX_CONSTANT."""
    if isinstance(item, bool) or not isinstance(item, (int, float)):
        raise ValueError(f"{_at(where)}: expected a number (constant), got {show_value(item)}")
    try:
        value = float(item)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value) or abs(value) > MAX_CONSTANT:
        raise ValueError(f"{_at(where)}: constant {show_value(item)} is not a finite number within +-{MAX_CONSTANT:g}")
    return value


def _at(where: str) -> str:
    """A node's path for messages, its middle elided when long."""
    return where if len(where) <= 80 else f"{where.split('/', 1)[0]}/.../{where[-60:].split('/', 1)[-1]}"


def program_to_dict(program: Program, *, params: StreamParams | None = None, meta: dict | None = None) -> dict:
    """The JSON-ready form of a program."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "trees": {kind: tree_to_nested(tree) for kind, tree in zip(KIND_NAMES, program.trees)},
        "ads": (params or StreamParams()).as_dict(),
        "meta": meta or {},
    }


def program_from_dict(data) -> LoadedProgram:
    """Parse the JSON form of a program; ``ValueError`` says what is wrong."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f'not a brainprog program (missing "format": "{FORMAT}")')
    version = data.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ValueError(f"invalid version {show_value(version)}")
    if version > VERSION:
        raise ValueError(
            f"written by a newer brainprog (format version {show_value(version)}; this one reads {VERSION})"
        )
    unknown = set(data) - {"format", "version", "trees", "ads", "meta"}
    if unknown:
        raise ValueError(f"unknown key(s) {show_value(sorted(unknown))}")
    trees = data.get("trees")
    if not isinstance(trees, dict) or set(trees) != set(KIND_NAMES):
        raise ValueError(f'"trees" must map exactly {list(KIND_NAMES)} to trees')
    program = Program([tree_from_nested(trees[kind], kind) for kind in KIND_NAMES])
    return LoadedProgram(program, params_from_dict(data.get("ads", {})), checked_meta(data.get("meta", {})))


def checked_meta(data) -> dict:
    """A file's ``meta`` object, its ``resolution`` (if any) checked; ``ValueError`` otherwise."""
    if not isinstance(data, dict):
        raise ValueError('"meta" must be an object')
    if "resolution" in data and data["resolution"] is not None and not is_resolution(data["resolution"]):
        raise ValueError(
            f'"meta": resolution must be [width, height], integers in [{MIN_IMAGE_SIDE}, {MAX_RESOLUTION_SIDE}], '
            f"got {show_value(data['resolution'])}"
        )
    return data


def one_line(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else exc.__class__.__name__


def json_default(value):
    """JSON form of the NumPy scalars, arrays and paths that run metadata may hold."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
