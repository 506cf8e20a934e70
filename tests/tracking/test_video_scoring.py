"""Known-answer tests of every video metric, the plots, the annotated video and the CLI verbs."""

from __future__ import annotations

import csv
import json
import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brainprog.cli import main
from brainprog.datasets.videos import Frame, GroundTruth
from brainprog.metrics import boundary_f, boundary_map, box_iou, box_mask, precision_curve, region_scores, success_curve
from brainprog.records import write_json
from brainprog.tracking.outputs import read_frames_csv, read_summary, write_frames_csv
from brainprog.tracking.plots import errors_figure, precision_figure, save_figure, success_figure, trajectory_figure
from brainprog.tracking.rendering import AnnotatedVideo
from brainprog.tracking.scoring import line_fit, score_frame, summarize, trajectory_stats
from brainprog.tracking.trackers import TrackStep

SHAPE = (8, 8)


def step(position=None, box=None, mask=None, lost=False, index=0, seconds=0.1):
    return TrackStep(index, position, box, mask, lost, seconds, "detect")


def square(x, y, side, shape=SHAPE):
    mask = np.zeros(shape, bool)
    mask[y : y + side, x : x + side] = True
    return mask


def test_box_iou_known_answers():
    assert box_iou((0, 0, 10, 10), (0, 0, 10, 10)) == 1.0
    assert box_iou((0, 0, 10, 10), (5, 0, 10, 10)) == pytest.approx(50 / 150)
    assert box_iou((0, 0, 4, 4), (1, 1, 2, 2)) == pytest.approx(4 / 16)
    assert box_iou((0, 0, 2, 2), (5, 5, 2, 2)) == 0.0
    assert box_iou(None, (0, 0, 1, 1)) == 0.0 and box_iou((0, 0, 0, 0), (0, 0, 0, 0)) == 0.0


def test_box_mask_rounds_and_clips():
    mask = box_mask((6.4, -1, 5, 3), SHAPE)
    assert mask.sum() == 2 * 2 and mask[0:2, 6:8].all()
    assert not box_mask(None, SHAPE).any()


def test_region_scores_half_overlap():
    """P = 4x4 at x 0..3, G = 4x4 at x 2..5: TP 8, FP 8, FN 8 pixels, union 24."""
    scores = region_scores(square(0, 0, 4), square(2, 0, 4))
    assert scores["precision"] == scores["recall"] == scores["f"] == pytest.approx(0.5)
    assert scores["iou"] == pytest.approx(1 / 3)
    assert scores["tp_pct"] == scores["fp_pct"] == scores["fn_pct"] == pytest.approx(100 / 3)


def test_region_scores_degenerate_cases():
    empty = np.zeros(SHAPE, bool)
    both_empty = region_scores(empty, empty)
    assert both_empty["f"] == 0.0 and both_empty["iou"] == 1.0
    assert both_empty["tp_pct"] == both_empty["fp_pct"] == both_empty["fn_pct"] == 0.0
    missed = region_scores(empty, square(0, 0, 2))
    assert missed["f"] == 0.0 and missed["fn_pct"] == 100.0 and missed["iou"] == 0.0
    inside = region_scores(square(1, 1, 2), square(0, 0, 4))  # P within G
    assert inside["precision"] == 1.0 and inside["recall"] == 0.25
    assert inside["f"] == pytest.approx(2 * 0.25 / 1.25) and inside["fn_pct"] == 75.0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.booleans(), min_size=16, max_size=16), st.lists(st.booleans(), min_size=16, max_size=16))
def test_region_shares_add_to_100(predicted, truth):
    p, g = np.array(predicted).reshape(4, 4), np.array(truth).reshape(4, 4)
    scores = region_scores(p, g)
    total = scores["tp_pct"] + scores["fp_pct"] + scores["fn_pct"]
    assert total == pytest.approx(100.0 if (p | g).any() else 0.0)
    assert 0.0 <= scores["f"] <= 1.0 and 0.0 <= scores["iou"] <= 1.0


