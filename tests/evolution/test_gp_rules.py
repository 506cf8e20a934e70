"""The GP's own rules: elitism, tournament selection with lexicographic parsimony, dynamic depth limit.

Runs use a real :class:`Evaluator` on a few real sample images at a tiny resolution;
selection is tested on constructed :class:`Individual` objects whose scores are set
by hand. Each test's docstring states which broken rule would make it fail.
"""

import numpy as np
import pytest

from brainprog.ads.saliency import StreamParams
from brainprog.datasets.images import ImageSet
from brainprog.evolution import engine
from brainprog.evolution.engine import Individual, Island, RunState, evolve, next_generation
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.selection import best_of, tournament
from brainprog.evolution.settings import GPConfig
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.variation import heights, random_program, size

SEEDS = range(6)


@pytest.fixture(scope="module")
def stack(tmp_path_factory, sample_dir):
    images, masks = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(32, 24))
    return ImageStack.write(tmp_path_factory.mktemp("stack"), "train", images[:6], masks[:6])


def _run(stack, gp, seed):
    """One real run; per generation: the population (key, rank, depth), the limit, the best and the stats row."""
    history = []

    def record(state, row):
        history.append(
            {
                "population": [(i.program.key(), i.rank_key(), max(heights(i.program))) for i in state.population],
                "dynamic": state.dynamic_max_depth,
                "best": state.best.rank_key(),
                "row": row,
            }
        )

    evolve(gp, np.random.SeedSequence(seed), Evaluator(stack, StreamParams()), on_generation=record)
    assert len(history) == gp.generations + 1
    return history


def _programs_of_distinct_sizes(count):
    """``count`` random programs, all of different sizes, in random (not size) order."""
    by_size = {}
    rng = np.random.default_rng(7)
    while len(by_size) < count:
        program = random_program(rng, 1, 3)
        by_size.setdefault(size(program), program)
    programs = list(by_size.values())[:count]
    assert len({size(p) for p in programs}) == count
    return programs


# --- elitism ---------------------------------------------------------------------

ELITISM_GP = GPConfig(population=8, generations=8, init_max_depth=2)


def _top(population):
    """Best rank in a recorded population and the keys of the programs holding it."""
    top = max(rank for _, rank, _ in population)
    return top, {key for key, rank, _ in population if rank == top}


@pytest.mark.parametrize("seed", SEEDS)
def test_elitism_keeps_the_best_program_in_the_population(stack, seed):
    """Guards elitism=1: the best of each population survives unchanged into the next.

    Fails if the elites were not copied (the population's best rank would drop, as it
    does with elitism=0 below), if the best-so-far column could decrease, or if the
    run's best were not the population's best.
    """
    history = _run(stack, ELITISM_GP, seed)
    for before, after in zip(history, history[1:]):
        top, top_keys = _top(before["population"])
        after_top, _ = _top(after["population"])
        assert after_top >= top
        assert top_keys & {key for key, _, _ in after["population"]}, "the previous best program was lost"
        assert after["row"]["best"] >= before["row"]["best"]
    for generation in history:
        assert generation["best"] == _top(generation["population"])[0]


def test_without_elitism_the_population_can_lose_its_best(stack):
    """The counterpart of the elitism test, on the same runs with elitism=0.

    The run's best (kept outside the population) still never decreases, but some
    population loses its best program: so the check above discriminates elitism.
    """
    gp = GPConfig(population=8, generations=8, init_max_depth=2, elitism=0)
    lost = 0
    for seed in SEEDS:
        history = _run(stack, gp, seed)
        for before, after in zip(history, history[1:]):
            assert after["best"] >= before["best"]
            top, top_keys = _top(before["population"])
            lost += _top(after["population"])[0] < top and not top_keys & {k for k, _, _ in after["population"]}
    assert lost > 0


