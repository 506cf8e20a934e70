"""Choosing a committee from an experiment's runs on the images those runs trained on.

Greedy forward ensemble selection with replacement (Caruana et al. 2004): start empty and, one
addition at a time, add the candidate (again, if it helps most) whose addition gives the highest mean
F on the selection images; a candidate added n times has weight n. The committee's map is the
weighted ``mean`` of its members' max-normalised |SM| (:func:`~brainprog.ads.skeleton.combine_saliency`),
its proto-object taken at the candidates' threshold or at one of a grid chosen on the same images
(a selection runs at each). Ties go to the candidate listed first
(callers list them by training F, best first), so the first addition is the best single candidate.

The maps formed here are the ones :meth:`Committee.detect <brainprog.programs.committee.Committee.detect>`
forms, operation for operation, so a chosen committee scored by ``brainprog score`` on the same
images gives the recorded F.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals, StreamParams, detection_from_saliency
from brainprog.programs.committee import Committee
from brainprog.programs.json_form import LoadedProgram
from brainprog.programs.run import saliency
from brainprog.protocol.config import AUTO
from brainprog.protocol.scoring import detection_scores

__all__ = ["THRESHOLDS", "Selection", "candidate_maps", "combined_maps", "mean_f", "committee_f", "select_committee"]


THRESHOLDS = (0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5)
"""The proto-object thresholds the protocol chooses a committee's own from, beside its runs' (on the horses
it gains 0.006 of mean test F over the runs' 0.3: benchmarks/committee_levers.py)."""


@dataclass(frozen=True)
class Selection:
    """A greedy selection's outcome on its selection images.

    Attributes
    ----------
    committee : Committee
        The chosen members (in the candidates' order) weighted by how often each was added.
    counts : tuple of int
        Per candidate, how often it was added (0: not on the committee).
    train_f : float
        The committee's mean F on the selection images.
    single_f : float
        The best single candidate's mean F there, at its own threshold (the first addition).
    path : tuple of tuple
        Per addition k = 1, 2, ...: (counts, mean F) after it, at the committee's threshold.
    """

    committee: Committee
    counts: tuple[int, ...]
    train_f: float
    single_f: float
    path: tuple[tuple[tuple[int, ...], float], ...]

    @property
    def beats_single(self) -> bool:
        """Whether the committee scores higher than the best single candidate on the selection images."""
        return self.train_f > self.single_f


def candidate_maps(candidates: list[LoadedProgram], images) -> np.ndarray:
    """Each candidate's :func:`~brainprog.ads.skeleton.member_map` of each image: (candidates, images, h, w).

    Every candidate's map of an image is brought to the largest of them (one shape when the candidates
    share their stream's levels, as one experiment's runs do).
    """
    per_image = []
    for rgb in images:
        terminals, memos = ImageTerminals(rgb), {}
        maps = [saliency(c.program, terminals, c.params, memo=memos.setdefault(c.params, {}))[0] for c in candidates]
        shape = max((m.shape for m in maps), key=lambda one: one[0] * one[1])
        per_image.append([skeleton.member_map(m, shape, "mean") for m in maps])
    return np.array(per_image, dtype=np.float32).transpose(1, 0, 2, 3)


def combined_maps(maps: np.ndarray, counts) -> np.ndarray:
    """The committee's map of every image: the counts-weighted mean over candidates (axis 0) of ``maps``,
    summed in the candidates' order as :func:`~brainprog.ads.skeleton.combine_saliency` sums its members."""
    total = np.zeros(maps.shape[1:], np.float32)
    for candidate, count in enumerate(counts):
        if count:
            total += np.float32(float(count)) * maps[candidate]
    return total / np.float32(float(sum(counts)))


def mean_f(combined: np.ndarray, images, truths, threshold: float) -> float:
    """Mean F of one map per image, each proto-object at its image's size, as ``brainprog score`` scores it."""
    params = StreamParams(proto_threshold=threshold)
    return float(
        np.mean(
            [
                detection_scores(detection_from_saliency(sm, rgb.shape[:2], params, {}), truth)[0]
                for sm, rgb, truth in zip(combined, images, truths)
            ]
        )
    )


def select_committee(
    candidates: list[LoadedProgram],
    images,
    truths,
    *,
    size: int | str,
    thresholds: tuple[float, ...] = (),
    maps: np.ndarray | None = None,
) -> Selection:
    """Greedy forward selection with replacement of ``size`` additions (or :data:`AUTO`) on ``images``.

    Parameters
    ----------
    candidates : list of LoadedProgram
        The programs to choose from, best first (ties go to the earlier one); they share the
        proto-object threshold of the first, ``single_f``'s.
    images, truths : sequences of arrays
        The selection images (HxWx3 uint8, at the evaluation resolution) and their masks.
    size : int or "auto"
        The number of additions; ``"auto"``: up to one per candidate, keeping the first number of
        additions with the highest F.
    thresholds : tuple of float
        The committee's own proto-object thresholds to choose from, beside the candidates': a
        selection runs at each and the one with the highest F is kept (of equals, the one nearest
        the candidates' threshold).
    maps : ndarray, optional
        :func:`candidate_maps` of ``candidates`` and ``images``, if already computed.
    """
    maps = candidate_maps(candidates, images) if maps is None else maps
    own = candidates[0].params.proto_threshold
    steps = len(candidates) if size == AUTO else int(size)
    paths = {t: _greedy_path(maps, images, truths, t, steps) for t in sorted({own, *thresholds})}
    best = {}
    for threshold, path in paths.items():
        chosen = max(range(len(path)), key=lambda k: (path[k][1], -k)) if size == AUTO else len(path) - 1
        best[threshold] = path[chosen]
    threshold = max(best, key=lambda t: (best[t][1], -abs(t - own), -t))
    counts, train_f = best[threshold]
    members = [c for c, n in zip(candidates, counts) if n]
    weights = tuple(float(n) for n in counts if n)
    committee = Committee(members, weights=None if set(weights) == {1.0} else weights, proto_threshold=threshold)
    return Selection(committee, counts, train_f, paths[own][0][1], paths[threshold])


def _greedy_path(maps: np.ndarray, images, truths, threshold: float, steps: int) -> tuple:
    """Per addition, (counts, mean F) after it: each adds the candidate whose addition scores highest."""
    counts, path = [0] * len(maps), []
    for _ in range(steps):
        best = None
        for candidate in range(len(maps)):
            trial = counts.copy()
            trial[candidate] += 1
            score = mean_f(combined_maps(maps, trial), images, truths, threshold)
            if best is None or score > best[0]:
                best = (score, trial)
        counts = best[1]
        path.append((tuple(counts), best[0]))
    return tuple(path)


def committee_f(committee: Committee, images, truths) -> float:
    """Mean F of ``committee`` on ``images`` (at the evaluation resolution), as ``brainprog score`` scores it."""
    return float(np.mean([detection_scores(committee.detect(rgb), truth)[0] for rgb, truth in zip(images, truths)]))