def test_score_frame_with_mask_truth():
    truth = GroundTruth.from_mask(square(2, 2, 4))  # centroid (3.5, 3.5), box centre (3.5, 3.5)
    score = score_frame(step((6.5, 7.5), box=(2, 2, 4, 4), mask=square(2, 2, 4)), truth, SHAPE)
    assert score.scored and score.centroid_error == pytest.approx(5.0)  # 3-4-5
    assert score.otb_center_error == 0.0 and score.region == "mask"
    assert score.inside is False and score.iou == 1.0 and score.f == 1.0 and score.davis_j == 1.0
    assert score.davis_f == 1.0
    inside = score_frame(step((4.4, 2.0)), truth, SHAPE)
    assert inside.inside is True and inside.iou == 0.0 and inside.f == 0.0
    assert inside.davis_j == 0.0 and inside.davis_f == 0.0  # no region at all
    assert math.isnan(inside.otb_center_error)  # no box


def test_each_convention_judges_what_the_tracker_outputs():
    """An L: a 2x6 bar (x 0..1) plus a 4x2 foot (x 2..5, y 4..5), 20 pixels. Centroid
    (34/20, 66/20) = (1.7, 3.3); box (0, 0, 6, 6) with centre (2.5, 2.5). The true box is a
    perfect OTB answer whatever the shape; its centre is 0.8√2 px from the centroid (gaze)."""
    mask = np.zeros(SHAPE, bool)
    mask[0:6, 0:2] = True
    mask[4:6, 2:6] = True
    truth = GroundTruth.from_mask(mask)
    boxed = score_frame(step((2.5, 2.5), box=(0, 0, 6, 6)), truth, SHAPE)
    assert (boxed.truth_x, boxed.truth_y) == (pytest.approx(1.7), pytest.approx(3.3))
    assert boxed.otb_center_error == 0.0 and boxed.iou == 1.0
    assert boxed.centroid_error == pytest.approx(math.hypot(0.8, 0.8)) and boxed.inside is False
    assert boxed.region == "box" and boxed.davis_j == pytest.approx(20 / 36)
    with_mask = score_frame(step((1.7, 3.3), box=(0, 0, 6, 6), mask=mask), truth, SHAPE)
    # the centroid of an L lies outside it (pixel (2, 3)): the gaze keeps both tests for this reason
    assert with_mask.centroid_error == pytest.approx(0.0) and with_mask.inside is False
    assert with_mask.davis_j == 1.0 and with_mask.otb_center_error == 0.0


def test_score_frame_with_box_truth_and_no_estimate():
    truth = GroundTruth(box=(2, 2, 4, 4))  # centre (3.5, 3.5)
    boxed = score_frame(step((5.4, 3.0), box=(2, 2, 2, 4)), truth, SHAPE)
    assert boxed.inside is True and boxed.iou == pytest.approx(0.5)
    assert boxed.otb_center_error == pytest.approx(1.0)  # box centre (2.5, 3.5)
    assert math.isnan(boxed.davis_j) and math.isnan(boxed.davis_f)  # OTB truth: no mask
    assert boxed.f == pytest.approx(2 / 3) and boxed.tp_pct == pytest.approx(50.0)
    assert score_frame(step((5.6, 3.0)), truth, SHAPE).inside is False
    none = score_frame(step(None, lost=True), truth, SHAPE)
    assert none.scored and math.isnan(none.centroid_error) and none.inside is False
    assert none.iou == 0.0 and none.fn_pct == 100.0


def test_frames_without_truth_are_not_scored():
    score = score_frame(step((1, 1)), GroundTruth(), SHAPE)
    assert not score.scored and score.inside is None and math.isnan(score.centroid_error)
    summary = summarize([score])
    assert summary["frames"] == 1 and summary["scored_frames"] == 0
    assert summary["otb_precision_20px"] is None and summary["inside_rate"] is None
    assert summary["davis_j"] is None and summary["davis_jf"] is None
    assert summary["fps"] == pytest.approx(10.0)


def _pysot_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """pysot's ``overlap_ratio`` (pysot/utils/statistics.py), written from its formula."""
    left = np.maximum(a[:, 0], b[:, 0])
    right = np.minimum(a[:, 0] + a[:, 2] - 1, b[:, 0] + b[:, 2] - 1)
    top = np.maximum(a[:, 1], b[:, 1])
    bottom = np.minimum(a[:, 1] + a[:, 3] - 1, b[:, 1] + b[:, 3] - 1)
    intersect = np.maximum(0, right - left + 1) * np.maximum(0, bottom - top + 1)
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - intersect
    return np.clip(intersect / union, 0, 1)


