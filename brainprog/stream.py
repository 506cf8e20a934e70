"""Running a program inside the artificial dorsal stream: terminals, visual maps, CMs, SM, proto-object."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

import primitives
from brainprog import ads
from brainprog.program import CM_OF_KIND, Program, evaluate_tree, used_maps


@dataclass(frozen=True)
class StreamParams:
    """The fixed skeleton's parameters (recorded with every result)."""

    levels: int = ads.PYRAMID_LEVELS
    centres: tuple[int, ...] = ads.CENTRES
    deltas: tuple[int, ...] = ads.DELTAS
    cm_level: int = ads.CM_LEVEL
    proto_threshold: float = ads.PROTO_THRESHOLD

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

    def as_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def conspicuity(self, visual_map):
        return ads.conspicuity(visual_map, self.centres, self.deltas, self.cm_level, self.levels)


@dataclass
class Detection:
    """What the ADS makes of one image."""

    saliency: np.ndarray
    proto_object: np.ndarray
    peak: tuple[int, int]
    peak_value: float
    degenerate: bool
    conspicuity: dict = field(default_factory=dict)


class ImageTerminals:
    """The colour terminals of one image and their derivatives, computed on first use and kept."""

    def __init__(self, rgb: np.ndarray):
        self.shape = rgb.shape[:2]
        self._values = ads.colour_channels(rgb)
        self._values.update(ads.opponents(self._values))
        self._values["VM_I"] = ads.intensity(self._values)
        self.hits = 0
        self.misses = 0

    def __getitem__(self, name: str) -> np.ndarray:
        value = self._values.get(name)
        if value is not None:
            self.hits += 1
            return value
        self.misses += 1
        terminal = primitives.TERMINALS[name]
        value = ads.derived(self._values[terminal.base], terminal.derivative)
        self._values[name] = value
        return value

    def nbytes(self) -> int:
        return sum(v.nbytes for v in self._values.values())


def conspicuity_maps(program: Program, terminals: ImageTerminals, params: StreamParams,
                     needed: set[str] | None = None) -> dict:
    """CM_I and the CMs of the visual-map trees (only those in ``needed``, default all)."""
    needed = {"CM_I", *CM_OF_KIND.values()} if needed is None else needed
    maps = {}
    if "CM_I" in needed:
        maps["CM_I"] = params.conspicuity(terminals["VM_I"])
    for kind, cm in CM_OF_KIND.items():
        if cm in needed:
            maps[cm] = params.conspicuity(evaluate_tree(program.tree(kind), terminals))
    return maps


def saliency(program: Program, terminals: ImageTerminals, params: StreamParams,
             all_maps: bool = False) -> tuple[np.ndarray, dict]:
    """The saliency map SM = EFI(CMs) and the CMs computed on the way.

    Only the CMs the EFI reads are computed unless ``all_maps``.
    """
    efi = program.tree("EFI")
    maps = conspicuity_maps(program, terminals, params, None if all_maps else used_maps(efi))
    return evaluate_tree(efi, ads.integration_terminals(maps)), maps


def detect(program: Program, rgb: np.ndarray, params: StreamParams = StreamParams(),
           terminals: ImageTerminals | None = None, all_maps: bool = False) -> Detection:
    """Run ``program`` on an HxWx3 uint8 RGB image."""
    terminals = ImageTerminals(rgb) if terminals is None else terminals
    sm, maps = saliency(program, terminals, params, all_maps)
    return detection_from_saliency(sm, terminals.shape, params, maps)


def detection_from_saliency(sm: np.ndarray, shape, params: StreamParams, maps: dict) -> Detection:
    """Proto-object and peak of a saliency map, for an image of ``shape`` (height, width)."""
    mask, peak = ads.proto_object(sm, shape, params.proto_threshold)
    degenerate = ads.is_degenerate(sm)
    peak_value = 0.0 if degenerate else float(np.abs(sm).max())
    return Detection(sm, mask, peak, peak_value, degenerate, maps)
