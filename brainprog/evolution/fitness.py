"""Fitness: the F-measure of the proto-object against the object mask, per image and per shard."""

from __future__ import annotations

import contextlib
import threading
from dataclasses import dataclass

import cv2
import numpy as np

from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals, StreamParams, cached_centre_prior, stacked_terminal
from brainprog.allocator import keep_freed_memory, return_freed_memory
from brainprog.evolution.caches import ImageMemo, process_caches
from brainprog.evolution.stacks import ImageStack, ShardStack
from brainprog.geometry import mask_centroid
from brainprog.metrics import f_from_counts, f_measure
from brainprog.primitives import TERMINALS
from brainprog.primitives.catalogue import PRIORS
from brainprog.programs.run import map_keys, saliency, terminal_identity, visual_map, visual_map_tree
from brainprog.programs.trees import Program, evaluate_tree, terminal_names, used_maps

__all__ = [
    "WORST",
    "NUMERIC_FAILURES",
    "METRICS",
    "WORST_METRICS",
    "image_metrics",
    "centroid_inside",
    "image_scores",
    "score_image",
    "score_shard",
    "forget_stack",
    "one_opencv_thread",
    "STACK_PIXELS",
    "VISUAL_MAP_PIXELS",
]

WORST = 0.0
"""Fitness of a program whose map is degenerate or that fails on an image."""
NUMERIC_FAILURES = (ValueError, ArithmeticError, cv2.error)
"""Exceptions inside a primitive that give the worst fitness instead of stopping the run."""


METRICS = ("f", "peak_inside", "centroid_inside")
"""What is measured per image: F-measure, |SM| peak inside the object (0/1), proto-object centroid inside (0/1)."""
WORST_METRICS = (WORST, 0.0, 0.0)
_PROCESS_CACHES_LOCK = threading.Lock()


