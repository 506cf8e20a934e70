"""Selection: tournament with lexicographic parsimony, epsilon-lexicase, down-sampled lexicase, NSGA-II.

Every parent selector takes the population (objects with ``scores``, the per-image fitness
vector, and ``rank_key()``), a ``numpy.random.Generator`` and the number of parents
wanted, and returns that many parents. Lexicase follows La Cava et al. (2016): the
epsilon of an image is the median absolute deviation of the population's scores on it.

With two objectives (``gp.objectives = ["f", "ms"]``: training F up, predicted milliseconds
per frame down, individuals carry ``ms``) survivors are chosen by NSGA-II (Deb et al. 2002,
DEAP's ``selNSGA2``) from parents and offspring together, and parents by a tournament on the
crowded comparison (front rank, then crowding distance, then fewest nodes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from deap import base, tools
from deap.tools.emo import assignCrowdingDist

__all__ = [
    "best_of",
    "tournament",
    "median_absolute_deviation",
    "lexicase",
    "downsampled_cases",
    "Objectives",
    "nsga2",
    "pareto_front",
    "crowded_order",
    "crowded_tournament",
    "parent_picker",
]


def best_of(individuals: list):
    """The best of ``individuals``: highest fitness, then fewest nodes (lexicographic parsimony)."""
    return max(individuals, key=lambda ind: ind.rank_key())


def tournament(population: list, rng, k: int):
    """Tournament selection with lexicographic parsimony on ties."""
    picks = rng.integers(len(population), size=k)
    return best_of([population[int(i)] for i in picks])


def median_absolute_deviation(table: np.ndarray) -> np.ndarray:
    """Per column (image) of an individuals x images table: median of |score - median score|."""
    return np.median(np.abs(table - np.median(table, axis=0)), axis=0)


def lexicase(population: list, rng, count: int, cases: np.ndarray | None = None) -> list:
    """``count`` parents by epsilon-lexicase over the images ``cases`` (default all).

    Each parent: the images in a random order; keep the individuals within epsilon of the
    best on the next image, until one is left or the images run out; ties go to the
    fewest nodes, then to a random one.
    """
    table = np.stack([ind.scores for ind in population])
    if cases is not None:
        table = table[:, cases]
    epsilon = median_absolute_deviation(table)
    sizes = np.array([-ind.rank_key()[1] for ind in population])
    parents = []
    for _ in range(count):
        alive = np.arange(len(population))
        for case in rng.permutation(table.shape[1]):
            column = table[alive, case]
            alive = alive[column >= column.max() - epsilon[case]]
            if alive.size == 1:
                break
        smallest = alive[sizes[alive] == sizes[alive].min()]
        parents.append(population[int(smallest[int(rng.integers(smallest.size))])])
    return parents


def downsampled_cases(rng, images: int, share: float) -> np.ndarray:
    """A random ``share`` of the image indices (at least one), drawn afresh each generation."""
    return rng.choice(images, size=max(1, int(round(share * images))), replace=False)


class Objectives(base.Fitness):
    """The two objectives as DEAP sees them: training F (maximised), milliseconds per frame (minimised)."""

    weights = (1.0, -1.0)


@dataclass
class _Sorted:
    """What DEAP's non-dominated sort handles: an individual's place in its list and its objectives."""

    index: int
    fitness: Objectives


def _for_deap(individuals: list) -> list[_Sorted]:
    return [_Sorted(i, Objectives((ind.fitness, ind.ms))) for i, ind in enumerate(individuals)]


def _by_rank_key(individuals: list) -> list:
    """Best first by ``rank_key`` (F, then fewest nodes), so that among equal objectives the smaller comes first."""
    return sorted(individuals, key=lambda ind: ind.rank_key(), reverse=True)


def nsga2(individuals: list, k: int) -> list:
    """``k`` survivors by NSGA-II (DEAP ``selNSGA2``): whole non-dominated fronts, the last cut by crowding."""
    ordered = _by_rank_key(individuals)
    return [ordered[item.index] for item in tools.selNSGA2(_for_deap(ordered), k)]


def pareto_front(individuals: list, *, limit: int) -> list:
    """The non-dominated ``individuals`` by (F, ms), one per pair of values (the fewest nodes), fastest first.

    More than ``limit`` are thinned by crowding distance (the extremes always stay).
    """
    unique = {}
    for ind in _by_rank_key(individuals):
        unique.setdefault((ind.fitness, ind.ms), ind)
    candidates = list(unique.values())
    first = [candidates[item.index] for item in tools.sortNondominated(_for_deap(candidates), 1, True)[0]]
    if len(first) > limit:
        first = nsga2(first, limit)
    return sorted(first, key=lambda ind: (ind.ms, -ind.fitness))


def crowded_order(population: list) -> np.ndarray:
    """Per individual, its place in the crowded comparison (0 = best): front rank, crowding, nodes."""
    items = _for_deap(population)
    rank, crowding = np.zeros(len(items)), np.zeros(len(items))
    for number, front in enumerate(tools.sortNondominated(items, len(items))):
        assignCrowdingDist(front)
        for item in front:
            rank[item.index], crowding[item.index] = number, item.fitness.crowding_dist
    sizes = [-ind.rank_key()[1] for ind in population]
    order = np.lexsort((sizes, -crowding, rank))
    places = np.empty(len(items), np.intp)
    places[order] = np.arange(len(items))
    return places


def crowded_tournament(population: list, rng, k: int, places: np.ndarray):
    """The best of ``k`` random individuals by the crowded comparison (``places``: :func:`crowded_order`)."""
    picks = rng.integers(len(population), size=k)
    return population[int(min(picks, key=lambda i: places[i]))]


def parent_picker(population: list, rng, gp, count: int):
    """A function returning the next parent by ``gp.selection`` (at most ``count`` calls).

    Tournaments are drawn one call at a time; lexicase parents are all chosen up front, over
    every image the population is scored on (for down-sampled lexicase, the generation's sample).
    With two objectives, tournaments compare by :func:`crowded_order`.
    """
    if gp.multi_objective:
        places = crowded_order(population)
        return lambda: crowded_tournament(population, rng, gp.tournament, places)
    if gp.selection == "tournament":
        return lambda: tournament(population, rng, gp.tournament)
    return iter(lexicase(population, rng, count)).__next__
