"""The brain-programming loop: one evolutionary run, checkpointed after every generation.

State that decides the future (every island's population, random generator state and
dynamic depth limit, the best so far, the Pareto front of a two-objective run, the stop counters) is written to
``checkpoint.json`` after each generation, so ``resume`` continues exactly where a
killed run stopped. Islands evolve apart and only meet through migration; each is a
separate :class:`Island` that could be stepped by its own worker.
"""

from __future__ import annotations

import base64
import binascii
import json
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brainprog.errors import RunDirError
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.selection import best_of, downsampled_cases, nsga2, parent_picker, pareto_front
from brainprog.evolution.settings import GPConfig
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
from brainprog.primitives.catalogue import APPEARANCE, PRIORS
from brainprog.programs.files import load_single_program
from brainprog.programs.json_form import program_from_dict, program_to_dict, tree_from_nested
from brainprog.programs.trees import KIND_NAMES, Program, tree_key
from brainprog.records import read_json
from brainprog.safety import write_atomic

__all__ = [
    "CHECKPOINT_VERSION",
    "STAT_COLUMNS",
    "THRESHOLD_RANGE",
    "THRESHOLD_SPREAD",
    "THRESHOLD_MUTATION_SHARE",
    "THRESHOLD_STEP",
    "FRONT_LIMIT",
    "SMALL_MAX_DEPTH",
    "ITTI_SEED",
    "Individual",
    "Island",
    "RunState",
    "evaluate",
    "offered_terminals",
    "breed",
    "generation_stats",
    "seed_program",
    "initial_programs",
    "initial_state",
    "sampled",
    "settle",
    "next_generation",
    "update_front",
    "migrate",
    "stop_reason",
    "evolve",
    "save_checkpoint",
    "KILL_AFTER",
    "load_checkpoint",
]

CHECKPOINT_VERSION = 3
"""Version 3 writes each individual's scores and metrics as base64 float64 bytes (exact, and cheap to write)."""
STAT_COLUMNS = (
    ["generation", "best", "mean", "median", "new_programs", "dynamic_max_depth", "fitness_distance"]
    + [f"unique_{k}" for k in KIND_NAMES]
    + [f"nodes_{k}" for k in KIND_NAMES]
    + [f"depth_{k}" for k in KIND_NAMES]
    + ["seconds"]
)
THRESHOLD_RANGE = (0.05, 0.95)
"""Bounds of an evolved proto-object threshold."""
THRESHOLD_SPREAD = 0.05
"""An evolved threshold of generation 0 is drawn uniformly within this of the stream's threshold."""
THRESHOLD_MUTATION_SHARE = 0.25
"""With evolved thresholds: the share of mutations that move the threshold instead of a tree."""
THRESHOLD_STEP = 0.05
"""Standard deviation of a threshold mutation."""
FRONT_LIMIT = 40
"""With two objectives: at most this many programs are kept on a run's Pareto front (thinned by crowding)."""
SMALL_MAX_DEPTH = 2
"""Depth limit of the small random programs of ``gp.small_share``."""
ITTI_SEED = {
    "EVO_O": ["add", ["abs", "Dx_Iv"], ["abs", "Dy_Iv"]],
    "EVO_C": ["add", "rgopon", "byopon"],
    "EVO_S": "Iv",
    "EFI": ["add", ["add", "CM_I", "CM_O"], "CM_C"],
}
"""The Itti-Koch baseline as closely as the primitive sets allow: gradient energy for the Gabor
bank, summed opponencies, SM = CM_I + CM_O + CM_C."""


@dataclass
class Individual:
    program: Program
    scores: np.ndarray
    """Per-image fitness (what selection sees)."""
    metrics: np.ndarray | None = None
    """Per-image (F, peak inside, centroid inside), images x 3."""
    threshold: float | None = None
    """The evolved proto-object threshold (None: the stream's)."""
    ms: float | None = None
    """Predicted milliseconds per frame (with two objectives; else None)."""

    @property
    def fitness(self) -> float:
        return float(self.scores.mean()) if self.scores.size else 0.0

    def rank_key(self):
        """Higher is better: fitness first, then fewer nodes (lexicographic parsimony)."""
        return (self.fitness, -size(self.program))


@dataclass
class Island:
    """One sub-population with its own generator and dynamic depth limit."""

    population: list
    rng: np.random.Generator
    dynamic_max_depth: int
    best: Individual
    """Best so far, scored on every image."""
    cases: np.ndarray | None = None
    """With down-sampled lexicase: the images this generation's population is scored on (else all)."""


