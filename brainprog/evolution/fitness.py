"""Fitness: the F-measure of the proto-object against the object mask, per image and per shard."""

from __future__ import annotations

import cv2
import numpy as np

from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals, StreamParams, saliency
from brainprog.evolution.caches import ImageMemo, process_caches
from brainprog.evolution.stacks import ImageStack
from brainprog.metrics import f_measure
from brainprog.programs.trees import Program

WORST = 0.0
"""Fitness of a program whose map is degenerate or that fails on an image."""
NUMERIC_FAILURES = (ValueError, ArithmeticError, cv2.error)
"""Exceptions inside a primitive that give the worst fitness instead of stopping the run."""


def image_scores(
    program: Program,
    rgb: np.ndarray,
    truth: np.ndarray,
    params: StreamParams,
    terminals: ImageTerminals | None = None,
    memo=None,
) -> tuple[float, float, float]:
    """(F, precision, recall) of the program's proto-object on one image; all WORST if the map
    is degenerate or a primitive fails.

    ``terminals`` and ``memo`` (see :func:`brainprog.ads.saliency.saliency`) may carry what
    other programs computed on the same image; the scores are the same either way.
    """
    terminals = ImageTerminals(rgb) if terminals is None else terminals
    try:
        with np.errstate(all="ignore"):
            sm, _ = saliency(program, terminals, params, memo=memo)
    except NUMERIC_FAILURES:
        return WORST, WORST, WORST
    if skeleton.is_degenerate(sm):
        return WORST, WORST, WORST
    mask, _ = skeleton.proto_object(sm, truth.shape, params.proto_threshold)
    return f_measure(mask, truth)


def score_image(
    program: Program,
    rgb: np.ndarray,
    truth: np.ndarray,
    params: StreamParams,
    terminals: ImageTerminals | None = None,
    memo=None,
) -> float:
    """The fitness of a program on one image: the F of :func:`image_scores`."""
    return image_scores(program, rgb, truth, params, terminals, memo)[0]


def score_shard(
    programs: list, stack: ImageStack, params: StreamParams, start: int, stop: int, budgets: tuple[int, int]
) -> tuple[np.ndarray, dict]:
    """Scores (programs x images start..stop) of one process's shard, plus its cache counters."""
    images, masks = stack.arrays()
    appearance = stack.appearance()
    identity = stack.identity()
    terminal_cache, map_cache = process_caches(*budgets)
    terminal_cache.new_round()
    map_cache.new_round()
    before = (terminal_cache.hits, terminal_cache.misses, map_cache.hits, map_cache.misses)
    lookups = [0, 0]
    scores = np.empty((len(programs), stop - start), np.float64)
    for column, index in enumerate(range(start, stop)):
        image_key = (identity, index)
        terminals = terminal_cache.get(image_key)
        if terminals is None:
            terminals = ImageTerminals(images[index], appearance=None if appearance is None else appearance[index])
        hits, misses = terminals.hits, terminals.misses
        memo = ImageMemo(map_cache, (image_key, params))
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
