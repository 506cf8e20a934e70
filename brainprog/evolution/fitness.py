"""Fitness: the F-measure of the proto-object against the object masks, per image.

The :class:`Evaluator` is the single mapping hook of evolution: it scores a batch
of programs on an image stack, serially or with worker processes (``jobs``), with
the same result whatever the number of workers. Images live in one ``.npy`` file
that every process memory-maps, so they are never pickled per task. Each process
always gets the same shard of the images, so its per-image caches stay warm:

* the colour terminals and their derivatives of each image (:class:`ImageTerminals`),
* the conspicuity maps of visual-map trees and their EFI derivatives, by tree key,
  for a whole run (offspring share most trees with their parents),

both under byte budgets, with hits and misses counted. Programs already scored, or
differing from one already scored only in trees their EFI does not read, are not run.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import traceback
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from joblib.externals.loky.backend.context import get_context

from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals, StreamParams, effective_key, saliency
from brainprog.programs.files import program_from_dict, program_to_dict
from brainprog.programs.trees import Program

WORST = 0.0
"""Fitness of a program whose map is degenerate or that fails on an image."""
NUMERIC_FAILURES = (ValueError, ArithmeticError, cv2.error)
"""Exceptions inside a primitive that give the worst fitness instead of stopping the run."""


class BudgetCache:
    """Values under a byte budget; the least recently used go first, but never one used this round.

    A round is one batch of programs. When everything kept was used in the current
    round, a new value is simply not kept, so a working set larger than the budget
    keeps a stable part of itself instead of thrashing.
    """

    def __init__(self, budget_bytes: int):
        self.budget_bytes = budget_bytes
        self._entries: OrderedDict = OrderedDict()
        self.used_bytes = 0
        self.round = 0
        self.hits = 0
        self.misses = 0

    def new_round(self) -> None:
        self.round += 1

    def get(self, key):
        entry = self._entries.get(key)
        if entry is None:
            self.misses += 1
            return None
        self.hits += 1
        entry[2] = self.round
        self._entries.move_to_end(key)
        return entry[0]

    def put(self, key, value, nbytes: int) -> bool:
        """Keep ``value`` if room can be made for it; True if kept."""
        self.discard(key)
        if nbytes > self.budget_bytes or not self._make_room(nbytes):
            return False
        self._entries[key] = [value, nbytes, self.round]
        self.used_bytes += nbytes
        return True

    def discard(self, key) -> None:
        entry = self._entries.pop(key, None)
        if entry is not None:
            self.used_bytes -= entry[1]

    def _make_room(self, nbytes: int) -> bool:
        while self.used_bytes + nbytes > self.budget_bytes:
            if not self._entries:
                return False
            oldest, entry = next(iter(self._entries.items()))
            if entry[2] == self.round:
                return False
            self.discard(oldest)
        return True


class _ImageMemo:
    """One image's view of the process's map cache: the ``memo`` given to :func:`stream.saliency`."""

    __slots__ = ("cache", "prefix")

    def __init__(self, cache: BudgetCache, prefix):
        self.cache = cache
        self.prefix = prefix

    def get(self, key):
        return self.cache.get((self.prefix, key))

    def __setitem__(self, key, value: np.ndarray) -> None:
        value.flags.writeable = False
        self.cache.put((self.prefix, key), value, value.nbytes)


def score_image(
    program: Program,
    rgb: np.ndarray,
    truth: np.ndarray,
    params: StreamParams,
    terminals: ImageTerminals | None = None,
    memo=None,
) -> float:
    """F-measure of the program's proto-object on one image; WORST if degenerate or failing.

    ``terminals`` and ``memo`` (see :func:`brainprog.stream.saliency`) may carry what
    other programs computed on the same image; the score is the same either way.
    """
    terminals = ImageTerminals(rgb) if terminals is None else terminals
    try:
        with np.errstate(all="ignore"):
            sm, _ = saliency(program, terminals, params, memo=memo)
    except NUMERIC_FAILURES:
        return WORST
    if skeleton.is_degenerate(sm):
        return WORST
    mask, _ = skeleton.proto_object(sm, truth.shape, params.proto_threshold)
    return skeleton.f_measure(mask, truth)[0]


@dataclass(frozen=True)
class ImageStack:
    """Training or test images at one resolution, stored as .npy files (memory-mapped by workers)."""

    images_path: Path
    masks_path: Path

    @classmethod
    def write(cls, folder: Path, name: str, images: list, masks: list) -> ImageStack:
        folder.mkdir(parents=True, exist_ok=True)
        stack = cls(folder / f"{name}_images.npy", folder / f"{name}_masks.npy")
        _atomic_save(stack.images_path, np.stack(images).astype(np.uint8))
        _atomic_save(stack.masks_path, np.stack(masks).astype(bool))
        return stack

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return _open_stack(self.identity(), str(self.masks_path))

    def identity(self) -> tuple:
        """Path, inode and modification time of the images file (a rewritten stack is a new one)."""
        status = os.stat(self.images_path)
        return str(self.images_path), status.st_ino, status.st_mtime_ns

    def __len__(self) -> int:
        return len(self.arrays()[1])


def _atomic_save(path: Path, array: np.ndarray) -> None:
    tmp = path.with_name(path.stem + ".tmp.npy")
    np.save(tmp, array)
    os.replace(tmp, path)


_OPEN_STACKS: dict = {}
_CACHES: dict = {}


def _open_stack(identity: tuple, masks_path: str):
    key = (identity, masks_path)
    if key not in _OPEN_STACKS:
        _OPEN_STACKS[key] = (np.load(identity[0], mmap_mode="r"), np.load(masks_path, mmap_mode="r"))
    return _OPEN_STACKS[key]


def _caches(terminal_bytes: int, map_bytes: int) -> tuple[BudgetCache, BudgetCache]:
    """This process's terminal and map caches for these budgets (kept for the process's life)."""
    key = (terminal_bytes, map_bytes)
    if key not in _CACHES:
        _CACHES[key] = (BudgetCache(terminal_bytes), BudgetCache(map_bytes))
    return _CACHES[key]


def _score_shard(
    programs: list, stack: ImageStack, params: StreamParams, start: int, stop: int, budgets: tuple[int, int]
) -> tuple[np.ndarray, dict]:
    """Scores (programs x images start..stop) of one process's shard, plus its cache counters."""
    images, masks = stack.arrays()
    identity = stack.identity()
    terminal_cache, map_cache = _caches(*budgets)
    terminal_cache.new_round()
    map_cache.new_round()
    before = (terminal_cache.hits, terminal_cache.misses, map_cache.hits, map_cache.misses)
    lookups = [0, 0]
    scores = np.empty((len(programs), stop - start), np.float64)
    for column, index in enumerate(range(start, stop)):
        image_key = (identity, index)
        terminals = terminal_cache.get(image_key)
        if terminals is None:
            terminals = ImageTerminals(images[index])
        hits, misses = terminals.hits, terminals.misses
        memo = _ImageMemo(map_cache, (image_key, params))
        for row, program in enumerate(programs):
            scores[row, column] = score_image(program, images[index], masks[index], params, terminals, memo)
        lookups[0] += terminals.hits - hits
        lookups[1] += terminals.misses - misses
        if terminals.nbytes():
            terminal_cache.put(image_key, terminals, terminals.nbytes())
    counts = {
        "terminal_hits": lookups[0],
        "terminal_misses": lookups[1],
        "image_hits": terminal_cache.hits - before[0],
        "image_misses": terminal_cache.misses - before[1],
        "map_hits": map_cache.hits - before[2],
        "map_misses": map_cache.misses - before[3],
    }
    return scores, counts


