"""Program files: a versioned JSON form that is parsed, never executed.

A tree is a nested list: ``["supr", ["Dx", ["Dx", "Ib"]], ["Dy", "Iy"]]`` --
a primitive is ``[name, arg, ...]``, an image terminal is its name, a constant is
a number. Loading checks every name against the tree kind's whitelist, every
arity and every argument type.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from deap import gp

import primitives
from brainprog.errors import ProgramError
from brainprog.program import KIND_NAMES, Program, constant_node, is_constant, primitive_set
from brainprog.stream import StreamParams
from primitives import CONSTANT, IMAGE

FORMAT = "brainprog-program"
VERSION = 1
MAX_NESTING = 64
"""Deepest tree a program file may hold (the GP engine's hard maximum is far lower)."""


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
    pset = primitive_set(kind_name)
    kind = primitives.KINDS_BY_NAME[kind_name]
    functions, terminals = set(kind.functions), set(kind.terminals)
    nodes = []
    todo = [(data, IMAGE, kind_name, 0)]
    while todo:
        item, expected, where, depth = todo.pop()
        if depth > MAX_NESTING:
            raise ValueError(f"{where}: nested deeper than {MAX_NESTING} levels")
        if expected == CONSTANT:
            if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
                raise ValueError(f"{where}: expected a finite number (constant), got {_show(item)}")
            nodes.append(constant_node(item))
        elif isinstance(item, str):
            if item not in terminals:
                raise ValueError(f"{where}: {item!r} is not a terminal of {kind_name}")
            nodes.append(pset.mapping[item])
        elif isinstance(item, list) and item and isinstance(item[0], str):
            name, args = item[0], item[1:]
            if name not in functions:
                raise ValueError(f"{where}: {name!r} is not a function of {kind_name}")
            prim = primitives.PRIMITIVES[name]
            if len(args) != prim.arity:
                raise ValueError(f"{where}: {name} takes {prim.arity} argument(s), got {len(args)}")
            nodes.append(pset.mapping[name])
            for index in reversed(range(prim.arity)):
                todo.append((args[index], prim.arg_types[index], f"{where}/{name}[{index}]", depth + 1))
        else:
            raise ValueError(f"{where}: expected an image (terminal name or [function, ...]), "
                             f"got {_show(item)}")
    return gp.PrimitiveTree(nodes)


def _show(item) -> str:
    text = json.dumps(item) if isinstance(item, (list, dict, str, int, float, bool)) or item is None else repr(item)
    return text if len(text) <= 40 else text[:37] + "..."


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
        raise ValueError(f"not a brainprog program (missing \"format\": \"{FORMAT}\")")
    version = data.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ValueError(f"invalid version {_show(version)}")
    if version > VERSION:
        raise ValueError(f"written by a newer brainprog (format version {version}; this one reads {VERSION})")
    unknown = set(data) - {"format", "version", "trees", "ads", "meta"}
    if unknown:
        raise ValueError(f"unknown key(s) {sorted(unknown)}")
    trees = data.get("trees")
    if not isinstance(trees, dict) or set(trees) != set(KIND_NAMES):
        raise ValueError(f"\"trees\" must map exactly {list(KIND_NAMES)} to trees")
    program = Program([tree_from_nested(trees[kind], kind) for kind in KIND_NAMES])
    return LoadedProgram(program, _params_from_dict(data.get("ads", {})), _meta(data.get("meta", {})))


def _params_from_dict(data) -> StreamParams:
    if not isinstance(data, dict):
        raise ValueError("\"ads\" must be an object")
    known = set(StreamParams.__dataclass_fields__)
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"\"ads\": unknown key(s) {sorted(unknown)}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    try:
        return StreamParams(**values)
    except TypeError as exc:
        raise ValueError(f"\"ads\": {exc}") from None


def _meta(data) -> dict:
    if not isinstance(data, dict):
        raise ValueError("\"meta\" must be an object")
    return data


def load_program_file(path: Path) -> LoadedProgram:
    """Read a program file; any problem is a :class:`ProgramError` naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProgramError(f"{path}: no such program file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ProgramError(f"{path}: cannot read program file ({exc.__class__.__name__})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ProgramError(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise ProgramError(f"{path}: JSON nested too deeply") from None
    try:
        return program_from_dict(data)
    except ValueError as exc:
        raise ProgramError(f"{path}: {exc}") from None


def save_program_file(path: Path, program: Program, *, params: StreamParams | None = None,
                      meta: dict | None = None) -> Path:
    """Write a program file atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(program_to_dict(program, params=params, meta=meta), indent=1) + "\n",
                   encoding="utf-8")
    os.replace(tmp, path)
    return path