def test_otb_measures_match_pysot_on_a_fixed_example():
    """Six frames, truth and estimate boxes; pysot's success (IoU > t, t = 0:0.05:1) and precision
    (centre x + (w - 1)/2 distance <= t px, t = 0..50) computed from its formulas."""
    truth = np.array(
        [[10, 10, 40, 30], [12, 10, 40, 30], [14, 11, 42, 30], [20, 12, 44, 32], [30, 14, 44, 32], [40, 15, 40, 30]],
        float,
    )
    found = np.array(
        [[10, 10, 40, 30], [15, 12, 38, 28], [30, 15, 40, 30], [60, 40, 30, 20], [31, 10, 50, 40], [10, 60, 40, 30]],
        float,
    )
    shape = (120, 160)
    scores = [
        score_frame(step(None, box=tuple(f), index=i), GroundTruth(box=tuple(t)), shape)
        for i, (t, f) in enumerate(zip(truth, found))
    ]
    summary = summarize(scores)
    iou = _pysot_overlap(truth, found)
    thresholds = np.arange(0, 1.05, 0.05)
    success = np.array([np.mean(iou > t) for t in thresholds])
    assert summary["otb_success_curve"] == pytest.approx(success.tolist())
    assert summary["otb_success_auc"] == pytest.approx(success.mean())
    assert summary["otb_success_rate"] == pytest.approx(np.mean(iou > 0.5))
    centre = lambda b: np.stack([b[:, 0] + (b[:, 2] - 1) / 2, b[:, 1] + (b[:, 3] - 1) / 2], axis=1)  # noqa: E731
    distance = np.linalg.norm(centre(truth) - centre(found), axis=1)
    precision = np.array([np.mean(distance <= t) for t in np.arange(0, 51)])
    assert summary["otb_precision_curve"] == pytest.approx(precision.tolist())
    assert summary["otb_precision_20px"] == pytest.approx(precision[20])
    assert summary["otb_center_error_px"] == pytest.approx(distance.mean())


def _davis_boundary_reference(foreground: np.ndarray, truth: np.ndarray, bound_th: float = 0.008) -> float:
    """The DAVIS toolkit's ``f_measure`` (davis2017 evaluation, from Perazzi et al.), written from its
    formula with scikit-image's disk (the dilation by SciPy: the disk is symmetric)."""
    from scipy.ndimage import binary_dilation
    from skimage.morphology import disk

    def seg2bmap(seg):
        e, s_, se = np.zeros_like(seg), np.zeros_like(seg), np.zeros_like(seg)
        e[:, :-1], s_[:-1, :], se[:-1, :-1] = seg[:, 1:], seg[1:, :], seg[1:, 1:]
        b = seg ^ e | seg ^ s_ | seg ^ se
        b[-1, :], b[:, -1] = seg[-1, :] ^ e[-1, :], seg[:, -1] ^ s_[:, -1]
        b[-1, -1] = 0
        return b

    bound_pix = np.ceil(bound_th * np.linalg.norm(foreground.shape))
    fg, gt = seg2bmap(foreground), seg2bmap(truth)
    fg_dil, gt_dil = (binary_dilation(b, structure=disk(int(bound_pix))) for b in (fg, gt))
    n_fg, n_gt = fg.sum(), gt.sum()
    if n_fg == 0 and n_gt > 0:
        precision, recall = 1, 0
    elif n_fg > 0 and n_gt == 0:
        precision, recall = 0, 1
    elif n_fg == 0 and n_gt == 0:
        precision, recall = 1, 1
    else:
        precision, recall = (fg & gt_dil).sum() / n_fg, (gt & fg_dil).sum() / n_gt
    return 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)


