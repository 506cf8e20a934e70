"""Fitness: the F-measure of the proto-object against the object mask, per image and per shard."""

from __future__ import annotations

import contextlib
import threading

import cv2
import numpy as np

from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals, StreamParams, saliency
from brainprog.datasets.videos import mask_centroid
from brainprog.evolution.caches import ImageMemo, process_caches
from brainprog.evolution.stacks import ImageStack, ShardStack
from brainprog.metrics import f_from_counts, f_measure
from brainprog.programs.trees import Program

WORST = 0.0
"""Fitness of a program whose map is degenerate or that fails on an image."""
NUMERIC_FAILURES = (ValueError, ArithmeticError, cv2.error)
"""Exceptions inside a primitive that give the worst fitness instead of stopping the run."""


METRICS = ("f", "peak_inside", "centroid_inside")
"""What is measured per image: F-measure, |SM| peak inside the object (0/1), proto-object centroid inside (0/1)."""
WORST_METRICS = (WORST, 0.0, 0.0)
_PROCESS_CACHES_LOCK = threading.Lock()


def _proto_region(program, rgb, params, terminals, memo, threshold):
    """:func:`~brainprog.ads.skeleton.proto_region` of ``program`` on one image; None if degenerate or failing."""
    terminals = ImageTerminals(rgb) if terminals is None else terminals
    try:
        with np.errstate(all="ignore"):
            sm, _ = saliency(program, terminals, params, memo=memo)
    except NUMERIC_FAILURES:
        return None
    if skeleton.is_degenerate(sm):
        return None
    return skeleton.proto_region(sm, rgb.shape[:2], params.proto_threshold if threshold is None else threshold)


def image_metrics(
    program: Program,
    rgb: np.ndarray,
    truth: np.ndarray,
    params: StreamParams,
    terminals: ImageTerminals | None = None,
    memo=None,
    *,
    threshold: float | None = None,
) -> tuple[float, float, float]:
    """(F, peak inside, centroid inside) of the program's proto-object on one image (see :data:`METRICS`).

    ``threshold`` overrides ``params.proto_threshold`` (an evolved threshold). A degenerate
    or failing map gives :data:`WORST_METRICS`. ``terminals`` and ``memo`` (see
    :func:`brainprog.ads.saliency.saliency`) may carry what other programs computed on
    the same image; the result is the same either way. The counts come from OpenCV on the
    0/1 region (exact integer sums), equal to :func:`~brainprog.metrics.f_measure` and
    :func:`centroid_inside` on the boolean mask.
    """
    found = _proto_region(program, rgb, params, terminals, memo, threshold)
    if found is None:
        return WORST_METRICS
    region, (px, py), area = found
    truth_bytes = truth.view(np.uint8) if truth.dtype == bool else (truth != 0).astype(np.uint8)
    overlap = cv2.countNonZero(cv2.bitwise_and(region, truth_bytes))
    f = f_from_counts(float(overlap), float(area), float(cv2.countNonZero(truth_bytes)))[0]
    columns = cv2.reduce(region, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S)[0]
    rows = cv2.reduce(region, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S)[:, 0]
    x = int(columns @ np.arange(columns.size)) / area
    y = int(rows @ np.arange(rows.size)) / area
    return f, float(truth[py, px]), float(truth[int(round(y)), int(round(x))])


def centroid_inside(mask: np.ndarray, truth: np.ndarray) -> float:
    """1.0 when the centroid of ``mask`` (rounded to a pixel) lies inside ``truth``; 0.0 otherwise or if empty."""
    centroid = mask_centroid(mask)
    if centroid is None:
        return 0.0
    return float(truth[int(round(centroid[1])), int(round(centroid[0]))])


def image_scores(
    program: Program,
    rgb: np.ndarray,
    truth: np.ndarray,
    params: StreamParams,
    terminals: ImageTerminals | None = None,
    memo=None,
) -> tuple[float, float, float]:
    """(F, precision, recall) of the program's proto-object on one image; all WORST if the map
    is degenerate or a primitive fails (the F is :func:`image_metrics`'s)."""
    found = _proto_region(program, rgb, params, terminals, memo, None)
    return (WORST, WORST, WORST) if found is None else f_measure(found[0].astype(bool), truth)


def score_image(
    program: Program,
    rgb: np.ndarray,
    truth: np.ndarray,
    params: StreamParams,
    terminals: ImageTerminals | None = None,
    memo=None,
) -> float:
    """The fitness of a program on one image: the F of :func:`image_metrics`."""
    return image_metrics(program, rgb, truth, params, terminals, memo)[0]


def score_shard(
    programs: list,
    stack: ImageStack | ShardStack,
    params: StreamParams,
    indices: list,
    budgets: tuple[int, int],
    thresholds: list | None = None,
) -> tuple[np.ndarray, dict]:
    """Metrics (programs x ``indices`` x :data:`METRICS`) of one process's images, plus cache counters.

    ``thresholds``: one proto-object threshold per program (None entries: ``params``'s). Calls from
    several threads of one process take turns (the caches are the process's). OpenCV runs on the
    calling thread alone meanwhile: the images are small, and the processes already share the cores.
    """
    with _PROCESS_CACHES_LOCK, one_opencv_thread():
        return _score_shard(programs, stack, params, indices, budgets, thresholds)


@contextlib.contextmanager
def one_opencv_thread():
    """Run OpenCV on the calling thread alone inside the block, then restore its thread count.

    On images of 160x120 its worker threads cost more to wake than they save: on two cores, one
    horse_5fold run with ``--jobs 1`` spent 0.5 s in the kernel per wall second with them, 0.02 s without.
    """
    previous = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(previous)


def _score_shard(programs, stack, params, indices, budgets, thresholds):
    thresholds = [None] * len(programs) if thresholds is None else thresholds
    images, masks = stack.arrays()
    appearance = stack.appearance()
    identity = stack.identity()
    terminal_cache, map_cache = process_caches(*budgets)
    terminal_cache.new_round()
    map_cache.new_round()
    before = (terminal_cache.hits, terminal_cache.misses, map_cache.hits, map_cache.misses)
    lookups = [0, 0]
    scores = np.empty((len(programs), len(indices), len(METRICS)), np.float64)
    for column, index in enumerate(indices):
        image_key = (identity, index)
        terminals = terminal_cache.get(image_key)
        if terminals is None:
            terminals = ImageTerminals(images[index], appearance=None if appearance is None else appearance[index])
        hits, misses = terminals.hits, terminals.misses
        memo = ImageMemo(map_cache, (image_key, params))
        for row, (program, threshold) in enumerate(zip(programs, thresholds)):
            scores[row, column] = image_metrics(
                program, images[index], masks[index], params, terminals, memo, threshold=threshold
            )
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