@pytest.mark.parametrize("elitism", [1, 2])
def test_elites_are_the_fittest_then_the_smallest(stack, elitism):
    """Guards the elites' ranking: fitness first, then fewer nodes (lexicographic parsimony).

    Three programs get a hand-set fitness of 2.0 (an F-measure never exceeds 1, so
    only a copied elite can carry it into the next population); a fourth program is
    smaller but less fit. Fails if elites were ranked by fitness alone (a larger
    equal could win), by size alone (the small unfit one would win), or not kept.
    """
    evaluator = Evaluator(stack, StreamParams())
    programs = sorted(_programs_of_distinct_sizes(6), key=size)
    scores = evaluator.scores(programs)
    population = [Individual(p, s) for p, s in zip(programs, scores)]
    for i in (3, 1, 5):
        population[i] = Individual(programs[i], np.full_like(scores[i], 2.0))
    marked = [population[3], population[1], population[5]]  # not in size order
    population = [population[5], population[0], population[3], population[2], population[1], population[4]]
    gp = GPConfig(population=6, elitism=elitism, init_max_depth=3, dynamic_max_depth=40, max_depth=40)
    island = Island(population, np.random.default_rng(3), gp.dynamic_max_depth, best_of(population))
    state = RunState(0, [island], best_of(population))
    next_generation(state, gp, evaluator)
    kept = [ind.program.key() for ind in state.population if ind.fitness == 2.0]
    expected = [ind.program.key() for ind in sorted(marked, key=lambda i: size(i.program))[:elitism]]
    assert sorted(kept) == sorted(expected)


# --- tournament with lexicographic parsimony ------------------------------------


def test_best_of_ranks_fitness_first_then_size():
    """Guards the rank: fitness (mean score) decides, and among equal fitness the smaller program wins."""
    small, large = sorted(_programs_of_distinct_sizes(2), key=size)
    assert best_of([Individual(large, np.array([0.2, 0.8])), Individual(small, np.array([0.5, 0.5]))]).program is small
    assert best_of([Individual(small, np.array([0.5, 0.5])), Individual(large, np.array([0.5, 0.5]))]).program is small
    fitter = Individual(large, np.array([0.5, 0.5 + 1e-9]))
    assert best_of([Individual(small, np.array([0.5, 0.5])), fitter]) is fitter


def _equals(programs, fitness=0.5):
    return [Individual(p, np.full(3, fitness)) for p in programs]


def test_tournament_among_equals_picks_the_smallest():
    """Guards parsimony in tournaments: with equal fitness the smallest entrant wins.

    Entrants are drawn with replacement, so a tournament of size = population does
    not always see everyone; with k much larger than the population (and a seeded
    generator) every entrant takes part and the smallest must always win. Fails if
    ties went to the first or to a random entrant, or if size counted the wrong way.
    """
    programs = _programs_of_distinct_sizes(5)
    population = _equals(programs)
    smallest = min(programs, key=size)
    assert programs[0] is not smallest
    rng = np.random.default_rng(0)
    assert all(tournament(population, rng, 200).program is smallest for _ in range(50))


def test_tournament_fitness_dominates_size():
    """Guards the lexicographic order: the fitter entrant wins however large it is (no size penalty)."""
    programs = _programs_of_distinct_sizes(5)
    largest = max(programs, key=size)
    population = [Individual(p, np.full(3, 0.5 + 1e-9 if p is largest else 0.5)) for p in programs]
    rng = np.random.default_rng(1)
    assert all(tournament(population, rng, 200).program is largest for _ in range(50))


def test_small_tournaments_sample_the_population():
    """Guards that selection draws entrants at random (pressure comes only from k).

    k=1 is a uniform draw: everyone is picked, near 1/n of the time. With k=2 among
    equals the largest wins only when drawn twice (~1/n^2), the smallest whenever
    drawn (~(2n-1)/n^2). Fails if tournament returned the global best regardless of
    its entrants, or ignored size at k=2.
    """
    programs = _programs_of_distinct_sizes(5)
    population = _equals(programs)
    rng = np.random.default_rng(2)
    ones = [tournament(population, rng, 1).program for _ in range(1000)]
    assert all(120 < sum(p is q for q in ones) < 280 for p in programs)
    twos = [tournament(population, rng, 2).program for _ in range(1000)]
    smallest, largest = min(programs, key=size), max(programs, key=size)
    assert sum(p is smallest for p in twos) > 4 * sum(p is largest for p in twos)


# --- dynamic depth limit ----------------------------------------------------------


