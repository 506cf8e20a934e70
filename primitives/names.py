"""The papers' names of the tree kinds, functions and terminals (papers/001 Tables 1-4 and Table 7).

Program files and tables of counts use the registry's names (``Dx_CM_I``, ``exp_k``); a figure or a
page a reader sees uses :func:`paper_name` in one of two forms, :func:`as_mathtext` for matplotlib and
:func:`as_html` for a page. A name is written once here, subscripts as ``_{...}`` and superscripts as
``^{...}``; nothing else is markup.
"""

from __future__ import annotations

import html
import re

from brainprog.primitives.catalogue import (
    APPEARANCE,
    COLOUR_CHANNELS,
    CONSPICUITY_MAPS,
    OPPONENTS,
    PRIORS,
)
from brainprog.primitives.registry import TERMINALS

__all__ = [
    "TREE_NAMES",
    "SHAPES",
    "FUNCTION_NAMES",
    "BASE_NAMES",
    "DERIVATIVE_NAMES",
    "paper_name",
    "as_mathtext",
    "as_html",
]

TREE_NAMES = {"EVO_O": "EVO_{O}", "EVO_C": "EVO_{C}", "EVO_S": "EVO_{S}", "EFI": "EFI"}
"""The four tree kinds, as papers/001 writes them."""
SHAPES = ("diamond", "square", "disk")
FUNCTION_NAMES = {
    "add": "+",
    "abs_add": "|+|",
    "sub": "−",
    "abs_sub": "|−|",
    "abs": "|x|",
    "mul": "×",
    "div": "÷",
    "square": "x^{2}",
    "sqrt": "√x",
    "log2": "log_{2} x",
    "half": "x/2",
    "exp": "exp x",
    "exp_k": "exp(x, k)",
    "complement": "complement x",
    "thresh": "thresh x",
    "supr": "supr(x, y)",
    "round": "round",
    "floor": "floor",
    "ceil": "ceil",
    "Dx": "D_{x}",
    "Dy": "D_{y}",
    "G1": "G_{σ=1}",
    "G2": "G_{σ=2}",
    **{f"dilate_{shape}": f"dilation_{{{shape}}}" for shape in SHAPES},
    **{f"erode_{shape}": f"erosion_{{{shape}}}" for shape in SHAPES},
    **{f"hitmiss_{shape}": f"hit-miss_{{{shape}}}" for shape in SHAPES},
    "skeleton": "skeleton",
    "boundary": "boundary",
    "perim": "perim",
    "top_hat": "top-hat",
    "bottom_hat": "bottom-hat",
    "open": "open",
    "close": "close",
}
"""Every function, by its registry name; ``x`` stands for the argument where the paper writes one."""
BASE_NAMES = {
    **{channel: f"I_{{{channel[1:]}}}" for channel in COLOUR_CHANNELS},
    **{name: name for name in OPPONENTS},
    **{name: f"I_{{{name[1:]}}}" for name in APPEARANCE},
    **{name: f"CM_{{{name[3:]}}}" for name in CONSPICUITY_MAPS},
    **{name: name for name in PRIORS},
}
"""Every base terminal: the colour channels I_r ... I_v, the opponencies, I_ap, CM_I ... CM_S and CP."""
DERIVATIVE_NAMES = {
    "Dx": "D_{x}",
    "Dy": "D_{y}",
    "Dxx": "D_{xx}",
    "Dyy": "D_{yy}",
    "Dxy": "D_{xy}",
    "G1": "G_{σ=1}",
    "G2": "G_{σ=2}",
}
"""The derivative of a derivative terminal (``Dx_CM_I`` is D_x(CM_I))."""

_MARKUP = re.compile(r"([_^])\{([^}]*)\}")


def paper_name(name: str) -> str:
    """The papers' name of a tree kind, function or terminal given by its registry name.

    Raises
    ------
    KeyError
        ``name`` is none of them.
    """
    if name in TREE_NAMES:
        return TREE_NAMES[name]
    if name in FUNCTION_NAMES:
        return FUNCTION_NAMES[name]
    terminal = TERMINALS[name]
    base = BASE_NAMES[terminal.base]
    if terminal.derivative is None:
        return base
    return f"{DERIVATIVE_NAMES[name.removesuffix('_' + terminal.base)]}({base})"


def as_mathtext(name: str) -> str:
    """A :func:`paper_name` as matplotlib text: mathtext in the regular font where it has a subscript
    or a superscript, else the name as it is."""
    if not _MARKUP.search(name):
        return name
    text = name.replace("-", "\u2011").replace(" ", r"\ ")  # a hyphen, not a minus; a space, kept
    return rf"$\mathregular{{{text}}}$"


def as_html(name: str) -> str:
    """A :func:`paper_name` as HTML: ``<sub>`` and ``<sup>``, everything else escaped."""
    tags = {"_": "sub", "^": "sup"}
    return _MARKUP.sub(lambda m: f"<{tags[m[1]]}>{m[2]}</{tags[m[1]]}>", html.escape(name, quote=False))