def _saliency_map(program, rgb, params, terminals, memo):
    """The program's saliency map of one image; None if degenerate or failing."""
    terminals = ImageTerminals(rgb) if terminals is None else terminals
    try:
        with np.errstate(all="ignore"):
            sm, _ = saliency(program, terminals, params, memo=memo)
    except NUMERIC_FAILURES:
        return None
    return None if skeleton.is_degenerate(sm) else sm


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
    :func:`brainprog.programs.run.saliency`) may carry what other programs computed on
    the same image; the result is the same either way.
    """
    sm = _saliency_map(program, rgb, params, terminals, memo)
    if sm is None:
        return WORST_METRICS
    level = params.proto_threshold if threshold is None else threshold
    found = skeleton.proto_regions(sm[None], rgb.shape[:2], level)
    return tuple(_stack_metrics(found, _FramedMasks(truth[None]))[0].tolist())


class _FramedMasks:
    """Object masks (N x H x W) as :func:`_stack_metrics` reads them: as 0/1 bytes framed by one pixel of 0, as
    the regions of :func:`~brainprog.ads.skeleton.proto_regions` are framed, one tall image; with their pixel
    counts."""

    def __init__(self, masks: np.ndarray):
        count, height, width = masks.shape
        self.masks = masks
        framed = np.zeros((count, height + 2, width + 2), np.uint8)
        framed[:, 1:-1, 1:-1] = masks if masks.dtype == bool else masks != 0
        self.sizes = [cv2.countNonZero(one) for one in framed]
        self.framed = framed.reshape(-1, width + 2)


_COORDINATE_BYTES: dict = {}


def _coordinate_bytes(count: int, height: int, width: int) -> tuple[list, list]:
    """The column and the row of each pixel of ``count`` framed images of (``height``, ``width``), 0 on the frame,
    each as base-256 digits: a list of (tall uint8 image, place value) pairs, read-only. Kept per image size, for
    the most images asked so far (fewer take the first rows)."""
    kept = _COORDINATE_BYTES.get((height, width))
    if kept is None or kept[0] < count:
        columns = np.zeros((count, height + 2, width + 2), np.int64)
        rows = np.zeros_like(columns)
        columns[:, 1:-1, 1:-1] = np.arange(width)
        rows[:, 1:-1, 1:-1] = np.arange(height)[:, None]
        digits = []
        for coordinate, side in ((columns, width), (rows, height)):
            places = []
            for place in range(max(1, (int(side - 1).bit_length() + 7) // 8)):
                digit = ((coordinate >> (8 * place)) & 255).astype(np.uint8).reshape(-1, width + 2)
                digit.flags.writeable = False
                places.append((digit, 256**place))
            digits.append(places)
        kept = _COORDINATE_BYTES[(height, width)] = (count, *digits)
    rows_used = count * (height + 2)
    return tuple([(digit[:rows_used], place) for digit, place in places] for places in kept[1:])


def _stack_metrics(found, truth: _FramedMasks) -> np.ndarray:
    """:data:`METRICS` (images x 3) of the regions :func:`~brainprog.ads.skeleton.proto_regions` found, against
    ``truth``; :data:`WORST_METRICS` for a degenerate map.

    Each count is an exact integer sum over one image's rows, which OpenCV takes for the whole stack at once (one
    tall image): the overlap with the object, and the sums of the region's columns and rows (in base-256 digits,
    so that each product fits a byte), whose means are its centroid. The same numbers as
    :func:`~brainprog.metrics.f_measure` and :func:`centroid_inside` on the boolean region.
    """
    framed, peaks, areas = found
    count, height, width = framed.shape
    tall = framed.reshape(-1, width)

    def per_image(weighted) -> np.ndarray:
        row_sums = cv2.reduce(weighted, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S)
        return np.add.reduce(row_sums.reshape(count, height), axis=1, dtype=np.int64)

    def coordinate_sums(places) -> list:
        return sum(value * per_image(cv2.multiply(tall, digit)) for digit, value in places).tolist()

    columns, rows = _coordinate_bytes(count, height - 2, width - 2)
    overlaps = per_image(cv2.bitwise_and(tall, truth.framed)).tolist()
    xs, ys = coordinate_sums(columns), coordinate_sums(rows)
    scores = np.empty((count, len(METRICS)), np.float64)
    for row, ((px, py), area, overlap, x, y, size, mask) in enumerate(
        zip(peaks, areas, overlaps, xs, ys, truth.sizes, truth.masks)
    ):
        if not area:
            scores[row] = WORST_METRICS
            continue
        f = f_from_counts(float(overlap), float(area), float(size))[0]
        scores[row] = (f, float(mask[py, px]), float(mask[int(round(y / area)), int(round(x / area))]))
    return scores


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
    sm = _saliency_map(program, rgb, params, terminals, memo)
    if sm is None:
        return (WORST, WORST, WORST)
    return f_measure(skeleton.proto_region(sm, rgb.shape[:2], params.proto_threshold)[0].astype(bool), truth)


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
    The process's allocator keeps the memory it frees (:func:`~brainprog.allocator.keep_freed_memory`).
    """
    keep_freed_memory()
    with _PROCESS_CACHES_LOCK, one_opencv_thread():
        return _score_shard(programs, stack, params, indices, budgets, thresholds)


def forget_stack(identity: tuple, budgets: tuple[int, int]) -> int:
    """Drop from this process's caches of ``budgets`` the terminals and maps of the images of the stack
    ``identity`` (its run is over), then hand the freed memory back to the kernel; the bytes dropped.

    The keys are the ones :func:`score_shard` keeps: a terminal's ``(identity, index)``, a map's
    ``(((identity, index), params), key)``.
    """
    with _PROCESS_CACHES_LOCK:
        terminal_cache, map_cache = process_caches(*budgets)
        dropped = terminal_cache.discard_where(lambda key: key[0] == identity)
        dropped += map_cache.discard_where(lambda key: key[0][0][0] == identity)
    return_freed_memory()
    return dropped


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


STACK_PIXELS = 2**16
"""Pixels of the stack of conspicuity maps an EFI runs on at once (54 maps of 40x30, from 160x120 images)."""


@dataclass
class _Integration:
    """What one program's EFI reads: the CMs' :func:`map_keys` and each terminal's :func:`terminal_identity`."""

    program: Program
    keys: dict
    identities: dict

    @classmethod
    def of(cls, program: Program) -> _Integration:
        efi = program.tree("EFI")
        keys = map_keys(program, used_maps(efi))
        return cls(program, keys, {name: terminal_identity(name, keys) for name in terminal_names(efi)})


