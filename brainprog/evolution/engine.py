"""The brain-programming loop: one evolutionary run, checkpointed after every generation.

State that decides the future (population, scores, random generator state,
dynamic depth limit, best so far) is written to ``checkpoint.json`` after each
generation, so ``resume`` continues exactly where a killed run stopped.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.variation import (
    copy_program,
    crossover_chromosome,
    crossover_subtree,
    heights,
    mutate_point,
    mutate_subtree,
    mutate_tree,
    random_program,
    size,
)
from brainprog.programs.json_form import program_from_dict, program_to_dict
from brainprog.programs.trees import KIND_NAMES, Program, tree_key
from brainprog.protocol.config import GPConfig
from brainprog.records import read_json

CHECKPOINT_VERSION = 1
STAT_COLUMNS = (
    ["generation", "best", "mean", "median", "new_programs", "dynamic_max_depth", "fitness_distance"]
    + [f"unique_{k}" for k in KIND_NAMES]
    + [f"nodes_{k}" for k in KIND_NAMES]
    + [f"depth_{k}" for k in KIND_NAMES]
    + ["seconds"]
)


@dataclass
class Individual:
    program: Program
    scores: np.ndarray

    @property
    def fitness(self) -> float:
        return float(self.scores.mean()) if self.scores.size else 0.0

    def rank_key(self):
        """Higher is better: fitness first, then fewer nodes (lexicographic parsimony)."""
        return (self.fitness, -size(self.program))


@dataclass
class RunState:
    generation: int
    population: list
    rng: np.random.Generator
    dynamic_max_depth: int
    best: Individual
    stats: list = field(default_factory=list)
    seconds: float = 0.0


def best_of(individuals: list) -> Individual:
    return max(individuals, key=Individual.rank_key)


def tournament(population: list, rng, k: int) -> Individual:
    """Tournament selection with lexicographic parsimony on ties."""
    picks = rng.integers(len(population), size=k)
    return best_of([population[int(i)] for i in picks])


def breed(population: list, rng, gp: GPConfig, count: int, dynamic_depth: int, *, taught: bool = False) -> list:
    """``count`` offspring, each with the index of the parent it replaces if it breaks the depth limit.

    ``taught``: mutations may also draw the taught terminals (``Iap``).
    """
    offspring = []
    while len(offspring) < count:
        mother, father = tournament(population, rng, gp.tournament), tournament(population, rng, gp.tournament)
        a, b = copy_program(mother.program), copy_program(father.program)
        if rng.random() < gp.crossover_rate:
            if rng.random() < gp.chromosome_crossover_share:
                a, b = crossover_chromosome(a, b, rng)
            else:
                a, b = crossover_subtree(a, b, rng)
        children = []
        for child in (a, b):
            if rng.random() < gp.mutation_rate:
                draw = rng.random()
                if draw < gp.whole_tree_mutation_share:
                    child = mutate_tree(
                        child, rng, gp.init_min_depth, min(gp.init_max_depth, dynamic_depth), taught=taught
                    )
                elif draw < gp.whole_tree_mutation_share + gp.point_mutation_share:
                    child = mutate_point(child, rng, taught=taught)
                else:
                    child = mutate_subtree(child, rng, gp.subtree_mutation_depth, taught=taught)
            children.append(child)
        offspring.extend(zip(children, (mother, father)))
    return offspring[:count]


def generation_stats(state: RunState, new_programs: int, seconds: float) -> dict:
    """One row of generations.csv (papers/001 Fig. 8 statistics)."""
    fits = np.array([ind.fitness for ind in state.population])
    vectors = np.stack([ind.scores for ind in state.population])
    diffs = vectors[:, None, :] - vectors[None, :, :]
    distances = np.sqrt((diffs**2).sum(-1))
    n = len(vectors)
    row = {
        "generation": state.generation,
        "best": state.best.fitness,
        "mean": float(fits.mean()),
        "median": float(np.median(fits)),
        "new_programs": new_programs,
        "dynamic_max_depth": state.dynamic_max_depth,
        "fitness_distance": float(distances.sum() / (n * (n - 1))) if n > 1 else 0.0,
    }
    for i, kind in enumerate(KIND_NAMES):
        trees = [ind.program.trees[i] for ind in state.population]
        row[f"unique_{kind}"] = len({tree_key(t) for t in trees}) / n
        row[f"nodes_{kind}"] = float(np.mean([len(t) for t in trees]))
        row[f"depth_{kind}"] = float(np.mean([t.height for t in trees]))
    row["seconds"] = round(seconds, 3)
    return row


def initial_state(
    gp: GPConfig,
    seed_sequence: np.random.SeedSequence,
    evaluator: Evaluator,
    *,
    taught: bool = False,
    seeds: tuple[Program, ...] = (),
) -> tuple[RunState, int]:
    """Generation 0: ``seeds`` (warm start, at most the population) then random programs."""
    rng = np.random.default_rng(seed_sequence)
    programs = [copy_program(p) for p in seeds[: gp.population]]
    programs += [
        random_program(rng, gp.init_min_depth, gp.init_max_depth, taught=taught)
        for _ in range(gp.population - len(programs))
    ]
    population = [Individual(p, s) for p, s in zip(programs, evaluator.scores(programs))]
    state = RunState(0, population, rng, gp.dynamic_max_depth, best_of(population))
    return state, len({p.key() for p in programs})


def next_generation(state: RunState, gp: GPConfig, evaluator: Evaluator, *, taught: bool = False) -> int:
    """Advance ``state`` by one generation; return how many offspring are new to the population."""
    ranked = sorted(state.population, key=Individual.rank_key, reverse=True)
    elites = ranked[: gp.elitism]
    bred = breed(state.population, state.rng, gp, gp.population - gp.elitism, state.dynamic_max_depth, taught=taught)
    parent_keys = {ind.program.key() for ind in state.population}
    new_programs = len({child.key() for child, _ in bred} - parent_keys)
    scores = evaluator.scores([child for child, _ in bred])
    offspring = []
    for (child, parent), child_scores in zip(bred, scores):
        candidate = Individual(child, child_scores)
        depth = max(heights(child))
        if depth > state.dynamic_max_depth:
            if depth <= gp.max_depth and candidate.rank_key() > state.best.rank_key():
                state.dynamic_max_depth = depth
            else:
                candidate = parent
        offspring.append(candidate)
    state.population = elites + offspring
    state.best = best_of([state.best] + state.population)
    state.generation += 1
    return new_programs


def evolve(
    gp: GPConfig,
    seed_sequence: np.random.SeedSequence,
    evaluator: Evaluator,
    checkpoint: Path | None = None,
    resume: bool = False,
    on_generation=None,
    *,
    taught: bool = False,
    seeds: tuple[Program, ...] = (),
    deadline: float | None = None,
) -> RunState:
    """Run (or resume) one evolution; ``on_generation(state, row)`` is called after each generation.

    ``taught`` offers the taught terminals (``Iap``; the evaluator's images must carry an
    appearance map), ``seeds`` warm-start generation 0, and ``deadline`` (a
    :func:`time.perf_counter` value) stops after the first generation that ends past it.
    """
    state = load_checkpoint(checkpoint) if resume and checkpoint and checkpoint.exists() else None
    if state is not None:
        for ind in state.population + [state.best]:
            evaluator.remember(ind.program, ind.scores)
    else:
        started = time.perf_counter()
        state, new_programs = initial_state(gp, seed_sequence, evaluator, taught=taught, seeds=seeds)
        state.seconds = time.perf_counter() - started
        _record(state, new_programs, state.seconds, checkpoint, on_generation)
    while state.generation < gp.generations and (deadline is None or time.perf_counter() < deadline):
        started = time.perf_counter()
        new_programs = next_generation(state, gp, evaluator, taught=taught)
        elapsed = time.perf_counter() - started
        state.seconds += elapsed
        _record(state, new_programs, elapsed, checkpoint, on_generation)
    return state


def _record(state, new_programs, seconds, checkpoint, on_generation):
    row = generation_stats(state, new_programs, seconds)
    state.stats.append(row)
    if checkpoint is not None:
        save_checkpoint(checkpoint, state)
    if on_generation is not None:
        on_generation(state, row)


def _individual_to_dict(ind: Individual) -> dict:
    return {"program": program_to_dict(ind.program)["trees"], "scores": ind.scores.tolist()}


def _individual_from_dict(data: dict) -> Individual:
    program = program_from_dict({"format": "brainprog-program", "version": 1, "trees": data["program"]}).program
    return Individual(program, np.asarray(data["scores"], dtype=np.float64))


def save_checkpoint(path: Path, state: RunState) -> None:
    """Write the run state atomically (temporary file, fsync, rename)."""
    data = {
        "version": CHECKPOINT_VERSION,
        "generation": state.generation,
        "dynamic_max_depth": state.dynamic_max_depth,
        "rng": state.rng.bit_generator.state,
        "population": [_individual_to_dict(ind) for ind in state.population],
        "best": _individual_to_dict(state.best),
        "stats": state.stats,
        "seconds": state.seconds,
    }
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as handle:
        json.dump(data, handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: Path) -> RunState:
    """Read a checkpoint written by :func:`save_checkpoint`."""
    data = read_json(path, what="checkpoint")
    rng = np.random.default_rng()
    rng.bit_generator.state = data["rng"]
    return RunState(
        generation=data["generation"],
        population=[_individual_from_dict(d) for d in data["population"]],
        rng=rng,
        dynamic_max_depth=data["dynamic_max_depth"],
        best=_individual_from_dict(data["best"]),
        stats=data["stats"],
        seconds=data["seconds"],
    )