def _worker_main(connection) -> None:
    """Loop of an evaluation process: score the shards it is sent until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    cv2.setNumThreads(1)
    while True:
        try:
            task = connection.recv()
        except EOFError:
            return
        if task is None:
            return
        dicts, *rest = task
        try:
            reply = ("ok", _score_shard([program_from_dict(d).program for d in dicts], *rest))
        except Exception:  # noqa: BLE001 - sent to the parent, which raises it
            reply = ("error", traceback.format_exc())
        try:
            connection.send(reply)
        except (BrokenPipeError, ConnectionResetError):
            return


class _Workers:
    """Evaluation processes; worker k always gets shard k + 1 of a stack (shard 0 is the caller's)."""

    def __init__(self, count: int):
        context = get_context("loky")  # a fresh interpreter that does not re-run the caller's __main__
        self.processes, self.connections = [], []
        for _ in range(count):
            mine, theirs = context.Pipe()
            process = context.Process(target=_worker_main, args=(theirs,), daemon=True, name="brainprog-evaluator")
            process.start()
            theirs.close()
            self.processes.append(process)
            self.connections.append(mine)

    def send(self, tasks: list) -> None:
        for process, connection, task in zip(self.processes, self.connections, tasks):
            try:
                connection.send(task)
            except (BrokenPipeError, ConnectionResetError):
                raise RuntimeError(self._death(process)) from None

    def receive(self, count: int) -> list:
        """The replies of the first ``count`` workers (all are read before any error is raised)."""
        replies = []
        for process, connection in zip(self.processes[:count], self.connections):
            try:
                replies.append(connection.recv())
            except (EOFError, ConnectionResetError):
                replies.append(("error", self._death(process)))
        for reply in replies:
            if reply[0] != "ok":
                raise RuntimeError(f"evaluation worker failed:\n{reply[1]}")
        return [reply[1] for reply in replies]

    @staticmethod
    def _death(process) -> str:
        process.join(1.0)
        return f"evaluation worker {process.pid} died (exit code {process.exitcode})"

    def close(self) -> None:
        for connection in self.connections:
            with contextlib.suppress(OSError):  # a worker that died has closed its end
                connection.send(None)
            connection.close()
        for process in self.processes:
            process.join(2.0)
            if process.is_alive():
                process.terminate()


_WORKERS: dict[int, _Workers] = {}


def _workers(count: int) -> _Workers:
    """A started pool of ``count`` processes, shared by every Evaluator of this process."""
    if count not in _WORKERS:
        _WORKERS[count] = _Workers(count)
    return _WORKERS[count]


def _drop_workers(count: int) -> None:
    pool = _WORKERS.pop(count, None)
    if pool is not None:
        pool.close()


@atexit.register
def _close_all_workers() -> None:
    for count in list(_WORKERS):
        _drop_workers(count)


class Evaluator:
    """Scores programs on an image stack: per-image F-measures, memoised by program.

    ``jobs`` processes (the caller and ``jobs - 1`` workers) each score every program on
    one contiguous shard of the images. ``cache_bytes`` and ``map_cache_bytes`` are the
    budgets of all processes together for the terminal and conspicuity-map caches.
    """

    def __init__(
        self,
        stack: ImageStack,
        params: StreamParams,
        *,
        jobs: int = 1,
        cache_bytes: int = 512 * 2**20,
        map_cache_bytes: int = 256 * 2**20,
    ):
        self.stack = stack
        self.params = params
        self.jobs = max(1, min(int(jobs), len(stack)))
        self.cache_bytes = cache_bytes
        self.map_cache_bytes = map_cache_bytes
        self._memo: dict[str, np.ndarray] = {}
        self._effective: dict[str, np.ndarray] = {}
        self.image_evaluations = 0
        self.counts = dict.fromkeys(
            (
                "programs",
                "memo_hits",
                "effective_hits",
                "terminal_hits",
                "terminal_misses",
                "image_hits",
                "image_misses",
                "map_hits",
                "map_misses",
            ),
            0,
        )

    def cache_stats(self) -> dict:
        """Counters of every cache, with hit rates (for a run's summary)."""
        c = self.counts

        def rate(hits, misses):
            return round(hits / (hits + misses), 4) if hits + misses else None

        return {
            "programs": c["programs"],
            "program_memo_hits": c["memo_hits"],
            "same_used_trees_hits": c["effective_hits"],
            "image_evaluations": self.image_evaluations,
            "terminals": {
                "hits": c["terminal_hits"],
                "misses": c["terminal_misses"],
                "hit_rate": rate(c["terminal_hits"], c["terminal_misses"]),
            },
            "images_kept": {
                "hits": c["image_hits"],
                "misses": c["image_misses"],
                "hit_rate": rate(c["image_hits"], c["image_misses"]),
            },
            "conspicuity_maps": {
                "hits": c["map_hits"],
                "misses": c["map_misses"],
                "hit_rate": rate(c["map_hits"], c["map_misses"]),
            },
        }

    def remember(self, program: Program, scores: np.ndarray) -> None:
        """Record known scores (from a checkpoint) so the program is not run again."""
        self._memo[program.key()] = scores
        self._effective[effective_key(program)] = scores

    def scores(self, programs: list[Program]) -> list[np.ndarray]:
        """Per-image F vectors of ``programs`` (already-seen programs are not re-run)."""
        keys = [program.key() for program in programs]
        todo: dict[str, Program] = {}
        waiting = {}
        for key, program in zip(keys, programs):
            self.counts["programs"] += 1
            if key in self._memo or key in waiting:
                self.counts["memo_hits"] += 1
                continue
            effective = effective_key(program)
            if effective in self._effective or effective in todo:
                self.counts["effective_hits"] += 1
            else:
                todo[effective] = program
            waiting[key] = effective
        if todo:
            for effective, result in zip(todo, self._run(list(todo.values()))):
                self._effective[effective] = result
            self.image_evaluations += len(todo) * len(self.stack)
        for key, effective in waiting.items():
            self._memo[key] = self._effective[effective]
        return [self._memo[key] for key in keys]

    def _run(self, programs: list[Program]) -> list[np.ndarray]:
        bounds = np.linspace(0, len(self.stack), self.jobs + 1).astype(int)
        budgets = (self.cache_bytes // self.jobs, self.map_cache_bytes // self.jobs)
        shards = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        workers = _workers(self.jobs - 1) if self.jobs > 1 else None
        try:
            if workers is not None:
                dicts = [program_to_dict(p) for p in programs]
                workers.send([(dicts, self.stack, self.params, *shard, budgets) for shard in shards[1:]])
            outputs = [_score_shard(programs, self.stack, self.params, *shards[0], budgets)]
            if workers is not None:
                outputs += workers.receive(len(shards) - 1)
        except BaseException:
            if workers is not None:
                _drop_workers(self.jobs - 1)
            raise
        for _, counts in outputs:
            for name, value in counts.items():
                self.counts[name] += value
        table = np.concatenate([scores for scores, _ in outputs], axis=1)
        return list(table)
