"""Saccadic selection with inhibition of return (papers/002), the one implementation of IOR in brainprog.

papers/002 models where the eyes go next and which image features a front end keeps:

* Eq. 1 — the fixation probability P_fix(x, t) = S(x, t)·W(x, t) / ∫_Ω S(y, t)·W(y, t) dy, with
  S the saliency map and W "a dynamic weighting term, reducing the re-selection of previously
  attended or contextually less relevant zones";
* Eq. 5 — a feature candidate f_i at (x_i, y_i) is kept with probability
  p_i = S(x_i, y_i, t)·w_i / Σ_j S(x_j, y_j, t)·w_j;
* Eq. 7 — with the inhibition-of-return mask, p_i ← p_i·[1 − IOR(x_i, y_i, t)]; "after each
  saccade ... the IoR mask is locally reinforced at selected locations and decays elsewhere".

Here W = W_context·(1 − IOR): an optional context weight (default 1 everywhere) times the IOR
term of Eq. 7, so Eq. 1 and Eq. 5/7 share one weighting. :class:`IORMap` holds IOR on the
saliency map's lattice (reinforced by a Gaussian at a fixation, multiplied by ``decay`` per
step); :func:`fixation_probability` is Eq. 1, :func:`next_fixation` picks its mode (or samples
it), :func:`scanpath` runs the fixation sequence over a sequence of maps, and
:func:`keypoint_priority` / :func:`select_keypoints` are Eq. 5 and 7 for keypoints.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

__all__ = [
    "IORParams",
    "IORMap",
    "lookup",
    "fixation_probability",
    "Fixation",
    "next_fixation",
    "scanpath",
    "keypoint_priority",
    "select_keypoints",
]


@dataclass(frozen=True)
class IORParams:
    """Inhibition of return.

    Attributes
    ----------
    sigma : float
        Standard deviation of the Gaussian raised at a fixation, as a share of the map's width.
    decay : float
        Factor applied to the whole map at every step (1: no decay, 0: no memory).
    """

    sigma: float = 0.05
    decay: float = 0.8

    def __post_init__(self):
        if not 0.0 < self.sigma <= 1.0:
            raise ValueError(f"IOR sigma must lie in (0, 1] (a share of the map's width), got {self.sigma}")
        if not 0.0 <= self.decay <= 1.0:
            raise ValueError(f"IOR decay must lie in [0, 1], got {self.decay}")


class IORMap:
    """IOR(x, t) in [0, 1] on a map of ``shape`` (H, W), for frames of ``frame_shape`` (H, W).

    Positions are given in frame pixels and mapped onto the lattice, so a map at a reduced
    resolution inhibits the right place. ``decay`` is the per-step factor (papers/002 Eq. 7:
    "decays elsewhere").
    """

    def __init__(self, shape, *, frame_shape=None, decay: float = IORParams.decay):
        if not 0.0 <= decay <= 1.0:
            raise ValueError(f"IOR decay must lie in [0, 1], got {decay}")
        self.shape = (int(shape[0]), int(shape[1]))
        frame_shape = self.shape if frame_shape is None else (int(frame_shape[0]), int(frame_shape[1]))
        self.scale = (self.shape[1] / frame_shape[1], self.shape[0] / frame_shape[0])
        self.decay_factor = np.float32(decay)
        self.values = np.zeros(self.shape, np.float32)

    def decay(self) -> None:
        """One step of forgetting: IOR ← decay·IOR."""
        self.values *= self.decay_factor

    def reinforce(self, at, sigma: float) -> None:
        """Raise IOR to a unit Gaussian of ``sigma`` lattice cells centred on ``at`` (x, y in frame pixels)."""
        sx, sy = self.scale
        sigma = max(float(sigma), 1e-3)
        ys = (np.arange(self.shape[0], dtype=np.float32) + 0.5 - (at[1] + 0.5) * sy) ** 2
        xs = (np.arange(self.shape[1], dtype=np.float32) + 0.5 - (at[0] + 0.5) * sx) ** 2
        bump = np.exp(-(ys[:, None] + xs[None, :]) / np.float32(2 * sigma * sigma))
        np.maximum(self.values, bump, out=self.values)

    def at(self, points: np.ndarray) -> np.ndarray:
        """IOR at ``points`` (N x 2, x, y in frame pixels): the value of the lattice cell each falls in."""
        return lookup(self.values, points, self.scale)


def lookup(values: np.ndarray, points: np.ndarray, scale=(1.0, 1.0)) -> np.ndarray:
    """``values`` (a map) at ``points`` (N x 2 frame pixels, x, y), with ``scale`` = (map / frame) per axis."""
    points = np.asarray(points, np.float64).reshape(-1, 2)
    cols = np.clip(((points[:, 0] + 0.5) * scale[0]).astype(int), 0, values.shape[1] - 1)
    rows = np.clip(((points[:, 1] + 0.5) * scale[1]).astype(int), 0, values.shape[0] - 1)
    return values[rows, cols]


def _weighted(saliency: np.ndarray, ior: IORMap | None, context: np.ndarray | None) -> np.ndarray:
    weighted = np.abs(np.nan_to_num(np.asarray(saliency, np.float32), nan=0.0, posinf=0.0, neginf=0.0))
    if context is not None:
        weighted = weighted * context
    if ior is not None:
        if ior.shape != weighted.shape:
            raise ValueError(f"IOR map of shape {ior.shape} for a saliency map of shape {weighted.shape}")
        weighted = weighted * (np.float32(1) - ior.values)
    return weighted


def fixation_probability(
    saliency: np.ndarray, *, ior: IORMap | None = None, context: np.ndarray | None = None
) -> np.ndarray:
    """papers/002 Eq. 1: P_fix = S·W / Σ S·W with W = context·(1 − IOR) (Eq. 7); |S| is used.

    All zeros when S·W vanishes everywhere (nothing left to look at).
    """
    weighted = _weighted(saliency, ior, context)
    total = float(weighted.sum(dtype=np.float64))
    return weighted / np.float32(total) if total > 0 else np.zeros_like(weighted)


@dataclass(frozen=True)
class Fixation:
    """One fixation: ``position`` (x, y) in frame pixels, its lattice ``cell`` (row, col), |S| and P_fix there."""

    position: tuple[float, float]
    cell: tuple[int, int]
    saliency: float
    probability: float


def next_fixation(
    saliency: np.ndarray,
    *,
    ior: IORMap | None = None,
    context: np.ndarray | None = None,
    frame_shape=None,
    rng: np.random.Generator | None = None,
) -> Fixation | None:
    """The next saccade target under Eq. 1: the mode of P_fix, or a draw from it with ``rng``.

    ``frame_shape`` (H, W) gives positions in frame pixels (default: the map's own). None when
    P_fix is zero everywhere.
    """
    probability = fixation_probability(saliency, ior=ior, context=context)
    if not probability.any():
        return None
    flat = probability.ravel()
    index = int(np.argmax(flat)) if rng is None else int(rng.choice(flat.size, p=flat / flat.sum(dtype=np.float64)))
    row, col = divmod(index, probability.shape[1])
    height, width = probability.shape if frame_shape is None else frame_shape
    sx, sy = width / probability.shape[1], height / probability.shape[0]
    return Fixation(
        ((col + 0.5) * sx - 0.5, (row + 0.5) * sy - 0.5),
        (row, col),
        float(abs(saliency[row, col])),
        float(probability[row, col]),
    )


def scanpath(
    maps: Iterable[np.ndarray],
    *,
    params: IORParams = IORParams(),
    per_map: int = 1,
    frame_shape=None,
    rng: np.random.Generator | None = None,
) -> Iterator[tuple[list[Fixation], IORMap]]:
    """The fixation sequence over saliency ``maps`` (one per frame, positions in frames of
    ``frame_shape``): per map, decay IOR, then ``per_map`` times fixate by :func:`next_fixation`
    and reinforce IOR there (a Gaussian of ``params.sigma`` × the map's width). Yields each map's
    fixations and the IOR map after them (updated in place on the next step)."""
    if per_map < 1:
        raise ValueError(f"per_map must be >= 1, got {per_map}")
    ior = None
    for saliency in maps:
        if ior is None or ior.shape != saliency.shape:
            ior = IORMap(saliency.shape, frame_shape=frame_shape, decay=params.decay)
        else:
            ior.decay()
        fixations = []
        for _ in range(per_map):
            fixation = next_fixation(saliency, ior=ior, frame_shape=frame_shape, rng=rng)
            if fixation is None:
                break
            fixations.append(fixation)
            ior.reinforce(fixation.position, params.sigma * saliency.shape[1])
        yield fixations, ior


def keypoint_priority(
    points: np.ndarray,
    saliency: np.ndarray,
    *,
    ior: IORMap | None = None,
    context: np.ndarray | None = None,
    frame_shape=None,
) -> np.ndarray:
    """papers/002 Eq. 5 and 7: p_i ∝ S(x_i, y_i)·w_i·[1 − IOR(x_i, y_i)] for keypoints at ``points``
    (N x 2 frame pixels), normalised to sum 1 (all zeros when every product is zero)."""
    height, width = saliency.shape if frame_shape is None else frame_shape
    scale = (saliency.shape[1] / width, saliency.shape[0] / height)
    weighted = _weighted(saliency, ior, context)
    values = lookup(weighted, points, scale).astype(np.float64)
    total = values.sum()
    return values / total if total > 0 else np.zeros_like(values)


def select_keypoints(priority: np.ndarray, count: int) -> np.ndarray:
    """Indices of the ``count`` keypoints of highest priority (ties: lower index first)."""
    count = max(0, min(int(count), priority.size))
    order = np.argsort(-priority, kind="stable")
    return order[:count]