def test_davis_boundary_f_matches_the_benchmark_formula():
    """Ellipses and a ring at 854x480 (tolerance 8 px) and at 64x48 (1 px), against the reference."""
    for shape in ((480, 854), (48, 64)):
        h, w = shape
        yy, xx = np.mgrid[:h, :w]
        truth = ((xx - w * 0.45) / (w * 0.2)) ** 2 + ((yy - h * 0.5) / (h * 0.3)) ** 2 <= 1
        shifted = ((xx - w * 0.48) / (w * 0.22)) ** 2 + ((yy - h * 0.52) / (h * 0.25)) ** 2 <= 1
        ring = shifted & ~(((xx - w * 0.48) / (w * 0.1)) ** 2 + ((yy - h * 0.52) / (h * 0.1)) ** 2 <= 1)
        far = ((xx - w * 0.85) / (w * 0.05)) ** 2 + ((yy - h * 0.2) / (h * 0.05)) ** 2 <= 1
        empty = np.zeros(shape, bool)
        for predicted in (truth, shifted, ring, far, empty):
            assert boundary_f(predicted, truth) == pytest.approx(_davis_boundary_reference(predicted, truth))
        assert boundary_f(empty, empty) == 1.0 and boundary_f(truth, truth) == 1.0
        assert boundary_f(far, truth) == 0.0 and 0.0 < boundary_f(shifted, truth) < 1.0
    rng = np.random.default_rng(1)
    for _ in range(40):  # blobs of every size, touching the borders or not
        h, w = rng.integers(20, 160, 2)
        a, b = (cv2.GaussianBlur(rng.random((h, w)), (0, 0), rng.uniform(1, 6)) > 0.5 for _ in range(2))
        assert boundary_f(a, b) == pytest.approx(_davis_boundary_reference(a, b), abs=1e-12)


def test_the_boundary_map_of_the_masks_box_is_the_whole_frames():
    """boundary_map looks only around the mask's box: the same map as seg2bmap on the whole frame,
    for blobs anywhere (touching each border, a single pixel in a corner, nothing)."""
    rng = np.random.default_rng(2)
    masks = [np.zeros((30, 40), bool), np.eye(30, 40, dtype=bool)]
    for corner in ((0, 0), (0, -1), (-1, 0), (-1, -1)):
        single = np.zeros((30, 40), bool)
        single[corner] = True
        masks.append(single)
    for _ in range(60):
        h, w = rng.integers(2, 120, 2)
        masks.append(cv2.GaussianBlur(rng.random((h, w)), (0, 0), rng.uniform(0.5, 6)) > rng.uniform(0.3, 0.7))
    for mask in masks:
        e, s_, se = np.zeros_like(mask), np.zeros_like(mask), np.zeros_like(mask)
        e[:, :-1], s_[:-1, :], se[:-1, :-1] = mask[:, 1:], mask[1:, :], mask[1:, 1:]
        whole = mask ^ e | mask ^ s_ | mask ^ se
        whole[-1, :], whole[:, -1] = mask[-1, :] ^ e[-1, :], mask[:, -1] ^ s_[:, -1]
        whole[-1, -1] = False
        assert np.array_equal(boundary_map(mask), whole)


def test_precision_and_success_curves():
    curve = precision_curve([0.0, 10.0, 25.0, math.nan])
    assert len(curve) == 51
    assert (curve[0], curve[10], curve[20], curve[25], curve[50]) == (0.25, 0.5, 0.5, 0.75, 0.75)
    success = success_curve([1.0, 0.62, 0.42, 0.0])
    # > t for t = 0..0.40: 3 of 4 (9 thresholds); 0.45..0.60: 2 (4); 0.65..0.95: 1 (7); 1.0: 0.
    assert success.mean() == pytest.approx((9 * 0.75 + 4 * 0.5 + 7 * 0.25) / 21)
    assert success[10] == 0.5
    assert not precision_curve([]).any() and not success_curve([]).any()


def test_trajectory_stats_known_answers():
    stats = trajectory_stats([(0, 0), (2, 0), (4, 6), (math.nan, math.nan)])
    assert stats["n"] == 3 and stats["mean"] == [2.0, 2.0]
    assert stats["min"] == [0.0, 0.0] and stats["max"] == [4.0, 6.0]
    assert np.allclose(stats["cov"], [[4.0, 6.0], [6.0, 12.0]])
    assert trajectory_stats([(1, 2)])["cov"] == [[0.0, 0.0], [0.0, 0.0]]
    assert trajectory_stats([])["mean"] is None


