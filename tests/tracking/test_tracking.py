"""Trackers on real synthetic videos written to disk, with a tiny real detector."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from brainprog.ads.saliency import Detection
from brainprog.cli import main
from brainprog.datasets.videos import Frame, GroundTruth, open_video
from brainprog.errors import DataError
from brainprog.tracking.detectors import measure
from brainprog.tracking.reacquisition import Reacquisition
from brainprog.tracking.scoring import evaluate
from brainprog.tracking.tables import TABLE_COLUMNS
from brainprog.tracking.trackers import make_tracker, track

WIDTH, HEIGHT, SIDE = 320, 240, 15


class BrightDetector:
    """Saliency = grey level at half resolution; proto-object = the connected region brighter
    than ``threshold`` that holds the brightest pixel (empty when nothing is that bright)."""

    def __init__(self, threshold: float = 180.0):
        self.threshold = threshold
        self.calls = 0

    def detect(self, rgb):
        self.calls += 1
        grey = rgb.astype(np.float32).mean(axis=2)
        height, width = grey.shape
        saliency = cv2.resize(grey, (max(1, width // 2), max(1, height // 2)), interpolation=cv2.INTER_AREA) / 255.0
        py, px = np.unravel_index(int(np.argmax(grey)), grey.shape)
        above = (grey >= self.threshold).astype(np.uint8)
        if above[py, px]:
            _, labels = cv2.connectedComponents(above, connectivity=8)
            proto = labels == labels[py, px]
        else:
            proto = np.zeros(grey.shape, bool)
        return Detection(saliency, proto, (int(px), int(py)), float(np.abs(saliency).max()), False)


def background(seed: int = 0) -> np.ndarray:
    """A smooth random texture in [40, 120]."""
    rng = np.random.default_rng(seed)
    noise = cv2.resize(
        rng.uniform(40, 120, (HEIGHT // 8, WIDTH // 8)).astype(np.float32),
        (WIDTH, HEIGHT),
        interpolation=cv2.INTER_CUBIC,
    )
    return np.clip(noise, 40, 120).astype(np.uint8)


def draw(centres, distractors=None, seed: int = 0):
    """Frames (RGB) and masks with a bright square centred at each ``centres`` entry (None =
    absent); ``distractors`` maps frame index to the centre of a brighter second square."""
    bg = background(seed)
    frames, masks = [], []
    for index, c in enumerate(centres):
        image = np.dstack([bg, bg, bg]).copy()
        mask = np.zeros((HEIGHT, WIDTH), bool)
        if c is not None:
            x0, y0 = int(round(c[0] - (SIDE - 1) / 2)), int(round(c[1] - (SIDE - 1) / 2))
            image[y0 : y0 + SIDE, x0 : x0 + SIDE] = (230, 220, 200)
            mask[y0 : y0 + SIDE, x0 : x0 + SIDE] = True
        if distractors and index in distractors:
            d = distractors[index]
            x0, y0 = int(round(d[0] - (SIDE - 1) / 2)), int(round(d[1] - (SIDE - 1) / 2))
            image[y0 : y0 + SIDE, x0 : x0 + SIDE] = 255
        frames.append(image)
        masks.append(mask)
    return frames, masks


def write_davis(folder: Path, centres, distractors=None, seed: int = 0) -> Path:
    """Write a DAVIS-layout sequence (JPEG frames, PNG masks) and return its folder."""
    (folder / "frames").mkdir(parents=True)
    (folder / "masks").mkdir()
    frames, masks = draw(centres, distractors, seed)
    for i, (rgb, mask) in enumerate(zip(frames, masks)):
        cv2.imwrite(
            str(folder / "frames" / f"{i:05d}.jpg"),
            cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
            [cv2.IMWRITE_JPEG_QUALITY, 95],
        )
        cv2.imwrite(str(folder / "masks" / f"{i:05d}.png"), mask.astype(np.uint8) * 255)
    return folder


def linear_path(n, start=(30.0, 30.0), velocity=(4.0, 2.0)):
    return [(start[0] + velocity[0] * t, start[1] + velocity[1] * t) for t in range(n)]


def errors_of(steps, centres):
    return [
        math.dist(s.position, c) if (s.position is not None and c is not None) else math.nan
        for s, c in zip(steps, centres)
    ]


def run(tracker, frames):
    return [step for _, step in track(tracker, frames)]


def in_memory(frames, masks):
    return [Frame(i, rgb, GroundTruth.from_mask(m)) for i, (rgb, m) in enumerate(zip(frames, masks))]


def test_open_loop_follows_square_on_disk(tmp_path):
    centres = linear_path(20)
    source = open_video(write_davis(tmp_path / "square", centres))
    scores, summary = evaluate(make_tracker("open", BrightDetector()), source)
    assert summary["frames"] == 20 and summary["lost_frames"] == 0
    assert summary["centroid_error_px"] < 1.0 and summary["otb_center_error_px"] < 1.0
    assert summary["otb_precision_20px"] == 1.0 and summary["inside_rate"] == 1.0
    assert summary["otb_success_rate"] == 1.0 and summary["davis_j"] > 0.9 and summary["davis_f"] > 0.9


def test_bp_tracker_needs_no_initial_box():
    """Before the object appears a BP tracker is lost with no position; then it finds it."""
    centres = [None, None] + linear_path(4)
    steps = run(make_tracker("closed", BrightDetector()), in_memory(*draw(centres)))
    assert [s.lost for s in steps] == [True, True, False, False, False, False]
    assert steps[0].position is None and steps[1].position is None
    assert math.dist(steps[2].position, centres[2]) < 0.5


def test_closed_loop_matches_equations_11_to_13():
    """Three centroids (10, 20), (20, 20), (20, 40) with kGain 0.25, k0 = 1, by hand:
    r0 = m0; kW1 = 1/2 + 1/4 -> r1 = (17.5, 20); k2 = 1/2, kW2 = 1/3 + 1/4 = 7/12 ->
    r2 = (17.5 + 7/12 * 2.5, 20 + 7/12 * 20)."""
    frames, _ = draw([(10, 20), (20, 20), (20, 40)])
    tracker = make_tracker("closed", BrightDetector(), kgain=0.25)
    steps = run(tracker, in_memory(frames, _))
    expected = [(10.0, 20.0), (17.5, 20.0), (17.5 + 7 / 12 * 2.5, 20.0 + 7 / 12 * 20.0)]
    for step, want in zip(steps, expected):
        assert step.position == pytest.approx(want, abs=1e-9)
    assert tracker.filter._k == pytest.approx([1 / 3, 1 / 3])
    # The box is the proto-object's bounding box, not the filtered one.
    assert steps[2].box == (13, 33, SIDE, SIDE)


def test_closed_loop_kgain_one_overshoots_and_zero_averages():
    frames, masks = draw([(20, 30), (40, 30), (40, 30)])
    mean = run(make_tracker("closed", BrightDetector(), kgain=0.0), in_memory(frames, masks))
    assert mean[1].position[0] == pytest.approx(30.0)  # kW = 1/2: running mean
    assert mean[2].position[0] == pytest.approx(30 + 10 / 3)  # kW = 1/3
    with pytest.raises(ValueError):
        make_tracker("closed", BrightDetector(), kgain=1.5)


def test_kalman_learns_constant_velocity_and_coasts():
    centres = linear_path(16)
    visible = centres[:12] + [None] * 4  # the square vanishes for the last 4 frames
    frames, masks = draw(visible)
    tracker = make_tracker("kalman", BrightDetector())
    steps = run(tracker, in_memory(frames, masks))
    assert tracker.filter.velocity == pytest.approx((4.0, 2.0), abs=0.3)
    assert all(s.lost for s in steps[12:]) and not any(s.lost for s in steps[:12])
    coast = errors_of(steps[12:], centres[12:])
    assert max(coast) < 3.0
    # The closed loop holds its last position instead, so its error grows with the motion.
    held = run(make_tracker("closed", BrightDetector()), in_memory(frames, masks))
    assert errors_of(held[15:], centres[15:])[0] > 15.0


def _occlusion_video():
    before = linear_path(10, start=(30, 30))
    after = linear_path(8, start=(280, 200), velocity=(-3, -1))
    return before + [None] * 5 + after


@pytest.mark.parametrize("name", ["closed", "kalman"])
def test_reacquisition_recovers_after_disappearance(tmp_path, name):
    centres = _occlusion_video()
    source = open_video(write_davis(tmp_path / "occlusion", centres))
    steps = run(make_tracker(name, BrightDetector(), reacquire=True), source)
    assert [s.lost for s in steps[10:15]] == [True] * 5
    assert steps[15].mode == "saccade" and not steps[15].lost
    recovered = errors_of(steps[15:], centres[15:])
    assert recovered[0] < 1.0 and max(recovered) < 4.0
    # Without re-acquisition the filter only drifts towards the new place.
    plain = run(make_tracker(name, BrightDetector()), source)
    assert errors_of(plain[15:16], centres[15:16])[0] > 20.0


def test_window_search_ignores_a_far_brighter_distractor():
    centres = linear_path(14)
    distractors = {i: (280.0, 200.0) for i in range(8, 11)}
    frames, masks = draw(centres, distractors)
    steps = run(make_tracker("closed", BrightDetector(), reacquire=True), in_memory(frames, masks))
    assert [s.mode for s in steps[8:11]] == ["window"] * 3
    assert max(errors_of(steps, centres)[8:11]) < 6.0
    opened = run(make_tracker("open", BrightDetector()), in_memory(frames, masks))
    assert min(errors_of(opened, centres)[8:11]) > 50.0


def test_window_search_at_a_reduced_scale():
    """Windows resized by crop_scale go to crop_detector; the result maps back to the frame."""
    centres = linear_path(12)
    frames, masks = draw(centres, {i: (280.0, 200.0) for i in range(8, 10)})
    native = BrightDetector()
    tracker = make_tracker("open", BrightDetector(), reacquire=True, crop_detector=native, crop_scale=(0.5, 0.5))
    steps = run(tracker, in_memory(frames, masks))
    assert [s.mode for s in steps[8:10]] == ["window"] * 2 and native.calls == 2
    assert max(errors_of(steps, centres)[8:10]) < 1.5
    assert steps[8].mask.shape == (HEIGHT, WIDTH)


def test_reacquisition_gives_up_when_nothing_is_salient():
    """With the square gone, the saccade finds nothing above the collapse level: lost, and the
    IOR map is raised where the tracker looked."""
    frames, masks = draw(linear_path(4) + [None] * 2)
    tracker = make_tracker("open", BrightDetector(), reacquire=True, reacquisition=Reacquisition(collapse=0.9))
    steps = run(tracker, in_memory(frames, masks))
    assert [s.mode for s in steps] == ["detect"] * 4 + ["lost"] * 2
    assert steps[-1].position == pytest.approx(linear_path(4)[-1], abs=0.5)
    assert tracker.reacquirer._ior.values.max() > 0.5


def test_measure_centroid_and_box():
    mask = np.zeros((10, 10), bool)
    mask[2:4, 3:7] = True
    found = measure(mask, 1.0)
    assert found.position == pytest.approx((4.5, 2.5)) and found.box == (3, 2, 4, 2)
    assert measure(np.zeros((4, 4), bool), 1.0) is None
    assert measure(mask, 0.0) is None and measure(mask, float("nan")) is None


@pytest.mark.parametrize("name", ["mil", "csrt", "kcf"])
def test_opencv_baselines_run_from_the_first_box(tmp_path, name):
    centres = linear_path(8, velocity=(2.0, 1.0))
    source = open_video(write_davis(tmp_path / "square", centres))
    steps = run(make_tracker(name), source)
    assert steps[0].mode == "init" and steps[0].box == (23, 23, SIDE, SIDE)
    assert all(s.position is not None and s.seconds > 0 for s in steps)
    if name == "csrt":
        assert max(errors_of(steps, centres)) < 4.0


def test_baseline_without_first_box_is_a_data_error(tmp_path):
    source = open_video(write_davis(tmp_path / "late", [None] + linear_path(3)))
    with pytest.raises(DataError, match=r"late.*'csrt' needs an initial box.*frame \(0\)"):
        run(make_tracker("csrt"), source)


def test_make_tracker_rejects_unknown_names_and_missing_detector():
    with pytest.raises(ValueError, match="unknown tracker"):
        make_tracker("meanshift")
    with pytest.raises(ValueError, match="needs a detector"):
        make_tracker("open")


def test_itti_detector_tracks_a_shared_davis_sequence(shared_data):
    detectors = pytest.importorskip("brainprog.tracking.detectors")
    source = open_video(shared_data / "videos" / "davis2016-blackswan")
    frames = [frame for frame, _ in zip(source, range(4))]
    tracker = make_tracker("closed", detectors.resolve_detector("itti"), reacquire=True)
    steps = run(tracker, frames)
    assert all(s.position is not None and s.box is not None for s in steps)
    assert all(s.mask.shape == (480, 854) for s in steps)


# -- the track and bench-trackers verbs on a synthetic square ---------------------------------


def test_track_verb_with_a_baseline(tmp_path, capsys):
    video = write_davis(tmp_path / "square", linear_path(8, velocity=(2.0, 1.0)))
    out = tmp_path / "out"
    code = main(
        [
            "track",
            "--video",
            str(video),
            "--tracker",
            "csrt",
            "--out",
            str(out),
            "--json",
            str(tmp_path / "summary.json"),
            "--plots",
        ]
    )
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in TABLE_COLUMNS:
        assert key in summary
    assert summary["frames"] == 8 and summary["otb_precision_20px"] == 1.0
    for name in (
        "frames.csv",
        "summary.json",
        "trajectory.png",
        "errors.png",
        "precision.png",
        "success.png",
        "strip.png",
    ):
        assert (out / name).is_file(), name
    assert len(list(out.glob("annotated.*"))) == 1
    printed = capsys.readouterr().out
    assert "square · csrt" in printed and "OTB box    precision@20px 1.000" in printed


def test_plain_track_draws_no_plot_and_imports_no_matplotlib_or_pandas(tmp_path):
    """Without ``--plots`` the figures are left to ``brainprog report``: ``track`` never loads matplotlib."""
    video = write_davis(tmp_path / "square", linear_path(4))
    out = tmp_path / "out"
    code = (
        "import sys; from brainprog.cli.main import main; "
        f"main(['track', '--video', {str(video)!r}, '--tracker', 'kcf', '--out', {str(out)!r}]); "
        "print(sorted(m for m in ('matplotlib', 'pandas') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert done.stdout.strip().splitlines()[-1] == "[]"
    assert sorted(p.name for p in out.iterdir() if p.suffix != ".webm" and p.suffix != ".mp4") == [
        "frames.csv",
        "strip.png",
        "summary.json",
    ]


def test_track_verb_with_the_itti_program(tmp_path, capsys):
    pytest.importorskip("brainprog.tracking.detectors")
    video = write_davis(tmp_path / "square", linear_path(4))
    code = main(
        [
            "track",
            "--program",
            "itti",
            "--video",
            str(video),
            "--tracker",
            "closed",
            "--reacquire",
            "--kgain",
            "0.4",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    assert code == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["kgain"] == 0.4 and summary["reacquire"] is True and summary["frames"] == 4


def test_bench_trackers_writes_tables(tmp_path, capsys):
    videos = tmp_path / "videos"
    write_davis(videos / "a", linear_path(5, velocity=(2.0, 1.0)))
    write_davis(videos / "b", linear_path(5, start=(60, 50), velocity=(-2.0, 1.0)), seed=1)
    out = tmp_path / "bench"
    assert main(["bench-trackers", "--videos", str(videos), "--trackers", "mil", "csrt", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "trackers.csv").open()))
    references = ["frozen box", "frame centre", "oracle: truth box", "oracle: truth centroid", "oracle: truth mask"]
    names = ["mil", "csrt", *references]
    assert [(r["sequence"], r["tracker"]) for r in rows] == [(s, n) for s in "ab" for n in names]
    means = list(csv.DictReader((out / "trackers_summary.csv").open()))
    assert [(r["sequence"], r["tracker"]) for r in means] == [("mean", n) for n in names]
    csrt = [float(r["otb_precision_20px"]) for r in rows if r["tracker"] == "csrt"]
    assert float(means[1]["otb_precision_20px"]) == pytest.approx((csrt[0] + csrt[1]) / 2)
    oracle = means[names.index("oracle: truth box")]
    assert float(oracle["otb_precision_20px"]) == 1.0 and float(oracle["otb_success_auc"]) == pytest.approx(20 / 21)
    assert (out / "runs" / "a" / "oracle_truth_box" / "summary.json").is_file()
    markdown = (out / "trackers.md").read_text()
    assert "## Means over 2 sequences" in markdown and "| mean | csrt |" in markdown
