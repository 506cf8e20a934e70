"""Saccadic selection with inhibition of return (papers/002 Eq. 1, 5, 7) and the ``fixations`` verb."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest

from brainprog.cli.main import main
from brainprog.tracking.fixations import (
    IORMap,
    IORParams,
    fixation_probability,
    keypoint_priority,
    next_fixation,
    scanpath,
    select_keypoints,
)

SAMPLE = "brainprog/sample/davis2016-blackswan"


def three_peaks(shape=(40, 60)):
    saliency = np.zeros(shape, np.float32)
    saliency[10, 10], saliency[30, 45], saliency[20, 30] = 1.0, 0.8, 0.6
    return saliency


def test_fixation_probability_is_equation_1_with_w_from_equation_7():
    rng = np.random.default_rng(3)
    saliency = rng.random((12, 16), dtype=np.float32) - 0.5  # |S| is used
    ior = IORMap(saliency.shape)
    ior.reinforce((5, 4), 2.0)
    context = rng.random((12, 16), dtype=np.float32)
    probability = fixation_probability(saliency, ior=ior, context=context)
    weighted = np.abs(saliency) * context * (1 - ior.values)
    np.testing.assert_allclose(probability, weighted / weighted.sum(), rtol=1e-5)
    assert probability.sum() == pytest.approx(1.0, abs=1e-5)
    assert not fixation_probability(np.zeros((4, 4), np.float32)).any()


def test_ior_makes_the_scanpath_visit_every_peak_in_order_of_saliency():
    """Without decay, each fixation inhibits its place, so three fixations on one map visit the
    three peaks once each, most salient first; with decay 0 every frame starts afresh."""
    maps = [three_peaks()]
    ((fixations, ior),) = scanpath(maps, params=IORParams(sigma=0.05, decay=1.0), per_map=3)
    assert [f.cell for f in fixations] == [(10, 10), (30, 45), (20, 30)]
    assert ior.values[10, 10] == pytest.approx(1.0) and ior.values[0, 59] < 0.01
    forgetful = [f for f, _ in scanpath([three_peaks()] * 3, params=IORParams(decay=0.0))]
    assert [f[0].cell for f in forgetful] == [(10, 10)] * 3
    remembering = [f for f, _ in scanpath([three_peaks()] * 3, params=IORParams(decay=1.0))]
    assert [f[0].cell for f in remembering] == [(10, 10), (30, 45), (20, 30)]


def test_ior_decays_between_frames_and_inhibits_the_right_place_of_a_coarser_map():
    ior = IORMap((30, 40), frame_shape=(240, 320), decay=0.5)
    ior.reinforce((163.5, 83.5), 1.5)  # frame pixels -> the centre of lattice cell (10, 20)
    assert np.unravel_index(int(np.argmax(ior.values)), ior.values.shape) == (10, 20)
    ior.decay()
    assert ior.values.max() == pytest.approx(0.5, rel=1e-3)
    assert ior.at(np.array([[163.5, 83.5], [0.0, 0.0]])).tolist() == pytest.approx([0.5, 0.0], abs=1e-3)


def test_sampled_fixations_follow_p_fix_and_repeat_with_the_seed():
    saliency = np.array([[1.0, 3.0], [0.0, 0.0]], np.float32)
    draws = [next_fixation(saliency, rng=np.random.default_rng(7)).cell for _ in range(2)]
    assert draws[0] == draws[1]
    rng = np.random.default_rng(0)
    cells = [next_fixation(saliency, rng=rng).cell for _ in range(2000)]
    share = cells.count((0, 1)) / len(cells)
    assert share == pytest.approx(0.75, abs=0.04) and (1, 0) not in cells
    assert next_fixation(np.zeros((3, 3), np.float32)) is None


def test_keypoint_priority_is_equations_5_and_7():
    saliency = np.zeros((20, 20), np.float32)
    saliency[5, 5], saliency[5, 15], saliency[15, 5] = 2.0, 1.0, 1.0
    points = np.array([[5, 5], [15, 5], [5, 15], [15, 15]], float)  # (x, y)
    priority = keypoint_priority(points, saliency)
    np.testing.assert_allclose(priority, [0.5, 0.25, 0.25, 0.0])
    ior = IORMap(saliency.shape, decay=1.0)
    ior.reinforce((5, 5), 1.0)  # the most salient keypoint was just fixated
    inhibited = keypoint_priority(points, saliency, ior=ior)
    assert inhibited[0] < 1e-6 and inhibited[1:3] == pytest.approx([0.5, 0.5], abs=1e-4)
    assert select_keypoints(priority, 2).tolist() == [0, 1]
    assert select_keypoints(priority, 10).tolist() == [0, 1, 2, 3]


def small_swan(root, frames: int = 8):
    """The first ``frames`` frames of the sample swan at 214x120, as a DAVIS folder."""
    for sub, suffix, interpolation in (("frames", ".jpg", cv2.INTER_AREA), ("masks", ".png", cv2.INTER_NEAREST)):
        (root / sub).mkdir(parents=True)
        for index in range(frames):
            image = cv2.imread(f"{SAMPLE}/{sub}/{index:05d}{suffix}")
            cv2.imwrite(
                str(root / sub / f"{index:05d}{suffix}"), cv2.resize(image, (214, 120), interpolation=interpolation)
            )
    return root


def test_fixations_verb_writes_scanpath_csv_and_video(tmp_path):
    out = tmp_path / "fix"
    video = small_swan(tmp_path / "davis-swan")
    code = main(["fixations", "--program", "itti", "--video", str(video), "--per-frame", "2", "--out", str(out)])
    assert code == 0
    with (out / "fixations.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 16 and {row["order"] for row in rows} == {"0", "1"}
    assert all(row["inside"] in ("0", "1") for row in rows)  # every frame has a mask
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fixations"] == 16 and 0.0 <= summary["inside_rate"] <= 1.0
    assert cv2.imread(str(out / "scanpath.png")).shape[1] == 214
    overlay = cv2.VideoCapture(str(next(out.glob("overlay.*"))))
    assert overlay.read()[0]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--per-frame", "0"], "fixations per frame"),
        (["--ior-decay", "1.5"], "[0, 1]"),
        (["--ior-sigma", "0"], "sigma"),
    ],
)
def test_bad_fixation_options_are_one_line_errors(tmp_path, capsys, argv, message):
    try:
        code = main(["fixations", "--video", SAMPLE, *argv, "--out", str(tmp_path / "f")])
    except SystemExit as exited:  # argparse's own check
        code = exited.code
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "f").exists()
