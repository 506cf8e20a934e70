"""The primitive registry: every function and terminal of every tree kind, declared once."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from brainprog.primitives import kernels

__all__ = [
    "IMAGE",
    "CONSTANT",
    "Primitive",
    "Terminal",
    "PRIMITIVES",
    "TERMINALS",
    "declare",
    "DERIVATIVES",
    "declare_terminal",
    "TreeKind",
    "REACH",
    "TALL_PIXELS",
    "each_image",
]

IMAGE = "image"
"""Argument/return type of image-valued nodes."""
CONSTANT = "constant"
"""Argument type of ephemeral random constants (floats in [0, 1])."""


@dataclass(frozen=True)
class Primitive:
    """An image-valued function node.

    ``function(*args, *params)`` computes it, where ``args`` follow ``arg_types``;
    ``text`` is the readable template (``{0}``, ``{1}`` are the arguments). ``bounded``: on
    finite float32 inputs inside ``[-BOUND, BOUND]`` its output is finite float32 inside them
    too (a maximum, a rounding, a square root, ...), so :func:`~kernels.finite` would leave it as it is.
    ``elementwise``: each output pixel depends on the same pixel of the inputs alone, so the function
    runs unchanged on stacks of images (:meth:`apply_stack`).
    """

    name: str
    function: Callable
    arg_types: tuple[str, ...]
    text: str
    summary: str
    params: tuple = ()
    bounded: bool = False
    elementwise: bool = False

    @property
    def arity(self) -> int:
        return len(self.arg_types)

    def __call__(self, *args):
        """Apply the primitive and clip the result to finite float32 (inputs are never modified)."""
        with np.errstate(all="ignore"):
            return kernels.finite(self.apply(*args))

    def apply(self, *args):
        """The primitive on inputs that are finite float32 inside ``[-BOUND, BOUND]`` (a tree's terminals
        and nodes), clipped as :meth:`__call__` clips; for a caller that silenced NumPy's warnings itself."""
        out = self.function(*args, *self.params)
        if out is args[0] or (len(args) > 1 and out is args[1]):
            out = out.copy()
        return out if self.bounded else kernels.finite(out)

    def apply_stack(self, *args):
        """:meth:`apply` on stacks of images (N x H x W, constants as they are): image ``i`` of the result
        equals :meth:`apply` on image ``i`` of each input, bit for bit."""
        if self.elementwise:
            return self.apply(*args)
        (images,) = args  # every primitive that is not elementwise takes one image
        out = each_image(lambda image: self.function(image, *self.params), images, REACH.get(self.function.__name__))
        return out if self.bounded else kernels.finite(out)

    def call_source(self, arg_sources: list[str]) -> str:
        """Python source of a call to this primitive on the given argument expressions."""
        pieces = list(arg_sources) + [repr(p) for p in self.params]
        return f"{self.function.__name__}({', '.join(pieces)})"


@dataclass(frozen=True)
class Terminal:
    """An image-valued leaf: a base map (colour channel or conspicuity map) with an optional derivative."""

    name: str
    base: str
    derivative: str | None
    """Name of the kernel applied to the base map (see :data:`DERIVATIVES`), None for the base itself."""
    text: str
    summary: str

    def derive(self, base_map):
        """This terminal's value from its base map: ``finite(kernel(base_map))``."""
        return kernels.finite(getattr(kernels, self.derivative)(base_map))

    def derive_stack(self, base_maps):
        """:meth:`derive` of each map of a stack (N x H x W), bit for bit."""
        return kernels.finite(each_image(getattr(kernels, self.derivative), base_maps, REACH[self.derivative]))


REACH = {
    **dict.fromkeys(("dx", "dy", "dxx", "dyy", "dxy", "boundary"), 1),  # 3x3 kernels
    "gauss1": 4,  # OpenCV's Gaussian of a float image spans 8 sigma + 1 pixels
    "gauss2": 8,
    "dilate": 2,  # the largest element, the disk of 5
    "erode": 2,
    "hit_or_miss": 3,  # the disk's ring, in 7 x 7
    **dict.fromkeys(("opening", "closing", "top_hat", "bottom_hat"), 4),  # an erosion and a dilation by the disk
}
"""Per kernel that reads a neighbourhood, the most rows above and below a pixel that its value there reads, past
the image's edges mirrored as ``BORDER_REFLECT`` mirrors them (see :func:`each_image`)."""
TALL_PIXELS = 2048
"""Images of fewer pixels go through a kernel of :data:`REACH` as one tall image; larger ones one at a time."""
_MIRRORED_ROWS = {}


