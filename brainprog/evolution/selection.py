"""Parent selection: tournament with lexicographic parsimony, epsilon-lexicase and down-sampled lexicase.

Every selector takes the population (objects with ``scores``, the per-image fitness
vector, and ``rank_key()``), a ``numpy.random.Generator`` and the number of parents
wanted, and returns that many parents. Lexicase follows La Cava et al. (2016): the
epsilon of an image is the median absolute deviation of the population's scores on it.
"""

from __future__ import annotations

import numpy as np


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


def parent_picker(population: list, rng, gp, count: int):
    """A function returning the next parent by ``gp.selection`` (at most ``count`` calls).

    Tournaments are drawn one call at a time; lexicase parents are all chosen up front, over
    every image the population is scored on (for down-sampled lexicase, the generation's sample).
    """
    if gp.selection == "tournament":
        return lambda: tournament(population, rng, gp.tournament)
    return iter(lexicase(population, rng, count)).__next__