def test_line_fit_known_answers():
    exact = line_fit([(0, 1), (1, 3), (2, 5)])
    assert exact["slope"] == pytest.approx(2.0) and exact["intercept"] == pytest.approx(1.0)
    assert exact["rms_residual"] == pytest.approx(0.0, abs=1e-12)
    noisy = line_fit([(0, 0), (1, 2), (2, 1)])
    assert noisy["slope"] == pytest.approx(0.5) and noisy["intercept"] == pytest.approx(0.5)
    assert noisy["rms_residual"] == pytest.approx(math.sqrt(0.5))
    vertical = line_fit([(3, 0), (3, 5), (3, 9)])
    assert vertical["slope"] is None and vertical["rms_residual"] == 0.0
    assert line_fit([])["rms_residual"] is None


def test_summarize_sequence():
    truth = GroundTruth(box=(0, 0, 10, 10))  # centre (4.5, 4.5)
    shape = (40, 40)
    steps = [
        step((4.5, 4.5), box=(0, 0, 10, 10), index=0),
        step((4.5, 19.5), box=(0, 15, 10, 10), index=1),  # 15 px off, IoU 0
        step((34.5, 4.5), box=(0, 5, 10, 10), index=2),  # 30 px off, IoU 1/3
        step(None, lost=True, index=3),
    ]
    summary = summarize([score_frame(s, truth, shape) for s in steps])
    assert summary["frames"] == summary["scored_frames"] == 4
    assert summary["otb_precision_20px"] == 0.75  # box centres 0, 15 and 5 px off, then lost
    assert summary["centroid_precision_20px"] == 0.5
    assert summary["centroid_error_px"] == pytest.approx(15.0)  # over 3 estimates
    assert summary["otb_center_error_px"] == pytest.approx((0 + 15 + 5) / 3)
    assert summary["inside_rate"] == 0.25
    assert summary["otb_success_rate"] == 0.25
    assert summary["otb_mean_iou"] == pytest.approx((1 + 0 + 1 / 3 + 0) / 4)
    assert summary["lost_frames"] == 1 and summary["lost_rate"] == 0.25
    assert summary["first_estimate_frame"] == 0 and summary["modes"] == {"detect": 4}
    assert summary["fps"] == pytest.approx(10.0) and summary["davis_j"] is None
    assert summary["scorer"] == "otb-davis-gaze/2" and summary["davis_region"] == "box"
    assert summary["trajectory"]["n"] == 3 and summary["truth_trajectory"]["cov"] == [[0, 0], [0, 0]]
    assert summary["mean_f"] == pytest.approx((1 + 0 + 0.5 + 0) / 4)


def test_empty_sequence_is_defined():
    summary = summarize([])
    assert summary["frames"] == 0 and summary["fps"] is None and summary["lost_rate"] is None
    assert summary["mean_f"] is None and summary["trajectory"]["n"] == 0
    assert summary["first_estimate_frame"] is None