@pytest.mark.parametrize("max_depth", [2, 3])
def test_dynamic_depth_limit_rises_only_with_a_new_best_and_never_past_the_hard_limit(stack, monkeypatch, max_depth):
    """Guards the dynamic limit (papers/001): it starts at ``dynamic_max_depth``, rises only
    in a generation whose best is new (higher rank: fitter, or as fit and smaller), only to
    the depth of an accepted individual that beats the previous best, never above
    ``max_depth``; no individual is ever deeper than the limit in force.

    ``breed`` is wrapped (not replaced) to record how deep the bred children were, which
    shows the run really offered over-deep children, some deeper than the hard limit.
    Fails if children deeper than the limit were kept without raising it, if the limit
    rose without a new best, or to a depth no individual beating the previous best has,
    or passed the hard limit, or if the recorded ``dynamic_max_depth`` column differed
    from the state.

    Within one generation the children are accepted in turn: once a new best has raised
    the limit, later children up to the raised limit are accepted whatever their rank, so
    only the deepest accepted child (the last to raise it) must beat the previous best.
    """
    bred = []
    real_breed = engine.breed

    def recording_breed(island, gp, count, **options):
        limit = island.dynamic_max_depth
        children = real_breed(island, gp, count, **options)
        bred.append((limit, max(max(heights(child)) for child, _, _ in children)))
        return children

    monkeypatch.setattr(engine, "breed", recording_breed)
    gp = GPConfig(population=12, generations=12, init_max_depth=1, dynamic_max_depth=1, max_depth=max_depth)
    rises = rejected = over_hard_limit = 0
    for seed in range(12):
        bred.clear()
        history = _run(stack, gp, seed)
        assert history[0]["dynamic"] == gp.dynamic_max_depth
        for generation in history:
            assert generation["row"]["dynamic_max_depth"] == generation["dynamic"] <= gp.max_depth
            assert all(depth <= generation["dynamic"] for _, _, depth in generation["population"])
        for (limit, deepest), before, after in zip(bred, history, history[1:]):
            assert limit == before["dynamic"]
            assert after["dynamic"] >= before["dynamic"]
            if after["dynamic"] > before["dynamic"]:
                rises += 1
                assert after["best"] > before["best"] and after["row"]["best"] >= before["row"]["best"]
                raisers = [rank for _, rank, depth in after["population"] if depth == after["dynamic"]]
                assert any(rank > before["best"] for rank in raisers), "the limit rose without a new best that deep"
            rejected += deepest > after["dynamic"]
            over_hard_limit += before["dynamic"] == gp.max_depth and deepest > gp.max_depth
    assert rises and rejected and over_hard_limit, (rises, rejected, over_hard_limit)


def test_with_islands_no_individual_exceeds_its_islands_limit(stack):
    """Guards the dynamic limit per island: each island has its own limit, which never passes
    ``max_depth`` nor decreases, and no individual of an island is deeper than that island's limit.

    Migration every 2 generations among 3 islands whose limits start at 1 and rise apart
    offers migrants deeper than the receiving island allows. Fails if such a migrant is kept
    without raising the receiver's limit (or a limit decreased or passed the hard limit).
    """
    gp = GPConfig(
        population=8,
        generations=12,
        init_max_depth=1,
        dynamic_max_depth=1,
        max_depth=3,
        islands=3,
        migration_interval=2,
    )
    over = []
    for seed in range(8):
        limits = []

        def record(state, row, seed=seed, limits=limits):
            now = [island.dynamic_max_depth for island in state.islands]
            assert all(limit <= gp.max_depth for limit in now)
            assert row["dynamic_max_depth"] == max(now)
            if limits:
                assert all(a >= b for a, b in zip(now, limits[-1]))
            limits.append(now)
            for index, island in enumerate(state.islands):
                deepest = max(max(heights(ind.program)) for ind in island.population)
                if deepest > island.dynamic_max_depth:
                    over.append((seed, state.generation, index, deepest, island.dynamic_max_depth))

        evolve(gp, np.random.SeedSequence(seed), Evaluator(stack, StreamParams()), on_generation=record)
        assert len(limits) == gp.generations + 1
    assert not over, f"(seed, generation, island, depth, island limit): {over}"
