"""The fixed stream on stacks of images gives every image the numbers it gets alone.

Each stacked step is checked against a straight-line per-image version written here (OpenCV called
on one image at a time), so the stacked code is not compared with itself.
"""

import sys

import cv2
import numpy as np
import pytest

from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals, stacked_terminal
from brainprog.allocator import keep_freed_memory
from brainprog.evolution.fitness import one_opencv_thread
from brainprog.primitives.kernels import EPS


def _itti_alone(image):
    """Itti's N(.) of one map, as first written (before the stacked form)."""
    low, high, _, _ = cv2.minMaxLoc(image)
    if not high - low > EPS:
        return np.zeros_like(image)
    scaled = (image - np.float32(low)) * np.float32(1.0 / (high - low))
    peaks = (scaled == cv2.dilate(scaled, np.ones((3, 3), np.uint8))) & (scaled > 0.05)
    values = scaled[peaks]
    mean_others = (float(values.sum()) - 1.0) / (values.size - 1) if values.size > 1 else 0.0
    return scaled * np.float32((1.0 - mean_others) ** 2)


def _conspicuity_alone(visual_map):
    """The centre-surround of one map, as first written: the pyramid, each contrast and its N(.) one at a time."""
    pyramid = [np.clip(np.nan_to_num(visual_map.astype(np.float32)), -1e6, 1e6)]
    for _ in range(1, skeleton.PYRAMID_LEVELS):
        h, w = pyramid[-1].shape
        pyramid.append(
            pyramid[-1] if h < 2 or w < 2 else cv2.pyrDown(pyramid[-1], dstsize=((w + 1) // 2, (h + 1) // 2))
        )
    out = pyramid[skeleton.CM_LEVEL].shape[::-1]
    total = np.zeros(pyramid[skeleton.CM_LEVEL].shape, np.float32)
    for c in skeleton.CENTRES:
        for delta in skeleton.DELTAS:
            surround = pyramid[min(c + delta, skeleton.PYRAMID_LEVELS - 1)]
            contrast = np.abs(pyramid[c] - cv2.resize(surround, pyramid[c].shape[::-1], interpolation=cv2.INTER_LINEAR))
            normalised = _itti_alone(contrast)
            total += normalised if normalised.shape == total.shape else cv2.resize(normalised, out)
    return _itti_alone(total)


def _degenerate_alone(saliency):
    """The degeneracy test of one map, as first written."""
    low, high = float(saliency.min()), float(saliency.max())
    if not (np.isfinite(low) and np.isfinite(high)):
        return True
    if low >= 0.0:
        smallest, largest = low, high
    elif high <= 0.0:
        smallest, largest = -high, -low
    else:
        smallest, largest = float(np.abs(saliency).min()), max(-low, high)
    return not largest - smallest > EPS * max(1.0, largest)


@pytest.fixture(scope="module")
def maps(horses):
    """Real colour channels, a noise map, a sparse one and a constant one, 120 x 160."""
    images, _ = horses
    rng = np.random.default_rng(0)
    found = [skeleton.colour_channels(cv2.resize(rgb, (160, 120)))[name] for rgb in images for name in ("Ir", "Is")]
    found += [rng.random((120, 160), dtype=np.float32), (rng.random((120, 160)) > 0.99).astype(np.float32)]
    return np.stack(found + [np.full((120, 160), 0.5, np.float32)])


@pytest.fixture(scope="module")
def horses(sample_dir):
    from brainprog.datasets.images import ImageSet

    return ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=(80, 60))


@pytest.mark.parametrize("height", range(2, 21))
def test_a_stack_goes_down_the_pyramid_as_each_image_alone(height):
    rng = np.random.default_rng(height)
    for width in (2, 3, 7, 40, 160):  # 160: from 13 rows on, the images go through one call each
        stack = (rng.random((4, height, width)) * rng.choice([1.0, 1e5])).astype(np.float32)
        alone = [cv2.pyrDown(one, dstsize=((width + 1) // 2, (height + 1) // 2)) for one in stack]
        np.testing.assert_array_equal(skeleton.gaussian_pyramid(stack, 2)[1], np.stack(alone))


def test_n_normalises_each_map_of_a_stack_as_it_would_alone(maps):
    small = np.stack([cv2.resize(m, (40, 30)) for m in maps])
    for stack in (maps, small, np.abs(small - small[::-1])):
        got = skeleton.itti_normalize(stack)
        for one, result in zip(stack, got):
            np.testing.assert_array_equal(result, _itti_alone(one))
            np.testing.assert_array_equal(skeleton.itti_normalize(one), _itti_alone(one))
    assert not skeleton.itti_normalize(maps)[-1].any()  # the constant map


def test_the_conspicuity_of_a_stack_is_each_map_s(maps):
    got = skeleton.conspicuity(maps)
    assert got.shape == (len(maps), 30, 40)
    for one, result in zip(maps, got):
        np.testing.assert_array_equal(result, _conspicuity_alone(one))
        np.testing.assert_array_equal(skeleton.conspicuity(one), result)
    assert len({result.tobytes() for result in got}) > len(maps) - 2


RESIZES = [
    ((30, 40), (120, 160)),  # a horse saliency map to its image
    ((4, 5), (30, 40)),  # the centre-surround's resizes at 160x120
    ((2, 3), (30, 40)),
    ((2, 3), (15, 20)),
    ((1, 2), (15, 20)),
    ((1, 2), (8, 10)),
    ((1, 1), (8, 10)),
    ((15, 20), (30, 40)),
    ((8, 10), (30, 40)),
    ((27, 37), (110, 150)),  # odd ratios, and two downscales
    ((30, 40), (29, 39)),
    ((120, 160), (30, 40)),
]


@pytest.mark.parametrize("shapes", RESIZES, ids=str)
def test_a_stack_is_resized_as_each_map_alone(maps, shapes):
    """One tall image (or, for maps of one row, the channels of one array) gives every map what one
    ``cv2.resize`` gives it, on one OpenCV thread or two, with IPP or without it (then one map at a time)."""
    (h, w), (height, width) = shapes
    rng = np.random.default_rng(h * w)
    real = np.stack([cv2.resize(one, (w, h), interpolation=cv2.INTER_AREA) for one in maps])
    threads, ipp = cv2.getNumThreads(), cv2.ipp.useIPP()
    try:
        for use_ipp, thread_count in ((True, 1), (True, 2), (False, 1)):
            cv2.ipp.setUseIPP(use_ipp)
            cv2.setNumThreads(thread_count)
            for count in (1, 2, 13, 27, 54):
                noise = (rng.normal(size=(count, h, w)) * 1e3).astype(np.float32)
                stack = real[:count] if count <= len(real) else noise
                alone = [cv2.resize(one, (width, height), interpolation=cv2.INTER_LINEAR) for one in stack]
                np.testing.assert_array_equal(skeleton.resize_to(stack, (height, width)), np.stack(alone))
    finally:
        cv2.setNumThreads(threads)
        cv2.ipp.setUseIPP(ipp)


def test_the_proto_objects_of_a_stack_are_each_map_s(maps):
    """Each map's region, peak and pixel count as :func:`proto_region` gives them alone; a degenerate map's
    region is empty."""
    sms = skeleton.conspicuity(maps) ** 3
    framed, peaks, areas = skeleton.proto_regions(sms, (120, 160), 0.3)
    for sm, region, peak, area in zip(sms, framed, peaks, areas):
        if skeleton.is_degenerate(sm):
            assert area == 0 and not region[1:-1, 1:-1].any()
            continue
        alone, alone_peak, alone_area = skeleton.proto_region(sm, (120, 160), 0.3)
        np.testing.assert_array_equal(region[1:-1, 1:-1], alone)
        assert (peak, area) == (alone_peak, alone_area)
    assert 0 in areas and len(set(areas)) > len(maps) // 2


def test_degeneracy_of_a_stack_is_each_map_s():
    rng = np.random.default_rng(5)
    cases = []
    for kind in range(300):
        a = rng.normal(size=(6, 7)).astype(np.float32) * rng.choice([1.0, 1e-7, 1e6, 0.0])
        a = [a, np.full_like(a, a[0, 0]), np.abs(a), -np.abs(a), a.copy(), a.copy()][kind % 6]
        if kind % 6 == 4:
            a[2, 3] = np.nan
        if kind % 6 == 5:
            a[1, 1] = np.inf
        cases.append(a)
    expected = [_degenerate_alone(a) for a in cases]
    assert list(skeleton.is_degenerate(np.stack(cases))) == expected
    assert [skeleton.is_degenerate(a) for a in cases] == expected
    assert 0 < sum(expected) < len(cases)


def test_scoring_runs_opencv_on_one_thread_and_restores_the_count():
    before = cv2.getNumThreads()
    cv2.setNumThreads(2)
    try:
        with one_opencv_thread():
            assert cv2.getNumThreads() == 1
        assert cv2.getNumThreads() == 2
    finally:
        cv2.setNumThreads(before)


def test_images_share_one_stack_of_a_terminal_and_give_it_again_without_copying(horses):
    images, _ = horses
    terminals = [ImageTerminals(rgb) for rgb in images[:5]]
    alone = [skeleton.colour_channels(rgb)["Ih"] for rgb in images[:5]]
    stack = stacked_terminal(terminals, "Ih")
    np.testing.assert_array_equal(stack, np.stack(alone))
    assert stacked_terminal(terminals, "Ih") is stack
    assert all(np.shares_memory(one["Ih"], stack) for one in terminals)  # each image holds its row, not a copy
    other = stacked_terminal(terminals[1:], "Ih")  # another set of the images: a stack of its own
    assert other is not stack and np.array_equal(other, stack[1:])
    assert stacked_terminal(terminals[1:], "Ih") is other
    np.testing.assert_array_equal(stacked_terminal(terminals, "Ih"), np.stack(alone))


def test_scoring_processes_keep_the_memory_they_free():
    if not sys.platform.startswith("linux"):
        pytest.skip("glibc's mallopt is a Linux call")
    assert keep_freed_memory()
