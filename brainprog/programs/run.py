"""Running a program inside the artificial dorsal stream: visual maps, CMs, the EFI's terminals, SM, detection."""

from __future__ import annotations

import numpy as np

from brainprog import primitives
from brainprog.ads import skeleton
from brainprog.ads.saliency import (
    Detection,
    ImageTerminals,
    StreamParams,
    cached_centre_prior,
    detection_from_saliency,
)
from brainprog.primitives.catalogue import CONSPICUITY_MAPS, PRIORS
from brainprog.programs.trees import CM_OF_KIND, Program, evaluate_tree, tree_key, used_maps

__all__ = [
    "KIND_OF_CM",
    "effective_key",
    "visual_map_tree",
    "visual_map",
    "map_keys",
    "terminal_identity",
    "IntegrationTerminals",
    "integration_terminals",
    "saliency",
    "detect",
]

KIND_OF_CM = {cm: kind for kind, cm in CM_OF_KIND.items()}


def effective_key(program: Program) -> str:
    """What a program's fitness depends on: its EFI and the visual-map trees whose CMs the EFI reads.

    Programs differing only in unused trees share this key (and every score).
    """
    efi = program.tree("EFI")
    used = used_maps(efi)
    return " | ".join(
        [tree_key(efi)] + [tree_key(program.tree(kind)) if cm in used else "-" for kind, cm in CM_OF_KIND.items()]
    )


def visual_map_tree(program: Program, cm: str):
    """The tree of ``program`` that makes the visual map of ``cm``; None for CM_I (its map is ``VM_I``)."""
    return None if cm == "CM_I" else program.tree(KIND_OF_CM[cm])


def visual_map(tree, terminals, *, stacked: bool = False) -> np.ndarray:
    """The visual map of :func:`visual_map_tree` ``tree`` on ``terminals`` (``stacked``: see
    :func:`~brainprog.programs.trees.evaluate_tree`): ``VM_I`` when ``tree`` is None."""
    return terminals["VM_I"] if tree is None else evaluate_tree(tree, terminals, stacked=stacked)


def map_keys(program: Program, needed) -> dict:
    """The key of the visual map of each CM in ``needed``: ``VM_I``, or the key of the tree that makes it."""
    trees = {cm: visual_map_tree(program, cm) for cm in CONSPICUITY_MAPS if cm in needed}
    return {cm: "VM_I" if tree is None else tree_key(tree) for cm, tree in trees.items()}


def terminal_identity(name: str, keys: dict) -> tuple:
    """What an EFI terminal is computed from, given the CMs' :func:`map_keys`: the same identity on two images
    is the same computation (a visual map's key and a derivative, or the prior)."""
    if name in PRIORS:
        return (name,)
    terminal = primitives.TERMINALS[name]
    return (keys[terminal.base], terminal.derivative)


def _conspicuity_maps(program: Program, terminals: ImageTerminals, params: StreamParams, keys: dict, memo) -> dict:
    """The CMs of ``keys`` (see :func:`map_keys`); ``memo`` maps (key, None) to a CM."""
    maps = {}
    for cm, key in keys.items():
        value = memo.get((key, None))
        if value is None:
            value = params.conspicuity(visual_map(visual_map_tree(program, cm), terminals))
            memo[(key, None)] = value
        maps[cm] = value
    return maps


class IntegrationTerminals:
    """The EFI's terminals: CMs, their derivatives computed on first read (kept in ``memo``), the centre prior.

    ``shape`` is the (height, width) of the maps, the shape of the centre prior ``CP``.
    """

    def __init__(self, maps: dict, keys: dict, memo, shape):
        self.maps = maps
        self._keys = keys
        self._memo = memo
        self._shape = shape

    def __getitem__(self, name: str) -> np.ndarray:
        value = self.maps.get(name)
        if value is not None:
            return value
        if name in PRIORS:
            return cached_centre_prior(self._shape)
        terminal = primitives.TERMINALS[name]
        key = terminal_identity(name, self._keys)
        value = self._memo.get(key)
        if value is None:
            value = terminal.derive(self.maps[terminal.base])
            self._memo[key] = value
        return value


def integration_terminals(
    program: Program, terminals: ImageTerminals, params: StreamParams, *, keys=None, memo=None
) -> IntegrationTerminals:
    """The EFI's terminals of ``program`` on one image: the CMs of ``keys`` (default: the :func:`map_keys` of
    those the EFI reads) computed or taken from ``memo`` (see :func:`saliency`), their derivatives, the prior."""
    memo = {} if memo is None else memo
    keys = map_keys(program, used_maps(program.tree("EFI"))) if keys is None else keys
    maps = _conspicuity_maps(program, terminals, params, keys, memo)
    shape = skeleton.level_shape(terminals.shape, params.cm_level, params.levels)
    return IntegrationTerminals(maps, keys, memo, shape)


def saliency(
    program: Program, terminals: ImageTerminals, params: StreamParams, all_maps: bool = False, memo=None
) -> tuple[np.ndarray, dict]:
    """The saliency map SM = EFI(CMs) and the CMs computed on the way.

    Only the CMs the EFI reads are computed unless ``all_maps``. ``memo`` is an optional
    mapping that belongs to this image and these ``params``: keys (visual-map key, None)
    hold CMs and (visual-map key, derivative) their EFI derivatives, so every program run
    with the same memo shares them. Stored arrays must never be written to.
    """
    keys = map_keys(program, CONSPICUITY_MAPS) if all_maps else None
    environment = integration_terminals(program, terminals, params, keys=keys, memo=memo)
    return evaluate_tree(program.tree("EFI"), environment), environment.maps


def detect(
    program: Program,
    rgb: np.ndarray,
    params: StreamParams = StreamParams(),
    terminals: ImageTerminals | None = None,
    all_maps: bool = False,
    *,
    appearance: np.ndarray | None = None,
) -> Detection:
    """Run ``program`` on an HxWx3 uint8 RGB image (``appearance``: its ``Iap`` map, see
    :class:`~brainprog.ads.saliency.ImageTerminals`)."""
    terminals = ImageTerminals(rgb, appearance=appearance) if terminals is None else terminals
    sm, maps = saliency(program, terminals, params, all_maps)
    return detection_from_saliency(sm, terminals.shape, params, maps)
