"""Speed must not change results: cached, memoised, parallel and naive evaluation agree exactly."""

import dataclasses
import os
import signal

import cv2
import numpy as np
import pytest

from brainprog.ads import skeleton
from brainprog.ads.saliency import DERIVED, ImageTerminals, StreamParams
from brainprog.datasets.images import ImageSet
from brainprog.evolution import fitness, workers
from brainprog.evolution.caches import BudgetCache, process_caches
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.fitness import NUMERIC_FAILURES, WORST, centroid_inside, image_metrics, score_image
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.variation import crossover_chromosome, crossover_subtree, mutate_point, random_program
from brainprog.metrics import f_measure
from brainprog.primitives import PRIMITIVES, TERMINALS
from brainprog.programs.json_form import tree_from_nested
from brainprog.programs.run import effective_key, saliency
from brainprog.programs.trees import CM_OF_KIND, Program, evaluate_tree, terminal_names, used_maps

PARAMS = StreamParams()


@pytest.fixture(scope="module")
def horses(sample_dir):
    images, masks = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(80, 60))
    return np.stack(images[:8]), np.stack(masks[:8])


@pytest.fixture(scope="module")
def stack(horses, tmp_path_factory):
    return ImageStack.write(tmp_path_factory.mktemp("speed"), "train", list(horses[0]), list(horses[1]))


