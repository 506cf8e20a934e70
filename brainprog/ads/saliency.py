"""The fixed stream's types: its parameters (and reading them from JSON), an image's terminals, a detection.

Running a program in the stream is :mod:`brainprog.programs.run`.
"""

from __future__ import annotations

from dataclasses import asdict, astuple, dataclass, field
from functools import cache, cached_property

import numpy as np

from brainprog import primitives
from brainprog.ads import skeleton
from brainprog.errors import ProgramError
from brainprog.primitives.catalogue import APPEARANCE, COLOUR_CHANNELS, OPPONENTS
from brainprog.records import show_value
from brainprog.safety import MAX_LEVELS, MAX_RESOLUTION_SIDE, MIN_IMAGE_SIDE

__all__ = [
    "DERIVED",
    "StreamParams",
    "params_from_dict",
    "is_resolution",
    "Detection",
    "ImageTerminals",
    "stacked_terminal",
    "cached_centre_prior",
    "detection_from_saliency",
]


@dataclass(frozen=True)
class StreamParams:
    """The fixed skeleton's parameters (recorded with every result)."""

    levels: int = skeleton.PYRAMID_LEVELS
    centres: tuple[int, ...] = skeleton.CENTRES
    deltas: tuple[int, ...] = skeleton.DELTAS
    cm_level: int = skeleton.CM_LEVEL
    proto_threshold: float = skeleton.PROTO_THRESHOLD

    def __post_init__(self):
        if self.levels < 2:
            raise ValueError(f"levels must be >= 2, got {self.levels}")
        if not all(0 <= c < self.levels for c in self.centres) or not self.centres:
            raise ValueError(f"centres must lie in [0, {self.levels - 1}], got {self.centres}")
        if not self.deltas or min(self.deltas) < 1:
            raise ValueError(f"deltas must be >= 1, got {self.deltas}")
        if not 0 <= self.cm_level < self.levels:
            raise ValueError(f"cm_level must lie in [0, {self.levels - 1}], got {self.cm_level}")
        if not 0.0 < self.proto_threshold <= 1.0:
            raise ValueError(f"proto_threshold must lie in (0, 1], got {self.proto_threshold}")

    def __hash__(self) -> int:
        return self._hash

    @cached_property
    def _hash(self) -> int:
        """The hash of the fields (what the dataclass would hash), made once: the parameters are part of the key
        of every map the caches hold, looked up thousands of times a generation."""
        return hash(astuple(self))

    def as_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def conspicuity(self, visual_map):
        return skeleton.conspicuity(visual_map, self.centres, self.deltas, self.cm_level, self.levels)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def params_from_dict(data) -> StreamParams:
    """Skeleton parameters from JSON, each value type-checked before StreamParams validates it."""
    if not isinstance(data, dict):
        raise ValueError('"ads" must be an object')
    unknown = set(data) - set(StreamParams.__dataclass_fields__)
    if unknown:
        raise ValueError(f'"ads": unknown key(s) {show_value(sorted(unknown))}')
    values = {}
    for key, value in data.items():
        if key in ("centres", "deltas"):
            if not isinstance(value, list) or not 0 < len(value) <= MAX_LEVELS or not all(_is_int(v) for v in value):
                raise ValueError(f'"ads": {key} must be a list of 1 to {MAX_LEVELS} integers')
            values[key] = tuple(value)
        elif key in ("levels", "cm_level"):
            if not _is_int(value):
                raise ValueError(f'"ads": {key} must be an integer, got {show_value(value)}')
            values[key] = value
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'"ads": {key} must be a number, got {show_value(value)}')
            values[key] = float(value)
    if values.get("levels", 0) > MAX_LEVELS:
        raise ValueError(f'"ads": levels must be <= {MAX_LEVELS}, got {show_value(values["levels"])}')
    try:
        return StreamParams(**values)
    except ValueError as exc:
        raise ValueError(f'"ads": {exc}') from None


def is_resolution(value) -> bool:
    """True for an evaluation resolution as files hold it: [width, height], integers in [8, MAX_RESOLUTION_SIDE]."""
    return (
        isinstance(value, list)
        and len(value) == 2
        and all(
            isinstance(v, int) and not isinstance(v, bool) and MIN_IMAGE_SIDE <= v <= MAX_RESOLUTION_SIDE for v in value
        )
    )


@dataclass
class Detection:
    """What the ADS makes of one image."""

    saliency: np.ndarray
    proto_object: np.ndarray
    peak: tuple[int, int]
    peak_value: float
    degenerate: bool
    conspicuity: dict = field(default_factory=dict)


