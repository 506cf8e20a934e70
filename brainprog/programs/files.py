"""Program files: a versioned JSON form and the readable text form, parsed, never executed.

JSON: a tree is a nested list, ``["supr", ["Dx", "Dx_Ib"], "Dy_Iy"]`` -- a primitive
is ``[name, arg, ...]``, an image terminal is its name, a constant is a number.

Text (files ending in ``.txt``): the four lines of papers/001 Table 7 as written by
:mod:`brainprog.programs.export`, e.g. ``EVO_O = supr(Dx(Dx(Ib)), Dy(Iy))``, parsed by a small
recursive-descent parser built from the primitives' text templates; ``#`` lines are
comments and an optional ``ADS = {...}`` line holds the skeleton parameters as JSON.

Either way, loading checks every name against the tree kind's whitelist, every
arity and every argument type; any problem is one line naming the file and the problem.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from deap import gp

from brainprog import primitives
from brainprog.ads.saliency import StreamParams
from brainprog.errors import ProgramError
from brainprog.primitives import CONSTANT, IMAGE, PRIMITIVES, TERMINALS
from brainprog.programs.trees import KIND_NAMES, Program, constant_node, is_constant, primitive_set

FORMAT = "brainprog-program"
VERSION = 1
MAX_NESTING = 64
"""Deepest tree a program file may hold (the GP engine's hard maximum is far lower)."""
MAX_FILE_BYTES = 4 * 1024 * 1024
"""Largest program file read (real programs are a few kilobytes)."""
MAX_LEVELS = 16
"""Most pyramid levels (and centres or deltas) a program file may ask for."""
MAX_CONSTANT = 1.0e6
"""Largest magnitude of a constant (the primitives' output bound)."""
TEXT_SUFFIX = ".txt"
"""Program files with this suffix are read in the text form, all others as JSON."""
ADS_LABEL = "ADS"
RESOLUTION_LABEL = "RESOLUTION"
"""Text-form line holding the evaluation resolution [width, height] the program was evolved at."""
"""Label of the text form's skeleton-parameter line."""
UNUSED_MARK = "[unused]"
"""What :meth:`Program.text_lines` appends to a tree whose conspicuity map the EFI ignores."""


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
    pset = primitive_set(kind_name, taught=True)
    kind = primitives.KINDS_BY_NAME[kind_name]
    functions, terminals = set(kind.functions), set(kind.terminal_names(taught=True))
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
                raise ValueError(f"{_at(where)}: {_show(item)} is not a terminal of {kind_name}")
            nodes.append(pset.mapping[item])
        elif isinstance(item, list) and item and isinstance(item[0], str):
            name, args = item[0], item[1:]
            if name not in functions:
                raise ValueError(f"{_at(where)}: {_show(name)} is not a function of {kind_name}")
            prim = PRIMITIVES[name]
            if len(args) != prim.arity:
                raise ValueError(f"{_at(where)}: {name} takes {prim.arity} argument(s), got {len(args)}")
            nodes.append(pset.mapping[name])
            for index in reversed(range(prim.arity)):
                todo.append((args[index], prim.arg_types[index], f"{where}/{name}[{index}]", depth + 1))
        else:
            raise ValueError(f"{_at(where)}: expected an image (terminal name or [function, ...]), got {_show(item)}")
    return gp.PrimitiveTree(nodes)


def _constant(item, where: str) -> float:
    """A constant's value, or ``ValueError``: a finite number of magnitude <= MAX_CONSTANT."""
    if isinstance(item, bool) or not isinstance(item, (int, float)):
        raise ValueError(f"{_at(where)}: expected a number (constant), got {_show(item)}")
    try:
        value = float(item)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value) or abs(value) > MAX_CONSTANT:
        raise ValueError(f"{_at(where)}: constant {_show(item)} is not a finite number within +-{MAX_CONSTANT:g}")
    return value


def _at(where: str) -> str:
    """A node's path for messages, its middle elided when long."""
    return where if len(where) <= 80 else f"{where.split('/', 1)[0]}/.../{where[-60:].split('/', 1)[-1]}"