def test_files_plots_and_annotated_video(tmp_path):
    truth = GroundTruth.from_mask(square(10, 10, 8, (48, 64)))
    frames = [Frame(i, np.full((48, 64, 3), 90, np.uint8), truth) for i in range(6)]
    steps = [
        step((13.5 + i, 13.5), box=(10 + i, 10, 8, 8), mask=square(10 + i, 10, 8, (48, 64)), index=i, lost=i == 5)
        for i in range(6)
    ]
    scores = [score_frame(s, f.truth, (48, 64)) for s, f in zip(steps, frames)]
    summary = summarize(scores)
    write_frames_csv(scores, tmp_path / "frames.csv")
    rows = list(csv.DictReader((tmp_path / "frames.csv").open()))
    assert len(rows) == 6 and rows[2]["centroid_error"] == "2" and rows[5]["lost"] == "1"
    assert rows[0]["box_w"] == "8" and rows[0]["davis_j"] == "1" and rows[0]["davis_f"] == "1"
    assert rows[5]["davis_j"] == "0" and rows[2]["otb_center_error"] == "2"
    write_json(tmp_path / "s.json", {"x": math.nan, **summary})
    assert json.loads((tmp_path / "s.json").read_text())["x"] is None
    table = read_frames_csv(tmp_path / "frames.csv")
    save_figure(trajectory_figure(table, title="t", size=(64, 48)), tmp_path / "t.png")
    save_figure(errors_figure(table, title="e"), tmp_path / "e.png")
    save_figure(precision_figure({"square": [summary]}, title="p"), tmp_path / "p.png")
    save_figure(success_figure({"square": [summary]}, title="s"), tmp_path / "u.png")
    video = AnnotatedVideo(tmp_path / "a", tmp_path / "s.png", size=(64, 48), frames=6, strip_frames=5)
    for frame, s in zip(frames, steps):
        video.add(frame, s)
    video.close()
    for name in ("t.png", "e.png", "p.png", "u.png"):
        assert cv2.imread(str(tmp_path / name)) is not None
    assert video.video_path.suffix in (".mp4", ".webm") and video.codec in ("H.264", "VP8")
    capture = cv2.VideoCapture(str(video.video_path))
    count = 0
    while capture.read()[0]:
        count += 1
    capture.release()
    assert count == 6
    strip = cv2.imread(str(tmp_path / "s.png"))
    assert strip.shape[1] == 4 * 320 and strip.shape[0] > 2 * 240  # 5 thumbnails, rows of 4, a legend band


# -- CLI --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, message",
    [
        (["track", "--video", "{tmp}/missing", "--tracker", "csrt"], "no such video file"),
        (["bench-trackers", "--videos", "{tmp}", "--trackers", "kcf"], "no sequence"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)  # the default output folder would be under here: nothing may be written
    (tmp_path / "videos").mkdir()
    code = main([a.format(tmp=tmp_path / "videos") for a in argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["videos"]


def test_cli_rejects_bad_kgain_and_resolution(tmp_path, capsys):
    for flag, value in (("--kgain", "1.5"), ("--resolution", "854by480")):
        with pytest.raises(SystemExit) as exc:
            main(["track", "--video", str(tmp_path), flag, value])
        assert exc.value.code == 2
    assert "--kgain: expected a number in [0, 1]" in capsys.readouterr().err


def test_a_first_scorer_track_folder_still_loads_and_reports(tmp_path, capsys):
    """A folder written before the OTB / DAVIS / gaze conventions: its gaze measures are renamed, what
    it never measured is undefined, and ``report`` draws it."""
    truth = GroundTruth.from_mask(square(10, 10, 8, (48, 64)))
    steps = [step((13.5 + i, 13.5), box=(10 + i, 10, 8, 8), index=i) for i in range(4)]
    scores = [score_frame(s, truth, (48, 64)) for s in steps]
    folder = tmp_path / "old"
    folder.mkdir()
    write_frames_csv(scores, folder / "frames.csv")
    table = read_frames_csv(folder / "frames.csv")
    old = table.drop(columns=["otb_center_error", "davis_f", "region"]).rename(
        columns={"centroid_error": "center_error", "davis_j": "j"}
    )
    old.to_csv(folder / "frames.csv", index=False)
    first = {"sequence": "square", "tracker": "closed", "frames": 4, "scored_frames": 4, "skipped": 0}
    first |= {"precision_20px": 1.0, "mean_center_error_px": 1.5, "success_rate": 1.0, "success_auc": 0.9}
    first |= {"inside_rate": 1.0, "davis_j": 0.8, "fps": 50.0, "lost_frames": 0, "first_estimate_frame": 0}
    write_json(folder / "summary.json", first)
    summary = read_summary(folder / "summary.json")
    assert summary["centroid_precision_20px"] == 1.0 and summary["centroid_error_px"] == 1.5
    assert summary["otb_success_auc"] == 0.9 and summary["otb_precision_20px"] is None
    assert summary["davis_f"] is None and summary["scorer"].startswith("first")
    again = read_frames_csv(folder / "frames.csv")
    assert again["centroid_error"].notna().all() and again["otb_center_error"].isna().all()
    assert main(["report", str(folder), "--out", str(tmp_path / "report")]) == 0
    assert (tmp_path / "report" / "report.html").is_file()