DERIVED = frozenset(name for name, terminal in primitives.TERMINALS.items() if terminal.derivative is not None)
"""The derivative terminals: a kernel (Sobel, Gaussian) applied to a base map."""


class ImageTerminals:
    """The colour terminals of one image and their derivatives, each computed on first use and kept.

    Every colour channel, the opponencies, VM_I and every derivative are computed only
    when a tree reads them (with what they need on the way). ``hits``/``misses`` count the lookups
    served from what was kept and those that had to compute. ``appearance`` is the taught
    model's back-projection of the image (float32, H x W), the terminal ``Iap``; a program
    reading ``Iap`` without it fails with :class:`~brainprog.errors.ProgramError`.
    """

    def __init__(self, rgb: np.ndarray, *, appearance: np.ndarray | None = None):
        self.shape = rgb.shape[:2]
        self._rgb = rgb
        self._values: dict = {}
        self._in_stack: dict = {}  # name -> (stack, position): the value is that row of a stack of several images
        if appearance is not None:
            if appearance.shape != self.shape:
                raise ValueError(f"appearance map of shape {appearance.shape} for an image of shape {self.shape}")
            self._values.update(dict.fromkeys(APPEARANCE, np.asarray(appearance, np.float32)))
        self.hits = 0
        self.misses = 0

    def __getitem__(self, name: str) -> np.ndarray:
        value = self._values.get(name)
        if value is not None:
            self.hits += 1
            return value
        self.misses += 1
        return self._compute(name)

    def _compute(self, name: str) -> np.ndarray:
        value = self._values.get(name)
        if value is not None:
            return value
        if name in COLOUR_CHANNELS:
            skeleton.colour_channel(self._rgb, name, self._values)
        elif name in OPPONENTS:
            self._compute_rgb()
            self._values.update(skeleton.opponents(self._values))
        elif name in APPEARANCE:
            raise ProgramError(f"the program reads {name}, which needs a taught appearance model (brainprog teach)")
        elif name == "VM_I":
            self._compute_rgb()
            self._values[name] = skeleton.intensity(self._values)
        else:
            terminal = primitives.TERMINALS[name]
            self._values[name] = terminal.derive(self._compute(terminal.base))
        return self._values[name]

    def _compute_rgb(self) -> None:
        for channel in ("Ir", "Ig", "Ib"):
            skeleton.colour_channel(self._rgb, channel, self._values)

    def nbytes(self) -> int:
        return sum(v.nbytes for v in self._values.values())

    def forget_derivatives(self) -> None:
        """Drop the derivatives kept so far; the next read computes them again, the same numbers.

        A derivative costs one kernel call on a 160x120 map, and in a horse_5fold run the derivatives
        are three quarters of the terminals' bytes: the run-long cache keeps the base terminals alone.
        """
        for name in [name for name in self._values if name in DERIVED]:
            del self._values[name]
            self._in_stack.pop(name, None)


def stacked_terminal(images: list[ImageTerminals], name: str) -> np.ndarray:
    """Terminal ``name`` of several images as one stack (N x H x W), each image's value a row of it.

    Each image then holds its row of the stack instead of its own copy, so the next call with the same
    images (in the same order) returns the same array without copying anything.
    """
    stack = images[0]._in_stack.get(name, (None,))[0]
    if (
        stack is not None
        and len(stack) == len(images)
        and all(_row_of(stack, image, name) == row for row, image in enumerate(images))
    ):
        for image in images:
            image.hits += 1
        return stack
    stack = np.stack([image[name] for image in images])
    for row, image in enumerate(images):
        image._values[name] = stack[row]
        image._in_stack[name] = (stack, row)
    return stack


def _row_of(stack: np.ndarray, image: ImageTerminals, name: str) -> int | None:
    """The row of ``stack`` that holds ``image``'s terminal ``name`` (None if it is held elsewhere)."""
    held = image._in_stack.get(name)
    return held[1] if held is not None and held[0] is stack else None


cached_centre_prior = cache(skeleton.centre_prior)
"""The centre prior of each map shape, made once per process."""


def detection_from_saliency(sm: np.ndarray, shape, params: StreamParams, maps: dict) -> Detection:
    """Proto-object and peak of a saliency map, for an image of ``shape`` (height, width)."""
    mask, peak = skeleton.proto_object(sm, shape, params.proto_threshold)
    degenerate = skeleton.is_degenerate(sm)
    peak_value = 0.0 if degenerate else float(np.abs(sm).max())
    return Detection(sm, mask, peak, peak_value, degenerate, maps)