def _show(item, limit: int = 40) -> str:
    """A short one-line ASCII rendering of a JSON value for messages (bounded depth)."""
    if isinstance(item, list):
        text = "[" + ", ".join(_show(x, 12) for x in item[:3]) + (", ...]" if len(item) > 3 else "]")
    elif isinstance(item, dict):
        text = "an object"
    elif isinstance(item, str) or item is None or isinstance(item, (bool, float)):
        text = json.dumps(item)
    elif isinstance(item, int):
        text = str(item) if abs(item) < 10**limit else "a huge integer"
    else:
        text = type(item).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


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
        raise ValueError(f"invalid version {_show(version)}")
    if version > VERSION:
        raise ValueError(f"written by a newer brainprog (format version {_show(version)}; this one reads {VERSION})")
    unknown = set(data) - {"format", "version", "trees", "ads", "meta"}
    if unknown:
        raise ValueError(f"unknown key(s) {_show(sorted(unknown))}")
    trees = data.get("trees")
    if not isinstance(trees, dict) or set(trees) != set(KIND_NAMES):
        raise ValueError(f'"trees" must map exactly {list(KIND_NAMES)} to trees')
    program = Program([tree_from_nested(trees[kind], kind) for kind in KIND_NAMES])
    return LoadedProgram(program, _params_from_dict(data.get("ads", {})), _meta(data.get("meta", {})))


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _params_from_dict(data) -> StreamParams:
    """Skeleton parameters from JSON, each value type-checked before StreamParams validates it."""
    if not isinstance(data, dict):
        raise ValueError('"ads" must be an object')
    unknown = set(data) - set(StreamParams.__dataclass_fields__)
    if unknown:
        raise ValueError(f'"ads": unknown key(s) {_show(sorted(unknown))}')
    values = {}
    for key, value in data.items():
        if key in ("centres", "deltas"):
            if not isinstance(value, list) or not 0 < len(value) <= MAX_LEVELS or not all(_is_int(v) for v in value):
                raise ValueError(f'"ads": {key} must be a list of 1 to {MAX_LEVELS} integers')
            values[key] = tuple(value)
        elif key in ("levels", "cm_level"):
            if not _is_int(value):
                raise ValueError(f'"ads": {key} must be an integer, got {_show(value)}')
            values[key] = value
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'"ads": {key} must be a number, got {_show(value)}')
            values[key] = float(value)
    if values.get("levels", 0) > MAX_LEVELS:
        raise ValueError(f'"ads": levels must be <= {MAX_LEVELS}, got {_show(values["levels"])}')
    try:
        return StreamParams(**values)
    except ValueError as exc:
        raise ValueError(f'"ads": {exc}') from None


def _meta(data) -> dict:
    if not isinstance(data, dict):
        raise ValueError('"meta" must be an object')
    return data


# --- the text form --------------------------------------------------------------

_POSTFIX_TEMPLATES = {"({0})^2": "^2", "({0}/2)": "/2"}


def _template_rules() -> tuple[dict, dict, dict, dict]:
    """Parsing rules read off the primitives' text templates.

    Returns (calls: (name, arity) -> primitive, infix: operator -> primitive,
    bars: None | '+' | '-' -> primitive, postfix: '^2' | '/2' -> primitive).
    """
    calls, infix, bars, postfix = {}, {}, {}, {}
    for name, prim in PRIMITIVES.items():
        if match := re.fullmatch(r"([A-Za-z][\w-]*)\(\{0\}(, \{1\})?\)", prim.text):
            calls[(match[1], prim.arity)] = name
        elif match := re.fullmatch(r"\(\{0\} ([-+*/]) \{1\}\)", prim.text):
            infix[match[1]] = name
        elif match := re.fullmatch(r"\|\{0\}(?: ([-+]) \{1\})?\|", prim.text):
            bars[match[1]] = name
        elif prim.text in _POSTFIX_TEMPLATES:
            postfix[_POSTFIX_TEMPLATES[prim.text]] = name
    return calls, infix, bars, postfix


_CALLS, _INFIX, _BARS, _POSTFIX = _template_rules()
_CALL_NAMES = {name for name, _ in _CALLS}
_TERMINAL_BY_TEXT = {t.text: t.name for t in TERMINALS.values()}
_SPACE = re.compile(r"\s*")
_TOKEN = re.compile(
    r"(?:(?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
    r"|(?P<name>"
    + "".join(re.escape(n) + "|" for n in sorted((n for n in _CALL_NAMES if "-" in n), key=len, reverse=True))
    + r"[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<punct>[()|,+\-*/^]))"
)


def _tokenize(source: str) -> list[tuple[str, object, int]]:
    """(kind, value, column) tokens; kind is 'number', 'name', 'punct' or 'end'."""
    tokens, pos = [], _SPACE.match(source).end()
    while pos < len(source):
        match = _TOKEN.match(source, pos)
        if match is None:
            raise ValueError(f"column {pos + 1}: unexpected character {ascii(source[pos])}")
        kind = match.lastgroup
        tokens.append((kind, float(match[kind]) if kind == "number" else match[kind], pos + 1))
        pos = _SPACE.match(source, match.end()).end()
    tokens.append(("end", None, len(source) + 1))
    return tokens


