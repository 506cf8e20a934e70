"""The genetic-programming settings of an evolution (the ``gp`` section of an experiment's config)."""

from __future__ import annotations

from dataclasses import dataclass

from brainprog.safety import (
    MAX_GENERATIONS,
    MAX_INIT_DEPTH,
    MAX_POPULATION,
    MAX_TREE_DEPTH,
    check_at_least,
    check_at_most,
    check_choice,
)

__all__ = ["GPConfig"]


@dataclass(frozen=True)
class GPConfig:
    """Genetic-programming parameters (papers/001 does not print them; these are the BP group's usual)."""

    population: int = 30
    generations: int = 30
    tournament: int = 3
    elitism: int = 1
    crossover_rate: float = 0.8
    """Chance that a pair of parents is recombined."""
    chromosome_crossover_share: float = 0.3
    """Of crossovers, the share done at chromosome level (one-point over the tree list); rest subtree."""
    mutation_rate: float = 0.3
    """Chance that an offspring is mutated."""
    whole_tree_mutation_share: float = 0.2
    """Of mutations, the share that replaces a whole tree (chromosome level)."""
    point_mutation_share: float = 0.3
    """Of mutations, the share that replaces one node; the rest are subtree mutations."""
    init_min_depth: int = 1
    init_max_depth: int = 4
    subtree_mutation_depth: int = 3
    dynamic_max_depth: int = 7
    """Initial dynamic depth limit (papers/001); raised only by a new best individual."""
    max_depth: int = 9
    """Hard depth limit, never exceeded."""
    selection: str = "tournament"
    """'tournament' (with lexicographic parsimony), 'lexicase' (epsilon-lexicase over the per-image
    fitness, epsilon = median absolute deviation per image) or 'downsampled_lexicase' (the same on a
    fresh random share ``lexicase_sample`` of the images every generation, on which alone the population is scored;
    only each generation's leader is scored on every image)."""
    lexicase_sample: float = 0.2
    """Share of the images each generation's down-sampled lexicase selects on."""
    islands: int = 1
    """Sub-populations of ``population`` each, evolving apart (each its own state and generator)."""
    migration_interval: int = 5
    """With islands: every this many generations, each island sends ``migrants`` to the next (ring)."""
    migrants: int = 1
    """Best individuals an island sends; they replace the receiving island's worst."""
    seed_programs: tuple[str, ...] = ()
    """Programs seeded into generation 0: 'itti' (the Itti-Koch-like program) or program-file paths."""
    seed_share: float = 0.0
    """Share of generation 0 made of the seed programs and point mutants of them."""
    small_share: float = 0.0
    """Share of generation 0 made of small random programs (every tree of depth 0-2)."""
    stall_generations: int = 0
    """Stop after this many generations without a better best fitness; 0 = never."""
    budget_seconds: float = 0.0
    """Stop when evolution has used this many seconds (timing-dependent, so not reproducible); 0 = none."""
    evolve_threshold: bool = False
    """Give every program its own proto-object threshold, an evolved constant of the EFI (in [0.05, 0.95])."""
    centre_prior: bool = False
    """Offer the EFI the centre prior ``CP`` (a Gaussian at the frame's centre, sigma a sixth of each side):
    a departure from papers/001, whose EFI reads the conspicuity maps alone."""
    objectives: tuple[str, ...] = ("f",)
    """What evolution optimises: ``["f"]``, the training F alone, or ``["f", "ms"]``, also the milliseconds
    per frame at ``data.resolution`` (predicted by a per-primitive cost model timed on this machine at
    start-up), by NSGA-II: survivors from parents and offspring together (``elitism`` is then unused),
    parents by ``tournament``-sized tournaments on the crowded comparison; each run keeps its Pareto front."""

    def __post_init__(self):
        check_at_least("gp.population", self.population, 2)
        check_at_least("gp.generations", self.generations, 0)
        check_at_least("gp.tournament", self.tournament, 1)
        check_at_most("gp.population", self.population, MAX_POPULATION)
        check_at_most("gp.generations", self.generations, MAX_GENERATIONS)
        check_at_most("gp.tournament", self.tournament, self.population)
        check_at_most("gp.init_max_depth", self.init_max_depth, MAX_INIT_DEPTH)
        check_at_most("gp.subtree_mutation_depth", self.subtree_mutation_depth, MAX_INIT_DEPTH)
        check_at_most("gp.max_depth", self.max_depth, MAX_TREE_DEPTH)
        if not 0 <= self.elitism < self.population:
            raise ValueError(f"gp.elitism must lie in [0, population), got {self.elitism}")
        for name in (
            "crossover_rate",
            "chromosome_crossover_share",
            "mutation_rate",
            "whole_tree_mutation_share",
            "point_mutation_share",
        ):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"gp.{name} must lie in [0, 1], got {value}")
        if self.whole_tree_mutation_share + self.point_mutation_share > 1.0:
            raise ValueError("gp.whole_tree_mutation_share + gp.point_mutation_share must be <= 1")
        if not 0 <= self.init_min_depth <= self.init_max_depth <= self.dynamic_max_depth <= self.max_depth:
            raise ValueError("need 0 <= gp.init_min_depth <= gp.init_max_depth <= gp.dynamic_max_depth <= gp.max_depth")
        check_choice("gp.selection", self.selection, ("tournament", "lexicase", "downsampled_lexicase"))
        if not 0.0 < self.lexicase_sample <= 1.0:
            raise ValueError(f"gp.lexicase_sample must lie in (0, 1], got {self.lexicase_sample}")
        check_at_least("gp.islands", self.islands, 1)
        check_at_least("gp.migration_interval", self.migration_interval, 1)
        if not 0 <= self.migrants < self.population:
            raise ValueError(f"gp.migrants must lie in [0, population), got {self.migrants}")
        for name in ("seed_share", "small_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"gp.{name} must lie in [0, 1], got {getattr(self, name)}")
        if self.seed_share + self.small_share > 1.0:
            raise ValueError("gp.seed_share + gp.small_share must be <= 1")
        if self.seed_share > 0 and not self.seed_programs:
            raise ValueError("gp.seed_share > 0 needs gp.seed_programs")
        check_at_least("gp.stall_generations", self.stall_generations, 0)
        check_at_least("gp.budget_seconds", self.budget_seconds, 0.0)
        if self.objectives not in (("f",), ("f", "ms")):
            raise ValueError(f'gp.objectives must be ["f"] or ["f", "ms"], got {list(self.objectives)}')
        if self.multi_objective and self.selection != "tournament":
            raise ValueError(
                f'gp.objectives ["f", "ms"] selects by NSGA-II; gp.selection {self.selection!r} cannot be combined '
                "with it (leave gp.selection at 'tournament')"
            )

    @property
    def multi_objective(self) -> bool:
        """True when the milliseconds per frame are an objective too (NSGA-II selection)."""
        return "ms" in self.objectives