def _score_shard(programs, stack, params, indices, budgets, thresholds):
    """The images go in chunks. Per chunk: the CMs every program's EFI reads (taken from the caches, or computed
    a stack of images at a time) and the stacks of the EFI terminals, then each EFI once on its stacks
    (:func:`~brainprog.programs.trees.evaluate_tree` with ``stacked``), then the proto-objects image by image.
    A program that fails on a chunk is scored image by image there, as :func:`image_metrics` scores it."""
    thresholds = [None] * len(programs) if thresholds is None else thresholds
    caches = _ShardCaches(stack, params, budgets)
    images, masks = caches.images, caches.masks
    shape = images.shape[1:3]
    plans = [_Integration.of(program) for program in programs]
    cm_shape = skeleton.level_shape(shape, params.cm_level, params.levels)
    size = max(1, STACK_PIXELS // (cm_shape[0] * cm_shape[1]))
    scores = np.empty((len(programs), len(indices), len(METRICS)), np.float64)
    for start in range(0, len(indices), size):
        chunk = indices[start : start + size]
        stacks, failed = _terminal_stacks(plans, chunk, caches, params, cm_shape)
        truth = _FramedMasks(masks[chunk])
        for row, (plan, threshold) in enumerate(zip(plans, thresholds)):
            sms = None if row in failed else _stacked_saliency(plan, stacks)
            if sms is not None:
                level = params.proto_threshold if threshold is None else threshold
                found = skeleton.proto_regions(sms, shape, level)
                scores[row, start : start + len(chunk)] = _stack_metrics(found, truth)
                continue
            for column, index in enumerate(chunk):
                terminals, memo = caches.image(index)
                scores[row, start + column] = image_metrics(
                    plan.program, images[index], masks[index], params, terminals, memo, threshold=threshold
                )
                caches.keep(index, terminals)
    return scores, caches.counts()


def _terminal_stacks(plans, chunk, caches, params, cm_shape) -> tuple[dict, set]:
    """Per terminal identity, its stack over the images of ``chunk``; the rows of ``plans`` that failed.

    The CMs come from :func:`_chunk_maps`; each derivative is taken once, on the stack of its CMs.
    """
    contexts = [caches.image(index) for index in chunk]
    maps, failed = _chunk_maps(plans, contexts, params)
    for index, (terminals, _) in zip(chunk, contexts):
        caches.keep(index, terminals)
    stacks = {}
    for row, plan in enumerate(plans):
        if row in failed:
            continue
        try:
            with np.errstate(all="ignore"):
                for name, identity in plan.identities.items():
                    if identity not in stacks:
                        stacks[identity] = _terminal_stack(name, identity, maps, stacks, (len(chunk), *cm_shape))
        except NUMERIC_FAILURES:
            failed.add(row)
    return stacks, failed


def _terminal_stack(name: str, identity: tuple, maps: dict, stacks: dict, shape) -> np.ndarray:
    """The stack (``shape``: images x height x width) of EFI terminal ``name`` over a chunk; the stacks of the
    CMs it needs are added to ``stacks``."""
    if name in PRIORS:
        return np.stack([cached_centre_prior(tuple(shape[1:]))] * shape[0])
    key, derivative = identity
    base = stacks.get((key, None))
    if base is None:
        base = stacks[(key, None)] = np.stack(maps[key])
    return base if derivative is None else TERMINALS[name].derive_stack(base)


VISUAL_MAP_PIXELS = 2**19
"""Pixels of the stack of images a visual-map tree runs on at once (27 images of 160x120)."""


def _chunk_maps(plans, contexts, params) -> tuple[dict, set]:
    """Per CM key of ``plans``, the CM on each image of ``contexts`` (a list; None where it fails), and the rows
    of ``plans`` that read a CM failing somewhere. CMs not in the memos are computed a stack of images at a time."""
    readers = {}
    for row, plan in enumerate(plans):
        for cm, key in plan.keys.items():
            readers.setdefault(key, (plan.program, cm, []))[2].append(row)
    maps = {key: [memo.get((key, None)) for _, memo in contexts] for key in readers}
    height, width = contexts[0][0].shape
    size = max(1, VISUAL_MAP_PIXELS // (height * width))
    for start in range(0, len(contexts), size):
        part = range(start, min(start + size, len(contexts)))
        whole = None  # the terminals of every image of the part, shared by the trees that need them all
        for key, (program, cm, _) in readers.items():
            todo = [column for column in part if maps[key][column] is None]
            if not todo:
                continue
            if len(todo) == len(part):
                whole = whole or _StackedTerminals([contexts[column][0] for column in part])
                terminals = whole
            else:
                terminals = _StackedTerminals([contexts[column][0] for column in todo])
            tree = visual_map_tree(program, cm)
            for column, value in zip(todo, _visual_map_cms(tree, terminals, params)):
                maps[key][column] = value
                if value is not None:
                    contexts[column][1][(key, None)] = value
    failed = {row for key, (_, _, rows) in readers.items() if any(value is None for value in maps[key]) for row in rows}
    return maps, failed


class _StackedTerminals:
    """The colour terminals of several images, each read as their stack (N x H x W) and kept
    (:func:`~brainprog.ads.saliency.stacked_terminal`: the images then share it)."""

    def __init__(self, images: list):
        self.images = images
        self._stacks = {}

    def __getitem__(self, name: str) -> np.ndarray:
        value = self._stacks.get(name)
        if value is None:
            value = self._stacks[name] = stacked_terminal(self.images, name)
        return value


def _visual_map_cms(tree, terminals: _StackedTerminals, params) -> list:
    """The CMs of the visual map of ``tree`` (None: VM_I) on each image of ``terminals``; None where it fails.

    A failure on the stack is retried image by image, so that it is the failing images' alone.
    """
    try:
        with np.errstate(all="ignore"):
            return [cm.copy() for cm in params.conspicuity(visual_map(tree, terminals, stacked=True))]
    except NUMERIC_FAILURES:
        pass
    cms = []
    for one in terminals.images:
        try:
            with np.errstate(all="ignore"):
                cms.append(params.conspicuity(visual_map(tree, one)))
        except NUMERIC_FAILURES:
            cms.append(None)
    return cms


def _stacked_saliency(plan: _Integration, stacks: dict):
    """The saliency maps of a chunk (a stack), from its terminal stacks; None if a primitive fails."""
    try:
        environment = {name: stacks[identity] for name, identity in plan.identities.items()}
        return evaluate_tree(plan.program.tree("EFI"), environment, stacked=True)
    except NUMERIC_FAILURES:
        return None


class _ShardCaches:
    """One call's view of the process's caches: each image's terminals and map memo, and the counters; the
    stack's images and masks."""

    def __init__(self, stack, params, budgets):
        self.images, self.masks = (np.asarray(array) for array in stack.arrays())  # plain views: cheaper to index
        self.appearance = stack.appearance()
        self.identity = stack.identity()
        self.params = params
        self.terminal_cache, self.map_cache = process_caches(*budgets)
        self.terminal_cache.new_round()
        self.map_cache.new_round()
        self.before = (
            self.terminal_cache.hits,
            self.terminal_cache.misses,
            self.map_cache.hits,
            self.map_cache.misses,
        )
        self.lookups = [0, 0]
        self._counted = {}

    def image(self, index) -> tuple[ImageTerminals, ImageMemo]:
        """The terminals of image ``index`` (kept ones, or new) and its memo of maps."""
        image_key = (self.identity, index)
        terminals = self.terminal_cache.get(image_key)
        if terminals is None:
            appearance = None if self.appearance is None else self.appearance[index]
            terminals = ImageTerminals(self.images[index], appearance=appearance)
        self._counted[index] = (terminals.hits, terminals.misses)
        return terminals, ImageMemo(self.map_cache, (image_key, self.params))

    def keep(self, index, terminals: ImageTerminals) -> None:
        """Count the lookups made in ``terminals`` since :meth:`image`, and keep its base terminals in the cache
        (:meth:`~brainprog.ads.saliency.ImageTerminals.forget_derivatives`: cheap to make again, and most of
        the bytes)."""
        hits, misses = self._counted.pop(index)
        self.lookups[0] += terminals.hits - hits
        self.lookups[1] += terminals.misses - misses
        terminals.forget_derivatives()
        if terminals.nbytes():
            self.terminal_cache.put((self.identity, index), terminals, terminals.nbytes())

    def counts(self) -> dict:
        return {
            "terminal_hits": self.lookups[0],
            "terminal_misses": self.lookups[1],
            "image_hits": self.terminal_cache.hits - self.before[0],
            "image_misses": self.terminal_cache.misses - self.before[1],
            "map_hits": self.map_cache.hits - self.before[2],
            "map_misses": self.map_cache.misses - self.before[3],
        }