class _TextTree:
    """Recursive-descent parser of one tree's text into the nested-list form.

    Grammar (loosest first)::

        expr   := term (('+' | '-') term)*
        term   := factor (('*' | '/') factor | '/' 2)*
        factor := atom ('^' 2)*
        atom   := NUMBER | '-' NUMBER | '(' expr ')' | '|' expr '|' | NAME | NAME '(' expr (',' expr)* ')'

    ``|a + b|`` and ``|a - b|`` are abs_add and abs_sub, ``|(a + b)|`` is abs of a sum;
    ``Dx(Ib)`` is the terminal Dx_Ib where the kind has that terminal.
    """

    def __init__(self, source: str, kind_name: str):
        self.tokens = _tokenize(source)
        self.pos = 0
        self.terminals = set(primitives.KINDS_BY_NAME[kind_name].terminal_names(taught=True))

    def parse(self):
        node, _ = self.expr(0)
        self.expect("end")
        return node

    def peek(self, value: str) -> bool:
        kind, token, _ = self.tokens[self.pos]
        return kind == "punct" and token == value

    def take(self):
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def expect(self, value) -> None:
        kind, token, column = self.take()
        if (kind if value == "end" else token) != value:
            wanted = "the end of the tree" if value == "end" else repr(value)
            raise ValueError(f"column {column}: expected {wanted}, got {self.describe(kind, token)}")

    @staticmethod
    def describe(kind, token) -> str:
        return "the end of the tree" if kind == "end" else (f"{token:g}" if kind == "number" else ascii(token))

    def expr(self, depth: int):
        """An expression and the additive operator at its top, if not parenthesised."""
        if depth > MAX_NESTING:
            raise ValueError(f"nested deeper than {MAX_NESTING} levels")
        left, top = self.term(depth), None
        while self.peek("+") or self.peek("-"):
            top = self.take()[1]
            left = [_INFIX[top], left, self.term(depth)]
        return left, top

    def term(self, depth: int):
        left = self.factor(depth)
        while self.peek("*") or self.peek("/"):
            operator = self.take()[1]
            kind, token, _ = self.tokens[self.pos]
            if operator == "/" and kind == "number" and token == 2.0:
                self.take()
                left = [_POSTFIX["/2"], left]
            else:
                left = [_INFIX[operator], left, self.factor(depth)]
        return left

    def factor(self, depth: int):
        base = self.atom(depth)
        while self.peek("^"):
            self.take()
            kind, token, column = self.take()
            if kind != "number" or token != 2.0:
                raise ValueError(f"column {column}: only the power 2 (square) is known")
            base = [_POSTFIX["^2"], base]
        return base

    def atom(self, depth: int):
        kind, token, column = self.take()
        if kind == "number":
            return token
        if kind == "punct" and token == "-" and self.tokens[self.pos][0] == "number":
            return -self.take()[1]
        if kind == "punct" and token == "(":
            node, _ = self.expr(depth + 1)
            self.expect(")")
            return node
        if kind == "punct" and token == "|":
            node, top = self.expr(depth + 1)
            self.expect("|")
            return [_BARS[top]] + node[1:] if top else [_BARS[None], node]
        if kind == "name" and self.peek("("):
            self.take()
            args = [self.expr(depth + 1)[0]]
            while self.peek(","):
                self.take()
                args.append(self.expr(depth + 1)[0])
            self.expect(")")
            return self.call(token, args, column)
        if kind == "name":
            return token
        raise ValueError(f"column {column}: expected an image or a number, got {self.describe(kind, token)}")

    def call(self, name: str, args: list, column: int):
        """A function call, or a derivative terminal written like one (``Dx(Ib)``)."""
        if len(args) == 1 and isinstance(args[0], str):
            terminal = _TERMINAL_BY_TEXT.get(f"{name}({args[0]})")
            if terminal in self.terminals:
                return terminal
        prim = _CALLS.get((name, len(args)))
        if prim is not None:
            return [prim, *args]
        arities = sorted(a for n, a in _CALLS if n == name)
        if arities:
            raise ValueError(
                f"column {column}: {name} takes {' or '.join(map(str, arities))} argument(s), got {len(args)}"
            )
        raise ValueError(f"column {column}: unknown function {_show(name)}")


