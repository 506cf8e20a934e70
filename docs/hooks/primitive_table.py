"""The table of the primitive sets (papers/001 Tables 1-4), from the registry, named as the papers name them."""

from __future__ import annotations

from brainprog.primitives import TERMINALS, TREE_KINDS
from brainprog.primitives.names import DERIVATIVE_NAMES, as_html, paper_name

MARKER = "<!-- the primitive sets, generated from the registry -->"
"""Where a page gets the table (``concepts/dorsal-stream.md``)."""


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _name(name: str) -> str:
    return _cell(as_html(paper_name(name)))


def _terminals(names) -> str:
    """Base terminals, then the derivatives taken of each (``D_x(I_r)`` ... as "D_x, ... of each")."""
    bases = list(dict.fromkeys(TERMINALS[n].base for n in names))
    derivatives = list(dict.fromkeys(n.removesuffix("_" + TERMINALS[n].base) for n in names if TERMINALS[n].derivative))
    text = ", ".join(_name(base) for base in bases)
    if derivatives:
        each = ", ".join(_cell(as_html(DERIVATIVE_NAMES[d])) for d in derivatives)
        text += f"; and {each} of each"
    return text


def markdown() -> str:
    """The table: per tree kind its functions and terminals (the papers' names, the program files' in code)."""
    lines = ["| tree | functions | terminals | optional terminals |", "|---|---|---|---|"]
    for kind in TREE_KINDS:
        functions = ", ".join(f"{_name(n)} `{n}`" for n in kind.functions)
        optional = ", ".join(f"{_name(n)} `{n}`" for n in kind.optional_terminals) or "–"
        lines.append(f"| {_name(kind.name)} | {functions} | {_terminals(kind.terminals)} | {optional} |")
    return "\n".join(lines) + "\n"