@dataclass
class RunState:
    generation: int
    islands: list
    best: Individual
    stats: list = field(default_factory=list)
    seconds: float = 0.0
    improved_at: int = 0
    """Last generation that raised the best fitness (for ``gp.stall_generations``)."""
    stopped: str | None = None
    """Why evolution ended before ``gp.generations``: 'stall' or 'budget'."""
    front: list = field(default_factory=list)
    """With two objectives: the non-dominated programs (training F, ms) of every generation so far, fastest first."""

    @property
    def population(self) -> list:
        return [ind for island in self.islands for ind in island.population]

    @property
    def rng(self) -> np.random.Generator:
        return self.islands[0].rng

    @property
    def dynamic_max_depth(self) -> int:
        return max(island.dynamic_max_depth for island in self.islands)


def evaluate(evaluator: Evaluator, programs: list, thresholds: list, images=None) -> list:
    """Individuals of ``programs`` with their fitness vectors and metrics (on ``images``, default all), and
    their predicted milliseconds when the evaluator has a cost model."""
    metrics = evaluator.metrics(programs, thresholds, images)
    model = evaluator.cost_model
    return [
        Individual(p, evaluator.fitness(m), m, t, None if model is None else model.predict(p))
        for p, m, t in zip(programs, metrics, thresholds)
    ]


def offered_terminals(gp: GPConfig, *, taught: bool) -> tuple[str, ...]:
    """The optional terminals a run offers: ``Iap`` when ``taught``, the centre prior ``CP`` if ``gp.centre_prior``."""
    return (tuple(APPEARANCE) if taught else ()) + (tuple(PRIORS) if gp.centre_prior else ())