def each_image(kernel: Callable, images: np.ndarray, reach: int | None = None) -> np.ndarray:
    """``kernel`` (one image to one image of its shape) of each image of a stack (N x H x W), as a stack.

    With ``reach`` (the kernel's :data:`REACH`) a stack of small images goes through the kernel as one tall
    image, each image framed above and below by ``reach`` rows mirrored as its own border would mirror them,
    so every pixel reads what it reads alone, and the same numbers come out (the tests check it, kernel by
    kernel, against one call per image). Images of one row or one column, which OpenCV blurs in one
    direction only, go one at a time.
    """
    count, height, width = images.shape
    if reach is None or count < 2 or height * width >= TALL_PIXELS or min(height, width) < 2:
        out = np.empty_like(images)
        for image, result in zip(images, out):
            result[...] = kernel(image)
        return out
    rows = _mirrored_rows(height, reach)
    tall = kernel(images[:, rows].reshape(-1, width))
    return np.ascontiguousarray(tall.reshape(count, len(rows), width)[:, reach : reach + height])


def _mirrored_rows(height: int, reach: int) -> np.ndarray:
    """Row indices of an image of ``height`` rows framed by ``reach`` rows above and below, mirrored as
    ``BORDER_REFLECT`` mirrors them (kept per height and reach)."""
    rows = _MIRRORED_ROWS.get((height, reach))
    if rows is None:
        rows = np.arange(-reach, height + reach)
        while ((rows < 0) | (rows >= height)).any():
            rows = np.where(rows < 0, -rows - 1, np.where(rows >= height, 2 * height - rows - 1, rows))
        _MIRRORED_ROWS[(height, reach)] = rows
    return rows


PRIMITIVES: dict[str, Primitive] = {}
TERMINALS: dict[str, Terminal] = {}


def declare(name, function, arg_types, text, summary, params=(), *, bounded=False, elementwise=False) -> Primitive:
    """Register one primitive; a name may be declared only once (``bounded``, ``elementwise``: see
    :class:`Primitive`)."""
    if name in PRIMITIVES or name in TERMINALS:
        raise ValueError(f"primitive {name!r} is declared twice")
    if not 1 <= len(arg_types) <= 2:
        raise ValueError(f"primitive {name!r}: a primitive takes one or two arguments (Primitive.apply checks two)")
    if not elementwise and tuple(arg_types) != (IMAGE,):
        raise ValueError(f"primitive {name!r}: one that is not elementwise takes one image (Primitive.apply_stack)")
    primitive = Primitive(name, function, tuple(arg_types), text, summary, tuple(params), bounded, elementwise)
    PRIMITIVES[name] = primitive
    return primitive


DERIVATIVES = {
    "Dx": ("dx", "horizontal derivative"),
    "Dy": ("dy", "vertical derivative"),
    "Dxx": ("dxx", "second horizontal derivative"),
    "Dyy": ("dyy", "second vertical derivative"),
    "Dxy": ("dxy", "mixed second derivative"),
    "G1": ("gauss1", "Gaussian smoothing, sigma 1"),
    "G2": ("gauss2", "Gaussian smoothing, sigma 2"),
}
"""Derivative terminals: prefix -> (kernel name, summary)."""


def declare_terminal(base: str, summary: str, derivative: str | None = None) -> Terminal:
    """Register a terminal: ``base`` itself, or ``derivative`` (a key of DERIVATIVES) of it."""
    if derivative is None:
        terminal = Terminal(base, base, None, base, summary)
    else:
        kernel_name, what = DERIVATIVES[derivative]
        terminal = Terminal(f"{derivative}_{base}", base, kernel_name, f"{derivative}({base})", f"{what} of {base}")
    if terminal.name in TERMINALS or terminal.name in PRIMITIVES:
        raise ValueError(f"terminal {terminal.name!r} is declared twice")
    TERMINALS[terminal.name] = terminal
    return terminal


@dataclass(frozen=True)
class TreeKind:
    """A tree kind (EVO_O, EVO_C, EVO_S or EFI): its function and terminal names.

    ``optional_terminals`` are offered to evolution only when asked for (EVO_C's ``Iap``,
    given a taught appearance model; EFI's centre prior ``CP``); a program file may always name them.
    """

    name: str
    summary: str
    functions: tuple[str, ...]
    terminals: tuple[str, ...]
    optional_terminals: tuple[str, ...] = ()

    def primitives(self) -> list[Primitive]:
        return [PRIMITIVES[n] for n in self.functions]

    def offered_terminals(self, offered=()) -> tuple[str, ...]:
        """This kind's optional terminals among ``offered`` (any names), in declaration order."""
        return tuple(n for n in self.optional_terminals if n in offered)

    def file_terminal_names(self) -> tuple[str, ...]:
        """Every terminal a program file may name in a tree of this kind."""
        return self.terminals + self.optional_terminals
