"""Fitness: the F-measure of the proto-object against the object masks, per image.

The :class:`Evaluator` is the single mapping hook of evolution: it scores a batch
of programs on an image stack, serially or with joblib workers (``jobs``), with
the same result whatever the number of workers. Images live in one ``.npy``
file that workers memory-map, so they are never pickled per task.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from joblib import Parallel, delayed

from brainprog import ads
from brainprog.program import Program
from brainprog.program_io import program_from_dict, program_to_dict
from brainprog.stream import ImageTerminals, StreamParams, saliency

WORST = 0.0
"""Fitness of a program whose map is degenerate or that fails on an image."""
NUMERIC_FAILURES = (ValueError, ArithmeticError, cv2.error)
"""Exceptions inside a primitive that give the worst fitness instead of stopping the run."""


class TerminalStore:
    """Per-process cache of :class:`ImageTerminals`, bounded by a byte budget.

    Images are kept in the order first seen until the budget is spent; later ones
    are computed afresh each time (no thrashing), and hits/misses are counted.
    """

    def __init__(self, budget_bytes: int):
        self.budget_bytes = budget_bytes
        self._kept: dict = {}
        self.used_bytes = 0
        self.hits = 0
        self.misses = 0

    def get(self, key, rgb: np.ndarray) -> ImageTerminals:
        found = self._kept.get(key)
        if found is not None:
            self.hits += 1
            return found
        self.misses += 1
        terminals = ImageTerminals(rgb)
        if self.used_bytes + terminals.nbytes() <= self.budget_bytes:
            self._kept[key] = terminals
            self.used_bytes += terminals.nbytes()
        return terminals

    def settle(self, key, terminals: ImageTerminals) -> None:
        """Account for derivatives a kept image grew; drop it if the budget is exceeded."""
        if self._kept.get(key) is terminals:
            self.used_bytes = sum(t.nbytes() for t in self._kept.values())
            if self.used_bytes > self.budget_bytes:
                del self._kept[key]
                self.used_bytes -= terminals.nbytes()


def score_image(program: Program, rgb: np.ndarray, truth: np.ndarray, params: StreamParams,
                terminals: ImageTerminals | None = None) -> float:
    """F-measure of the program's proto-object on one image; WORST if degenerate or failing."""
    terminals = ImageTerminals(rgb) if terminals is None else terminals
    try:
        with np.errstate(all="ignore"):
            sm, _ = saliency(program, terminals, params)
    except NUMERIC_FAILURES:
        return WORST
    if ads.is_degenerate(sm):
        return WORST
    mask, _ = ads.proto_object(sm, truth.shape, params.proto_threshold)
    return ads.f_measure(mask, truth)[0]


@dataclass(frozen=True)
class ImageStack:
    """Training or test images at one resolution, stored as .npy files (memory-mapped by workers)."""

    images_path: Path
    masks_path: Path

    @classmethod
    def write(cls, folder: Path, name: str, images: list, masks: list) -> "ImageStack":
        folder.mkdir(parents=True, exist_ok=True)
        stack = cls(folder / f"{name}_images.npy", folder / f"{name}_masks.npy")
        _atomic_save(stack.images_path, np.stack(images).astype(np.uint8))
        _atomic_save(stack.masks_path, np.stack(masks).astype(bool))
        return stack

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return _open_stack(str(self.images_path), str(self.masks_path))

    def __len__(self) -> int:
        return len(self.arrays()[1])


def _atomic_save(path: Path, array: np.ndarray) -> None:
    tmp = path.with_name(path.stem + ".tmp.npy")
    np.save(tmp, array)
    os.replace(tmp, path)


_OPEN_STACKS: dict = {}
_STORES: dict = {}


def _open_stack(images_path: str, masks_path: str):
    key = (images_path, masks_path)
    if key not in _OPEN_STACKS:
        _OPEN_STACKS[key] = (np.load(images_path, mmap_mode="r"), np.load(masks_path, mmap_mode="r"))
    return _OPEN_STACKS[key]


def _store(budget_bytes: int) -> TerminalStore:
    if budget_bytes not in _STORES:
        _STORES[budget_bytes] = TerminalStore(budget_bytes)
    return _STORES[budget_bytes]


def _score_batch(program_dicts: list, stack: ImageStack, params: StreamParams, budget_bytes: int):
    """Worker task: per-image scores of several programs, plus the cache counters."""
    images, masks = stack.arrays()
    store = _store(budget_bytes)
    hits, misses = store.hits, store.misses
    results = []
    for data in program_dicts:
        program = program_from_dict(data).program
        scores = np.empty(len(masks), np.float64)
        for i in range(len(masks)):
            key = (str(stack.images_path), i)
            terminals = store.get(key, images[i])
            scores[i] = score_image(program, images[i], masks[i], params, terminals)
            store.settle(key, terminals)
        results.append(scores)
    return results, store.hits - hits, store.misses - misses


class Evaluator:
    """Scores programs on an image stack: per-image F-measures, memoised by program."""

    def __init__(self, stack: ImageStack, params: StreamParams, *, jobs: int = 1,
                 cache_bytes: int = 512 * 2**20):
        self.stack = stack
        self.params = params
        self.jobs = max(1, int(jobs))
        self.cache_bytes = cache_bytes
        self._memo: dict[str, np.ndarray] = {}
        self.image_evaluations = 0
        self.cache_hits = 0
        self.cache_misses = 0
        self._pool = Parallel(n_jobs=self.jobs, backend="loky") if self.jobs > 1 else None

    def remember(self, program: Program, scores: np.ndarray) -> None:
        """Record known scores (from a checkpoint) so the program is not run again."""
        self._memo[program.key()] = scores

    def scores(self, programs: list[Program]) -> list[np.ndarray]:
        """Per-image F vectors of ``programs`` (already-seen programs are not re-run)."""
        todo = {}
        for program in programs:
            key = program.key()
            if key not in self._memo and key not in todo:
                todo[key] = program_to_dict(program)
        if todo:
            keys = list(todo)
            batches = [keys[i::self.jobs] for i in range(self.jobs)] if self._pool else [keys]
            batches = [b for b in batches if b]
            tasks = [([todo[k] for k in batch], self.stack, self.params, self.cache_bytes) for batch in batches]
            if self._pool is None:
                outputs = [_score_batch(*task) for task in tasks]
            else:
                outputs = self._pool(delayed(_score_batch)(*task) for task in tasks)
            for batch, (results, hits, misses) in zip(batches, outputs):
                self.cache_hits += hits
                self.cache_misses += misses
                for key, result in zip(batch, results):
                    self._memo[key] = result
            self.image_evaluations += len(keys) * len(self.stack)
        return [self._memo[p.key()] for p in programs]