def breed(island: Island, gp: GPConfig, count: int, *, offered=()) -> list:
    """``count`` offspring as (program, threshold, parent replaced if the depth limit is broken).

    ``offered``: the optional terminals mutations may also draw (see :func:`offered_terminals`).
    """
    rng, population, dynamic_depth = island.rng, island.population, island.dynamic_max_depth
    pick = parent_picker(population, rng, gp, 2 * -(-count // 2))
    offspring = []
    while len(offspring) < count:
        mother, father = pick(), pick()
        a, b = copy_program(mother.program), copy_program(father.program)
        ta, tb = mother.threshold, father.threshold
        if rng.random() < gp.crossover_rate:
            if rng.random() < gp.chromosome_crossover_share:
                a, b = crossover_chromosome(a, b, rng)
                ta, tb = tb, ta  # a cut always swaps the EFIs, and the threshold is the EFI's constant
            else:
                a, b = crossover_subtree(a, b, rng)
        children = []
        for child, threshold in ((a, ta), (b, tb)):
            if rng.random() < gp.mutation_rate:
                if gp.evolve_threshold and rng.random() < THRESHOLD_MUTATION_SHARE:
                    threshold = _clip_threshold(threshold + rng.normal(0.0, THRESHOLD_STEP))
                else:
                    draw = rng.random()
                    if draw < gp.whole_tree_mutation_share:
                        child = mutate_tree(
                            child, rng, gp.init_min_depth, min(gp.init_max_depth, dynamic_depth), offered=offered
                        )
                    elif draw < gp.whole_tree_mutation_share + gp.point_mutation_share:
                        child = mutate_point(child, rng, offered=offered)
                    else:
                        child = mutate_subtree(child, rng, gp.subtree_mutation_depth, offered=offered)
            children.append((child, threshold))
        offspring.extend((c, t, parent) for (c, t), parent in zip(children, (mother, father)))
    return offspring[:count]


def _clip_threshold(value: float) -> float:
    return round(float(np.clip(value, *THRESHOLD_RANGE)), 2)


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


def seed_program(name: str) -> Program:
    """A seed of ``gp.seed_programs``: 'itti' (:data:`ITTI_SEED`) or a program file's program."""
    if name == "itti":
        return Program([tree_from_nested(ITTI_SEED[kind], kind) for kind in KIND_NAMES])
    return load_single_program(Path(name), use="to seed evolution with").program


def initial_programs(gp: GPConfig, rng, *, offered=(), warm: tuple[Program, ...] = ()) -> list:
    """Generation 0 of one island: ``warm`` programs (a warm start, given as they are), seeds and their
    point mutants, small random programs, ramped programs."""
    programs = [copy_program(p) for p in warm[: gp.population]]
    seeds = [seed_program(name) for name in gp.seed_programs]
    n_seeded = min(int(round(gp.seed_share * gp.population)) if seeds else 0, gp.population - len(programs))
    n_small = int(round(gp.small_share * gp.population))
    for i in range(n_seeded):
        program = seeds[i % len(seeds)]
        programs.append(program if i < len(seeds) else mutate_point(program, rng))
    small = min(n_small, gp.population - len(programs))
    programs += [random_program(rng, 0, SMALL_MAX_DEPTH, offered=offered) for _ in range(small)]
    rest = gp.population - len(programs)
    programs += [random_program(rng, gp.init_min_depth, gp.init_max_depth, offered=offered) for _ in range(rest)]
    return programs


def initial_state(
    gp: GPConfig,
    seed_sequence: np.random.SeedSequence,
    evaluator: Evaluator,
    *,
    offered=(),
    warm: tuple[Program, ...] = (),
) -> tuple[RunState, int]:
    """Generation 0 of every island, scored in one batch; also how many distinct programs it holds."""
    if gp.islands == 1:
        rngs = [np.random.default_rng(seed_sequence)]
    else:
        rngs = [np.random.default_rng(child) for child in seed_sequence.spawn(gp.islands)]
    batches, thresholds = [], []
    base = evaluator.params.proto_threshold
    for rng in rngs:
        batches.append(initial_programs(gp, rng, offered=offered, warm=warm))
        seeded = int(round(gp.seed_share * gp.population)) if gp.seed_programs else 0
        thresholds.append(
            [
                (base if i < seeded else _clip_threshold(rng.uniform(base - THRESHOLD_SPREAD, base + THRESHOLD_SPREAD)))
                if gp.evolve_threshold
                else None
                for i in range(gp.population)
            ]
        )
    if sampled(gp):
        islands = []
        for rng, programs, cuts in zip(rngs, batches, thresholds):
            cases = downsampled_cases(rng, len(evaluator.stack), gp.lexicase_sample)
            population = evaluate(evaluator, programs, cuts, cases)
            islands.append(Island(population, rng, gp.dynamic_max_depth, population[0], cases))
            settle(islands[-1], evaluator, gp, first=True)
    else:
        everything = evaluate(evaluator, sum(batches, []), sum(thresholds, []))
        islands = []
        for i, rng in enumerate(rngs):
            population = everything[i * gp.population : (i + 1) * gp.population]
            islands.append(Island(population, rng, gp.dynamic_max_depth, best_of(population)))
    state = RunState(0, islands, best_of([island.best for island in islands]))
    update_front(state, gp)
    return state, len({p.key() for programs in batches for p in programs})


def sampled(gp: GPConfig) -> bool:
    """Whether populations are scored on a fresh sample of the images each generation (down-sampled lexicase)."""
    return gp.selection == "downsampled_lexicase"


def settle(island: Island, evaluator: Evaluator, gp: GPConfig, *, first: bool = False) -> None:
    """Bring the island's best up to date after its population changed.

    Down-sampled: the population is (re-)scored on the island's cases, and only its leader
    on those is scored on every image and may become the best (``first``: it is the best).
    """
    if not sampled(gp):
        island.best = best_of([island.best] + island.population)
        return
    population = island.population
    island.population = evaluate(
        evaluator, [i.program for i in population], [i.threshold for i in population], island.cases
    )
    leader = best_of(island.population)
    full = evaluate(evaluator, [leader.program], [leader.threshold])[0]
    island.best = full if first else best_of([island.best, full])


def next_generation(state: RunState, gp: GPConfig, evaluator: Evaluator, *, offered=()) -> int:
    """Advance ``state`` by one generation (every island, then migration); return how many offspring are new."""
    count = gp.population if gp.multi_objective else gp.population - gp.elitism
    bred = [breed(island, gp, count, offered=offered) for island in state.islands]
    new_programs = 0
    for island, offspring in zip(state.islands, bred):
        parent_keys = {ind.program.key() for ind in island.population}
        new_programs += len({child.key() for child, _, _ in offspring} - parent_keys)
    if sampled(gp):
        scored = []
        for island, offspring in zip(state.islands, bred):
            island.cases = downsampled_cases(island.rng, len(evaluator.stack), gp.lexicase_sample)
            scored += evaluate(evaluator, [c for c, _, _ in offspring], [t for _, t, _ in offspring], island.cases)
        scored = iter(scored)
    else:
        flat = [item for offspring in bred for item in offspring]
        scored = iter(evaluate(evaluator, [c for c, _, _ in flat], [t for _, t, _ in flat]))
    for island, offspring in zip(state.islands, bred):
        ranked = sorted(island.population, key=Individual.rank_key, reverse=True)
        children = []
        for child, _, parent in offspring:
            candidate = next(scored)
            depth = max(heights(child))
            if depth > island.dynamic_max_depth:
                if depth <= gp.max_depth and candidate.rank_key() > island.best.rank_key():
                    island.dynamic_max_depth = depth
                else:
                    candidate = parent
            children.append(candidate)
        if gp.multi_objective:
            island.population = nsga2(island.population + children, gp.population)
        else:
            island.population = ranked[: gp.elitism] + children
        settle(island, evaluator, gp)
    state.generation += 1
    if len(state.islands) > 1 and gp.migrants and state.generation % gp.migration_interval == 0:
        migrate(state.islands, gp.migrants)
        for island in state.islands:
            settle(island, evaluator, gp)
    previous = state.best.fitness
    state.best = best_of([state.best] + [island.best for island in state.islands])
    if state.best.fitness > previous:
        state.improved_at = state.generation
    update_front(state, gp)
    return new_programs


def update_front(state: RunState, gp: GPConfig) -> None:
    """With two objectives: merge the population into the run's Pareto front (see :data:`FRONT_LIMIT`)."""
    if gp.multi_objective:
        state.front = pareto_front(state.front + state.population, limit=FRONT_LIMIT)


def migrate(islands: list, migrants: int) -> None:
    """Ring migration: the ``migrants`` best of island i replace the worst of island i + 1.

    A migrant deeper than the receiving island's dynamic depth limit stays home: the limit of an
    island rises only with a new best of its own.
    """
    leaving = [sorted(i.population, key=Individual.rank_key, reverse=True)[:migrants] for i in islands]
    for index, island in enumerate(islands):
        arriving = [m for m in leaving[index - 1] if max(heights(m.program)) <= island.dynamic_max_depth]
        kept = sorted(island.population, key=Individual.rank_key, reverse=True)[
            : len(island.population) - len(arriving)
        ]
        island.population = kept + arriving


def stop_reason(state: RunState, gp: GPConfig) -> str | None:
    """'stall' or 'budget' when ``gp.stall_generations`` or ``gp.budget_seconds`` ends the run, else None."""
    if gp.stall_generations and state.generation - state.improved_at >= gp.stall_generations:
        return "stall"
    if gp.budget_seconds and state.seconds >= gp.budget_seconds:
        return "budget"
    return None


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
    made_with: dict | None = None,
) -> RunState:
    """Run (or resume) one evolution; ``on_generation(state, row)`` is called after each generation.

    ``taught`` offers the taught terminals (``Iap``; the evaluator's images must carry an
    appearance map), as ``gp.centre_prior`` offers ``CP``; ``seeds`` warm-start generation 0, and ``deadline`` (a
    :func:`time.perf_counter` value) stops after the first generation that ends past it. With two
    objectives (``gp.objectives``) the evaluator needs a cost model. ``made_with`` (what the run was
    made with: config, seed, data) is written into every checkpoint, and a checkpoint resumed must hold it.
    """
    if gp.multi_objective and evaluator.cost_model is None:
        raise ValueError('gp.objectives ["f", "ms"] needs an evaluator with a cost model')
    offered = offered_terminals(gp, taught=taught)
    state = load_checkpoint(checkpoint, made_with) if resume and checkpoint and checkpoint.exists() else None
    if state is not None:
        for island in state.islands:
            for ind in island.population:
                evaluator.remember(ind.program, ind.metrics, ind.threshold, island.cases)
            evaluator.remember(island.best.program, island.best.metrics, island.best.threshold)
        evaluator.remember(state.best.program, state.best.metrics, state.best.threshold)
        for ind in state.front:
            evaluator.remember(ind.program, ind.metrics, ind.threshold)
    else:
        started = time.perf_counter()
        state, new_programs = initial_state(gp, seed_sequence, evaluator, offered=offered, warm=seeds)
        state.seconds = time.perf_counter() - started
        _record(state, new_programs, state.seconds, checkpoint, on_generation, made_with)
    while state.generation < gp.generations and state.stopped is None:
        if deadline is not None and time.perf_counter() >= deadline:
            state.stopped = "budget"
            break
        started = time.perf_counter()
        new_programs = next_generation(state, gp, evaluator, offered=offered)
        elapsed = time.perf_counter() - started
        state.seconds += elapsed
        state.stopped = stop_reason(state, gp) if state.generation < gp.generations else None
        _record(state, new_programs, elapsed, checkpoint, on_generation, made_with)
    return state


def _record(state, new_programs, seconds, checkpoint, on_generation, made_with):
    row = generation_stats(state, new_programs, seconds)
    state.stats.append(row)
    if checkpoint is not None:
        save_checkpoint(checkpoint, state, made_with)
    if on_generation is not None:
        on_generation(state, row)


def _individual_to_dict(ind: Individual) -> dict:
    return {
        "program": program_to_dict(ind.program)["trees"],
        "scores": _array_text(ind.scores),
        "metrics": _array_text(ind.metrics),
        "threshold": ind.threshold,
        "ms": ind.ms,
    }


def _individual_from_dict(data: dict) -> Individual:
    program = program_from_dict({"format": "brainprog-program", "version": 1, "trees": data["program"]}).program
    scores = _text_array(data["scores"])
    metrics = _text_array(data["metrics"]).reshape(len(scores), -1)
    return Individual(program, scores, metrics, data["threshold"], data.get("ms"))


def _array_text(values: np.ndarray) -> str:
    """A float array as base64 of its little-endian float64 bytes: exact, and far cheaper to encode than a list."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f8").tobytes()).decode("ascii")


def _text_array(text: str) -> np.ndarray:
    """The flat float64 array of :func:`_array_text`."""
    return np.frombuffer(base64.b64decode(text, validate=True), dtype="<f8").astype(np.float64)


def save_checkpoint(path: Path, state: RunState, made_with: dict | None = None) -> None:
    """Write the run state (and ``made_with``) atomically (:func:`~brainprog.safety.write_atomic`, flushed)."""
    data = {
        "version": CHECKPOINT_VERSION,
        "made_with": made_with,
        "generation": state.generation,
        "islands": [
            {
                "rng": island.rng.bit_generator.state,
                "dynamic_max_depth": island.dynamic_max_depth,
                "population": [_individual_to_dict(ind) for ind in island.population],
                "best": _individual_to_dict(island.best),
                "cases": None if island.cases is None else island.cases.tolist(),
            }
            for island in state.islands
        ],
        "best": _individual_to_dict(state.best),
        "stats": state.stats,
        "seconds": state.seconds,
        "improved_at": state.improved_at,
        "stopped": state.stopped,
        "front": [_individual_to_dict(ind) for ind in state.front],
    }
    write_atomic(path, json.dumps(data), fsync=True)  # one string: json.dump would take the pure-Python encoder
    _kill_point()


KILL_AFTER = "BRAINPROG_TEST_KILL_AFTER"
_checkpoints_written = 0


def _kill_point() -> None:
    """SIGKILL this process right after its Nth checkpoint when ``BRAINPROG_TEST_KILL_AFTER="checkpoint:N"``.

    A test hook, off unless the variable is set: the resume tests kill a run at this named point, so an
    idle and a loaded machine give the same test. The count is of the checkpoints this process wrote.
    """
    global _checkpoints_written
    _checkpoints_written += 1
    if os.environ.get(KILL_AFTER) == f"checkpoint:{_checkpoints_written}":
        os.kill(os.getpid(), signal.SIGKILL)


def load_checkpoint(path: Path, made_with: dict | None = None) -> RunState:
    """Read a checkpoint written by :func:`save_checkpoint` (this version only; anything else is one RunDirError).

    A ``made_with`` given must be the one the checkpoint was written with (the same config, seed and data).
    """
    data = read_json(path, what="checkpoint")
    if data.get("version") != CHECKPOINT_VERSION:
        raise RunDirError(
            f"{path}: checkpoint version {data.get('version')}, this brainprog reads {CHECKPOINT_VERSION}; finish "
            "the run with the brainprog that wrote it, or delete the checkpoint to start the run again"
        )
    if made_with is not None and data.get("made_with") != made_with:
        raise RunDirError(
            f"{path}: a checkpoint made with another config, seed or data than this resume; resuming would mix two "
            "experiments: resume with the config, seed and data it was made with, or use another --out"
        )
    try:
        return _state_from_dict(data)
    except (KeyError, IndexError, TypeError, ValueError) as exc:  # binascii.Error is a ValueError
        reason = "an array is not base64" if isinstance(exc, binascii.Error) else "a field is missing or malformed"
        raise RunDirError(f"{path}: unreadable checkpoint ({reason}); delete it to start the run again") from None


def _state_from_dict(data: dict) -> RunState:
    islands = []
    for item in data["islands"]:
        rng = np.random.default_rng()
        rng.bit_generator.state = item["rng"]
        population = [_individual_from_dict(d) for d in item["population"]]
        cases = None if item["cases"] is None else np.asarray(item["cases"], dtype=np.intp)
        islands.append(Island(population, rng, item["dynamic_max_depth"], _individual_from_dict(item["best"]), cases))
    return RunState(
        generation=data["generation"],
        islands=islands,
        best=_individual_from_dict(data["best"]),
        stats=data["stats"],
        seconds=data["seconds"],
        improved_at=data["improved_at"],
        stopped=data["stopped"],
        front=[_individual_from_dict(d) for d in data.get("front", [])],
    )