def tree_from_text(source: str, kind_name: str) -> gp.PrimitiveTree:
    """Parse one tree of the text form (``ValueError`` says where the problem is)."""
    return tree_from_nested(_TextTree(source, kind_name).parse(), kind_name)


def program_from_text(text: str) -> LoadedProgram:
    """Parse the text form of a program; ``ValueError`` names the line and the problem."""
    trees, params, meta = {}, None, {}
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        label, sep, body = (part.strip() for part in stripped.partition("="))
        if not sep or label not in (*KIND_NAMES, ADS_LABEL, RESOLUTION_LABEL):
            raise ValueError(
                f"line {number}: expected 'KIND = tree' with KIND one of "
                f"{', '.join(KIND_NAMES)}, or '{ADS_LABEL} = {{...}}', "
                f"or '{RESOLUTION_LABEL} = [width, height]'"
            )
        if (
            label in trees
            or (label == ADS_LABEL and params is not None)
            or (label == RESOLUTION_LABEL and "resolution" in meta)
        ):
            raise ValueError(f"line {number}: a second {label} line")
        try:
            if label == ADS_LABEL:
                params = _params_from_dict(json.loads(body))
            elif label == RESOLUTION_LABEL:
                meta["resolution"] = _resolution_from_json(body)
            else:
                body = body[: -len(UNUSED_MARK)] if body.endswith(UNUSED_MARK) else body
                trees[label] = tree_from_text(body, label)
        except RecursionError:
            raise ValueError(f"line {number} ({label}): nested too deeply") from None
        except ValueError as exc:
            raise ValueError(f"line {number} ({label}): {_one_line(exc)}") from None
    missing = [kind for kind in KIND_NAMES if kind not in trees]
    if missing:
        raise ValueError(f"no line for {', '.join(missing)}")
    return LoadedProgram(Program([trees[kind] for kind in KIND_NAMES]), params or StreamParams(), meta)


def is_resolution(value) -> bool:
    """True for an evaluation resolution as files hold it: [width, height], integers in [8, 100000]."""
    return (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) and 8 <= v <= 100_000 for v in value)
    )


def _resolution_from_json(body: str) -> list[int]:
    value = json.loads(body)
    if not is_resolution(value):
        raise ValueError("expected [width, height], two integers >= 8")
    return value


def _one_line(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else exc.__class__.__name__


# --- files ----------------------------------------------------------------------


def load_program_file(path: Path) -> LoadedProgram:
    """Read a program file (text form if it ends in .txt, else JSON).

    Any problem is a :class:`ProgramError` naming the file.
    """
    path = Path(path)
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ProgramError(f"{path}: larger than {MAX_FILE_BYTES // (1024 * 1024)} MB, not a program file")
        text = path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise ProgramError(f"{path}: no such program file") from None
    except UnicodeDecodeError as exc:
        raise ProgramError(f"{path}: not UTF-8 text (bad byte at offset {exc.start})") from None
    except OSError as exc:
        raise ProgramError(f"{path}: cannot read program file ({exc.__class__.__name__})") from None
    if path.suffix.lower() == TEXT_SUFFIX:
        try:
            return program_from_text(text)
        except ValueError as exc:
            raise ProgramError(f"{path}: {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ProgramError(
            f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg}); "
            f"text-form programs must end in {TEXT_SUFFIX}"
        ) from None
    except ValueError as exc:
        raise ProgramError(f"{path}: not valid JSON ({_one_line(exc)})") from None
    except RecursionError:
        raise ProgramError(f"{path}: JSON nested too deeply") from None
    try:
        return program_from_dict(data)
    except ValueError as exc:
        raise ProgramError(f"{path}: {exc}") from None


def json_default(value):
    """JSON form of the NumPy scalars, arrays and paths that run metadata may hold."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def write_text_atomic(path: Path, text: str) -> Path:
    """Write a text file atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def save_program_file(
    path: Path, program: Program, *, params: StreamParams | None = None, meta: dict | None = None
) -> Path:
    """Write a program file (JSON, one line per tree for hand editing) atomically."""
    data = program_to_dict(program, params=params, meta=meta)
    trees = ",\n".join(f"  {json.dumps(kind)}: {json.dumps(tree)}" for kind, tree in data["trees"].items())
    fields = [
        f" {json.dumps(key)}: {json.dumps(value, default=json_default)}"
        if key != "trees"
        else f' "trees": {{\n{trees}\n }}'
        for key, value in data.items()
    ]
    return write_text_atomic(path, "{\n" + ",\n".join(fields) + "\n}\n")