def _population(seed: int, count: int) -> list:
    """Random programs and their offspring, so trees and subtrees are shared as after crossover."""
    rng = np.random.default_rng(seed)
    parents = [random_program(rng, 1, 4) for _ in range(count // 2)]
    children = []
    while len(children) < count - len(parents):
        a, b = (parents[int(i)] for i in rng.integers(len(parents), size=2))
        a, b = crossover_chromosome(a, b, rng) if rng.random() < 0.5 else crossover_subtree(a, b, rng)
        children += [a, mutate_point(b, rng)]
    return parents + children


class _EagerTerminals(dict):
    """The terminals as first written: every channel up front, derivatives on demand."""

    def __missing__(self, name):
        terminal = TERMINALS[name]
        self[name] = terminal.derive(self[terminal.base])
        return self[name]


def _reference_score(program: Program, rgb, truth, efi_terminals) -> float:
    """Straight-line fitness from the ADS functions, nothing shared or cached."""
    return _reference_metrics(program, rgb, truth, efi_terminals)[0]


def _reference_metrics(program: Program, rgb, truth, efi_terminals) -> tuple[float, float, float]:
    """Straight-line (F, peak inside, centroid inside) from the ADS functions, one image at a time, nothing shared
    or cached."""
    env = _EagerTerminals(skeleton.colour_channels(rgb))
    env.update(skeleton.opponents(env))
    env["VM_I"] = skeleton.intensity(env)
    used = used_maps(program.tree("EFI"))
    try:
        with np.errstate(all="ignore"):
            maps = {"CM_I": PARAMS.conspicuity(env["VM_I"])} if "CM_I" in used else {}
            maps.update(
                {
                    cm: PARAMS.conspicuity(evaluate_tree(program.tree(kind), env))
                    for kind, cm in CM_OF_KIND.items()
                    if cm in used
                }
            )
            sm = evaluate_tree(program.tree("EFI"), efi_terminals(maps))
    except NUMERIC_FAILURES:
        return (WORST, 0.0, 0.0)
    if skeleton.is_degenerate(sm):
        return (WORST, 0.0, 0.0)
    mask, (px, py) = skeleton.proto_object(sm, truth.shape, PARAMS.proto_threshold)
    return f_measure(mask, truth)[0], float(truth[py, px]), centroid_inside(mask, truth)


def test_cached_memoised_parallel_and_naive_scores_are_identical(horses, stack, efi_terminals):
    images, masks = horses
    first, second = _population(1, 70), _population(2, 70)
    programs = first + second
    reference = np.array(
        [[_reference_score(p, images[i], masks[i], efi_terminals) for i in range(len(masks))] for p in programs]
    )
    naive = np.array([[score_image(p, images[i], masks[i], PARAMS) for i in range(len(masks))] for p in programs])
    np.testing.assert_array_equal(naive, reference)
    assert len(np.unique(reference)) > 20
    variants = {
        "serial": Evaluator(stack, PARAMS),
        "parallel": Evaluator(stack, PARAMS, jobs=2),
        "tiny caches": Evaluator(stack, PARAMS, cache_bytes=300_000, map_cache_bytes=40_000),
        "no caches": Evaluator(stack, PARAMS, cache_bytes=0, map_cache_bytes=0),
    }
    for name, evaluator in variants.items():
        got = np.array(evaluator.scores(first) + evaluator.scores(second) + evaluator.scores(first[::-1]))
        np.testing.assert_array_equal(got, np.concatenate([reference, reference[: len(first)][::-1]]), err_msg=name)
    stats = variants["serial"].cache_stats()
    assert stats["conspicuity_maps"]["hits"] > 0 and stats["terminals"]["hits"] > 0
    assert stats["program_memo_hits"] >= len(first)


def test_at_the_horse_5fold_resolution_the_stacked_path_gives_the_per_image_numbers(
    sample_dir, tmp_path, efi_terminals
):
    """At 160x120 the evaluator sends stacks of maps through OpenCV as tall images (the resizes, the kernels of
    the CMs' derivatives, the proto-objects' counts) and up to 54 proto-objects at once: the F, peak inside and
    centroid inside of every program on every image are those of the straight-line path, one image at a time."""
    images, masks = ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(160, 120))
    programs = _population(4, 24)
    expected = np.array(
        [[_reference_metrics(p, rgb, truth, efi_terminals) for rgb, truth in zip(images, masks)] for p in programs]
    )
    assert len(np.unique(expected[:, :, 0])) > 100
    got = np.array(Evaluator(ImageStack.write(tmp_path, "horses", images, masks), PARAMS).metrics(programs))
    np.testing.assert_array_equal(got, expected)


def test_the_stacked_metrics_count_exactly_on_images_wider_and_taller_than_256(horses):
    """Past 256 pixels a coordinate takes two bytes: the counts stay the boolean measures'."""
    rng = np.random.default_rng(7)
    shape = (261, 300)
    sms = rng.random((5, 33, 38)).astype(np.float32) ** 4
    sms[2] = 0.5  # degenerate
    truths = np.stack([cv2.resize(mask.astype(np.uint8), shape[::-1]) > 0 for mask in horses[1][:5]])
    found = skeleton.proto_regions(sms, shape, 0.3)
    got = fitness._stack_metrics(found, fitness._FramedMasks(truths))
    for sm, truth, row in zip(sms, truths, got):
        if skeleton.is_degenerate(sm):
            assert tuple(row) == (WORST, 0.0, 0.0)
            continue
        mask, (px, py) = skeleton.proto_object(sm, shape, 0.3)
        assert tuple(row) == (f_measure(mask, truth)[0], float(truth[py, px]), centroid_inside(mask, truth))


def test_the_fused_metrics_equal_the_measures_of_the_boolean_proto_object(horses):
    """image_metrics counts on the 0/1 region with OpenCV; the same as f_measure and centroid_inside on the mask."""
    images, masks = horses
    seen = set()
    for program in _population(3, 60):
        for rgb, truth in zip(images, masks):
            got = image_metrics(program, rgb, truth, PARAMS, threshold=0.45)
            with np.errstate(all="ignore"):
                sm, _ = saliency(program, ImageTerminals(rgb), PARAMS)
            if skeleton.is_degenerate(sm):
                assert got == (WORST, 0.0, 0.0)
                continue
            mask, (px, py) = skeleton.proto_object(sm, truth.shape, 0.45)
            assert got == (f_measure(mask, truth)[0], float(truth[py, px]), centroid_inside(mask, truth))
            seen.add(got)
    assert len(seen) > 50


def test_unchanged_and_equivalent_programs_are_not_run_again(stack):
    evaluator = Evaluator(stack, PARAMS)
    programs = _population(3, 10)
    scores = evaluator.scores(programs)
    ran = evaluator.image_evaluations
    assert ran == len({effective_key(p) for p in programs}) * len(stack) < len(programs) * len(stack)
    efi_reads_only_cm_o = Program(
        [
            programs[0].trees[0],
            tree_from_nested("Ir", "EVO_C"),
            tree_from_nested("Ir", "EVO_S"),
            tree_from_nested("CM_O", "EFI"),
        ]
    )
    other_unused_trees = Program(
        [
            programs[0].trees[0],
            tree_from_nested("Ig", "EVO_C"),
            tree_from_nested(["open", "Ib"], "EVO_S"),
            tree_from_nested("CM_O", "EFI"),
        ]
    )
    clones = [Program(list(p.trees)) for p in programs]
    assert [s.tolist() for s in evaluator.scores(clones)] == [s.tolist() for s in scores]
    assert evaluator.image_evaluations == ran
    a, b = evaluator.scores([efi_reads_only_cm_o, other_unused_trees])
    assert evaluator.image_evaluations == ran + len(stack)
    np.testing.assert_array_equal(a, b)
    assert evaluator.cache_stats()["same_used_trees_hits"] >= 1


def test_remembered_scores_are_not_recomputed(stack):
    program = _population(4, 2)[0]
    evaluator = Evaluator(stack, PARAMS)
    evaluator.remember(program, np.full((len(stack), 3), 0.5))
    assert evaluator.scores([program])[0].tolist() == [0.5] * len(stack)
    assert evaluator.image_evaluations == 0


def test_saliency_with_a_shared_memo_equals_saliency_without(horses):
    from brainprog.ads.saliency import ImageTerminals

    images, _ = horses
    terminals, memo = ImageTerminals(images[0]), {}
    for program in _population(5, 30):
        with np.errstate(all="ignore"):
            try:
                plain, _ = saliency(program, ImageTerminals(images[0]), PARAMS)
            except NUMERIC_FAILURES:
                continue
            shared, _ = saliency(program, terminals, PARAMS, memo=memo)
        assert plain.dtype == shared.dtype == np.float32
        np.testing.assert_array_equal(plain, shared)
    assert any(key[1] is None for key in memo) and terminals.hits > 0


def test_a_rewritten_stack_is_not_served_from_stale_caches(horses, tmp_path):
    images, masks = horses
    programs = _population(6, 6)
    Evaluator(ImageStack.write(tmp_path, "s", list(images[:4]), list(masks[:4])), PARAMS).scores(programs)
    rewritten = ImageStack.write(tmp_path, "s", list(images[4:]), list(masks[4:]))
    got = np.array(Evaluator(rewritten, PARAMS).scores(programs))
    np.testing.assert_array_equal(
        got, [[score_image(p, images[4 + i], masks[4 + i], PARAMS) for i in range(4)] for p in programs]
    )


def test_budget_cache_keeps_a_stable_part_and_ages_out_old_rounds():
    cache = BudgetCache(300)
    cache.new_round()
    assert [cache.put(k, k, 100) for k in "abcde"] == [True, True, True, False, False]
    cache.new_round()
    assert [cache.get(k) for k in "abcde"] == ["a", "b", "c", None, None]
    assert not cache.put("d", "d", 100)
    cache.new_round()
    cache.get("c")
    assert cache.put("x", "x", 200) and cache.get("a") is None and cache.get("b") is None
    assert cache.get("c") == "c" and cache.used_bytes == 300 and not cache.put("huge", "h", 301)


def test_a_dead_worker_is_reported_and_replaced(stack):
    programs = _population(7, 4)
    expected = Evaluator(stack, PARAMS).scores(programs)
    Evaluator(stack, PARAMS, jobs=2).scores(programs[:1])
    worker = workers.POOLS[1].processes[0]
    os.kill(worker.pid, signal.SIGKILL)
    worker.join(10)
    with pytest.raises(RuntimeError, match="died"):
        Evaluator(stack, PARAMS, jobs=2).scores(programs)
    for a, b in zip(Evaluator(stack, PARAMS, jobs=2).scores(programs), expected):
        np.testing.assert_array_equal(a, b)


def test_a_primitive_failing_on_some_images_fails_those_images_alone(horses, tmp_path, monkeypatch):
    """A stack on which a primitive fails is scored again image by image: the failing images get the worst
    metrics, the others their own, as when every image is scored alone."""
    images, masks = horses
    blur = PRIMITIVES["G1"]
    cut = {
        (60, 80): float(np.median([skeleton.colour_channels(rgb)["Ir"].mean() for rgb in images])),
        (15, 20): float(np.median([PARAMS.conspicuity(ImageTerminals(rgb)["VM_I"]).mean() for rgb in images])),
    }

    def blur_or_fail(image, *params):
        if float(image.mean()) > cut[image.shape]:
            raise ValueError("too bright to blur")
        return blur.function(image, *params)

    monkeypatch.setitem(PRIMITIVES, "G1", dataclasses.replace(blur, function=blur_or_fail))

    def program(evo_o, efi):
        rest = [tree_from_nested("Ir", kind) for kind in ("EVO_C", "EVO_S")]
        return Program([tree_from_nested(evo_o, "EVO_O"), *rest, tree_from_nested(efi, "EFI")])

    programs = [
        program(["G1", "Ir"], "CM_O"),
        program("Ir", ["G1", "CM_I"]),
        program("Ir", ["add", "CM_I", "CM_O"]),
    ]
    expected = np.array([[image_metrics(p, rgb, truth, PARAMS) for rgb, truth in zip(images, masks)] for p in programs])
    fresh = ImageStack.write(tmp_path, "failing", list(images), list(masks))  # nothing cached from other tests
    got = np.array(Evaluator(fresh, PARAMS).metrics(programs))
    np.testing.assert_array_equal(got, expected)
    for failing in expected[:2, :, 0]:
        assert 0 < (failing == WORST).sum() < len(images)


def test_the_terminal_cache_keeps_base_terminals_alone_and_scores_stay_the_same(horses, tmp_path):
    """Derivatives are made again in each batch instead of kept for the run: the same scores from a warm
    cache as from a cold one, and the cache, under its budget, holds only channels, opponencies and VM_I."""
    images, masks = horses
    programs = _population(8, 20)
    assert any(name in DERIVED for p in programs for kind in CM_OF_KIND for name in terminal_names(p.tree(kind))), (
        "no program reads a derivative of a colour terminal"
    )
    budget = 5 * 2**20
    stack = ImageStack.write(tmp_path, "kept", list(images), list(masks))
    cold, warm = (np.array(Evaluator(stack, PARAMS, cache_bytes=budget).scores(programs)) for _ in range(2))
    np.testing.assert_array_equal(warm, cold)
    np.testing.assert_array_equal(
        cold, [[score_image(p, images[i], masks[i], PARAMS) for i in range(len(masks))] for p in programs]
    )
    cache = process_caches(budget, 256 * 2**20)[0]
    kept = [entry[0] for key, entry in cache._entries.items() if key[0] == stack.identity()]
    assert len(kept) == len(masks) and 0 < cache.used_bytes <= budget
    names = {name for terminals in kept for name in terminals._values}
    assert names and not names & DERIVED
