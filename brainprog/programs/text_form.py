"""The readable text form of a program: the four lines of papers/001 Table 7, written and parsed.

Written as ``EVO_O = supr(Dx(Dx(Ib)), Dy(Iy))`` and so on, after a commented header; an
``ADS = {...}`` line holds the skeleton parameters as JSON and an optional
``RESOLUTION = [w, h]`` line the evaluation resolution. Read back by a small
recursive-descent parser built from the primitives' text templates; ``#`` lines are comments.
Nothing is ever executed.
"""

from __future__ import annotations

import json
import re

from deap import gp

from brainprog import __version__, primitives
from brainprog.ads.saliency import StreamParams, is_resolution, params_from_dict
from brainprog.primitives import PRIMITIVES, TERMINALS
from brainprog.primitives.catalogue import CONSPICUITY_MAPS, PRIORS
from brainprog.programs.json_form import MAX_NESTING, LoadedProgram, json_default, one_line, tree_from_nested
from brainprog.programs.trees import CM_OF_KIND, KIND_NAMES, Program, reads_prior, used_maps
from brainprog.records import show_value

__all__ = [
    "ADS_LABEL",
    "RESOLUTION_LABEL",
    "UNUSED_MARK",
    "META_WIDTH",
    "tree_size",
    "cm_order",
    "summary_lines",
    "meta_lines",
    "params_line",
    "program_text",
    "tree_from_text",
    "program_from_text",
]

ADS_LABEL = "ADS"
"""Label of the text form's skeleton-parameter line."""
RESOLUTION_LABEL = "RESOLUTION"
"""Text-form line holding the evaluation resolution [width, height] the program was evolved at."""
UNUSED_MARK = "[unused]"
"""What :meth:`Program.text_lines` appends to a tree whose conspicuity map the EFI ignores."""
META_WIDTH = 160
"""Longest metadata value shown in the text and Python headers (the JSON form keeps it all)."""


def tree_size(tree) -> tuple[int, int]:
    """(nodes, depth) of a tree; a lone terminal has depth 0."""
    return len(tree), tree.height


def cm_order(maps) -> list[str]:
    return [cm for cm in CONSPICUITY_MAPS if cm in maps]


def summary_lines(program: Program) -> list[str]:
    """Per tree: node count, depth, and which conspicuity map it feeds or the EFI reads."""
    used = used_maps(program.tree("EFI"))
    lines = []
    for kind, tree in zip(KIND_NAMES, program.trees):
        nodes, depth = tree_size(tree)
        cm = CM_OF_KIND.get(kind)
        role = (
            f"reads {', '.join(cm_order(used) + (list(PRIORS) if reads_prior(tree) else []))}"
            if cm is None
            else f"gives {cm}"
            if cm in used
            else f"unused (the EFI does not read {cm})"
        )
        lines.append(f"{kind:<5} {nodes:>3} node{'s' if nodes != 1 else ' '}, depth {depth:>2}, {role}")
    return lines


def meta_lines(meta: dict | None) -> list[str]:
    lines = []
    for key, value in (meta or {}).items():
        text = json.dumps(value, default=json_default)
        lines.append(
            f"{json.dumps(str(key))[1:-1]}: {text if len(text) <= META_WIDTH else text[: META_WIDTH - 3] + '...'}"
        )
    return lines


def params_line(params: StreamParams) -> str:
    return (
        f"levels {params.levels}, centres {tuple(params.centres)}, deltas {tuple(params.deltas)}, "
        f"CM level {params.cm_level}, proto-object threshold {params.proto_threshold}"
    )


def program_text(
    program: Program, params: StreamParams | None = None, meta: dict | None = None, notes: list[str] = ()
) -> str:
    """The readable form: a commented header, the four Table 7 lines and the ``ADS`` line.

    :func:`brainprog.program_io.load_program_file` reads it back (files ending in .txt).
    """
    params = params or StreamParams()
    header = [
        f"brainprog {__version__} program, papers/001 Table 7 form. Edit a tree and load the file back",
        "(brainprog show / detect / score --program FILE.txt); '#' lines are comments.",
        *summary_lines(program),
        *(f"simplified: {n}" for n in notes),
        *(f"meta {line}" for line in meta_lines(meta)),
    ]
    resolution = (meta or {}).get("resolution")
    lines = [
        *(f"# {line}" for line in header),
        *program.text_lines(),
        f"{ADS_LABEL:<5} = {json.dumps(params.as_dict())}",
    ]
    if resolution is not None:
        lines.append(f"{RESOLUTION_LABEL} = {json.dumps(list(resolution))}")
    return "\n".join(lines) + "\n"


# --- parsing ------------------------------------------------------------------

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
        self.terminals = set(primitives.KINDS_BY_NAME[kind_name].file_terminal_names())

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
        raise ValueError(f"column {column}: unknown function {show_value(name)}")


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
                params = params_from_dict(json.loads(body))
            elif label == RESOLUTION_LABEL:
                meta["resolution"] = _resolution_from_json(body)
            else:
                body = body[: -len(UNUSED_MARK)] if body.endswith(UNUSED_MARK) else body
                trees[label] = tree_from_text(body, label)
        except RecursionError:
            raise ValueError(f"line {number} ({label}): nested too deeply") from None
        except ValueError as exc:
            raise ValueError(f"line {number} ({label}): {one_line(exc)}") from None
    missing = [kind for kind in KIND_NAMES if kind not in trees]
    if missing:
        raise ValueError(f"no line for {', '.join(missing)}")
    return LoadedProgram(Program([trees[kind] for kind in KIND_NAMES]), params or StreamParams(), meta)


def _resolution_from_json(body: str) -> list[int]:
    value = json.loads(body)
    if not is_resolution(value):
        raise ValueError("expected [width, height], two integers >= 8")
    return value
