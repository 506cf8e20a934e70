"""Teaching from drawn boxes: the mask estimate, box files, the verb and the API, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

import brainprog
from brainprog.cli import main
from brainprog.datasets.videos import drawn_box, read_box_file
from brainprog.errors import DataError
from brainprog.geometry import box_from_mask
from brainprog.metrics import region_scores
from brainprog.protocol.teaching import read_teaching_frames
from brainprog.tracking.box_masks import MASK_METHODS, estimate_mask
from brainprog.tracking.references import gaze_offset

SWAN = "davis2016-blackswan"


@pytest.fixture(scope="module")
def first(swan):
    return next(iter(swan))


def test_grabcut_finds_a_disk_on_a_textured_background():
    """A red disk on green noise, boxed loosely: GrabCut keeps the disk, the filled box does not."""
    rng = np.random.default_rng(0)
    rgb = np.zeros((120, 160, 3), np.uint8)
    rgb[..., 1] = rng.integers(80, 200, (120, 160))
    yy, xx = np.mgrid[:120, :160]
    disk = (xx - 80) ** 2 + (yy - 60) ** 2 <= 25**2
    rgb[disk] = (220, 30, 30)
    box = (45, 25, 70, 70)
    ious = {method: region_scores(estimate_mask(rgb, box, method=method), disk)["iou"] for method in MASK_METHODS}
    assert ious["grabcut"] > 0.9 > ious["ellipse"] > ious["box"]
    assert (estimate_mask(rgb, box) == estimate_mask(rgb, box)).all()  # seeded: the same mask twice
    outside = estimate_mask(rgb, box)
    assert not outside[:, :45].any() and not outside[:25].any()  # never outside the box


def test_the_mask_estimate_on_the_swan_beats_the_filled_box(first):
    box = first.truth.box
    grabcut = region_scores(estimate_mask(first.rgb, box), first.truth.mask)["iou"]
    filled = region_scores(estimate_mask(first.rgb, box, method="box"), first.truth.mask)["iou"]
    assert grabcut > filled


def test_a_tiny_or_uniform_box_still_gives_a_mask():
    flat = np.full((60, 80, 3), 128, np.uint8)
    for box in ((10, 10, 3, 3), (10, 10, 40, 30)):
        mask = estimate_mask(flat, box)
        assert mask.any() and box_from_mask(mask)[0] >= 10
    with pytest.raises(ValueError, match="unknown mask method"):
        estimate_mask(flat, (1, 1, 5, 5), method="magic")


def test_box_files_otb_and_csv(tmp_path):
    otb = tmp_path / "groundtruth_rect.txt"
    otb.write_text("10,20,30,40\n11\t21\t30\t40\n0,0,0,0\n")
    assert read_box_file(otb) == {0: (10, 20, 30, 40), 1: (11, 21, 30, 40), 2: None}
    table = tmp_path / "boxes.csv"
    table.write_text("frame,x,y,w,h\n3,1,2,3,4\n")
    assert read_box_file(table) == {3: (1, 2, 3, 4)}
    for text, message in (("1,2,x,4\n", "expected four numbers"), ("1,2,3\n", "expected four numbers")):
        otb.write_text(text)
        with pytest.raises(DataError, match=message):
            read_box_file(otb)


def test_drawn_boxes_are_checked():
    assert drawn_box("1,2,3,4", where="--box") == (1, 2, 3, 4)
    for bad in ("1,2,3", "1,2,nan,4", "a,b,c,d", "1,2,0,4", "1,2,3,-4", (1, 2, float("inf"), 4)):
        with pytest.raises(DataError, match="--box: "):
            drawn_box(bad, where="--box")


def test_teaching_frames_from_a_box_record_the_estimate(swan, first):
    frames = read_teaching_frames(swan, (0,), boxes={0: first.truth.box})
    assert frames.taught_from == "grabcut" and frames.boxes == (tuple(map(float, first.truth.box)),)
    assert 0.3 < frames.mask_ious[0] < 1.0 and frames.masks[0].any()
    truth = read_teaching_frames(swan, (0,))
    assert truth.taught_from == "masks" and truth.mask_ious == ()
    assert truth.gaze_offset == pytest.approx(gaze_offset([first.truth.mask]))
    with pytest.raises(DataError, match="no drawn box for teaching frame 1"):
        read_teaching_frames(swan, (0, 1), boxes={0: first.truth.box})
    with pytest.raises(DataError, match="lies outside the 854x480 frame"):
        read_teaching_frames(swan, (0,), boxes={0: (900, 10, 50, 50)})


def test_gaze_offset_is_the_centroid_in_its_box():
    mask = np.zeros((20, 20), bool)
    mask[0:10, 0:2] = True  # a bar on the box's left edge: centroid (0.5, 4.5)
    assert gaze_offset([mask], [(0, 0, 10, 10)]) == pytest.approx(((0.5 - 4.5) / 10, 0.0))
    assert gaze_offset([mask]) == pytest.approx((0.0, 0.0))  # its own box: centred
    assert gaze_offset([np.zeros((4, 4), bool)]) == (0.0, 0.0)


def test_teach_from_one_box_then_track(tmp_path, sample_dir, first, capsys):
    out = tmp_path / "taught"
    box = ",".join(str(v) for v in first.truth.box)
    argv = ["teach", "--video", str(sample_dir / SWAN), "--box", box, "--out", str(out), "--budget-seconds", "1"]
    assert main([*argv, "--no-video", "--seed", "4", "--jobs", "1", "--json", str(tmp_path / "s.json")]) == 0
    printed = capsys.readouterr().out
    assert "masks estimated from boxes by grabcut, IoU" in printed and "given frame 0's drawn box" in printed
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["scored_from_frame"] == 1 and summary["frames"] == 24 and summary["taught_from"] == "grabcut"
    references = json.loads((out / "references.json").read_text())
    assert {"csrt", "kcf", "mil", "frozen box", "frame centre", "oracle: truth box"} <= set(references)
    assert references["oracle: truth box"]["otb_precision_20px"] == 1.0
    model = json.loads((out / "model.json").read_text())
    self_taught = model["meta"]["self_taught_frames"]  # one box: self-training by default
    assert model["meta"]["taught_from"] == "grabcut" and model["meta"]["teaching_frames"] == [0, *self_taught]
    assert self_taught and set(self_taught) <= {1, 4, 7, 10, 13} and "self-training: the tracker's regions" in printed
    again = tmp_path / "again"
    assert (
        main(
            ["track", "--model", str(out), "--video", str(sample_dir / SWAN), "--start-frame", "1", "--no-video"]
            + ["--out", str(again)]
        )
        == 0
    )
    assert json.loads((again / "summary.json").read_text())["scored_frames"] == 24


def test_the_api_teaches_from_a_box_and_tracks_with_the_model(tmp_path, sample_dir, first):
    video = sample_dir / SWAN
    summary = brainprog.teach(
        video,
        box=first.truth.box,
        out=tmp_path / "m",
        budget_seconds=1,
        seed=2,
        jobs=1,
        references=False,
        video_out=False,
    )
    assert summary["scored_from_frame"] == 1 and summary["references"] == {}
    again = brainprog.track(video, model=tmp_path / "m", start_frame=1, box=first.truth.box)
    assert again["frames"] == 24 and again["otb_success_auc"] is not None
    with pytest.raises(brainprog.errors.BrainprogError, match="unknown tracker 'csrtt'"):
        brainprog.track(video, tracker="csrtt")
    with pytest.raises(brainprog.errors.BrainprogError, match="box: a box's width and height"):
        brainprog.teach(video, box=(1, 2, 0, 3), out=tmp_path / "x")
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--box", "900,10,50,50"], "lies outside the 854x480 frame"),
        (["--box", "1,2,0,5"], "width and height must be > 0"),
        (["--box", "nan,2,3,5"], "four finite numbers"),
        (["--box", "1,2,3"], "four finite numbers"),
        (["--boxes", "{boxes}", "--frames", "0-3"], "no box for teaching frame 2 (it has boxes for frames 0-1)"),
        (["--boxes", "{bad}", "--frames", "0"], "expected four numbers"),
        (["--box", "1,2,3,4", "--frames", "0-3"], "--box is one box on one --frame"),
        ([], "give the teaching frames"),
    ],
)
def test_bad_boxes_are_one_line_exit_2_and_nothing_written(tmp_path, sample_dir, capsys, extra, message):
    (tmp_path / "boxes.txt").write_text("10,10,50,50\n12,10,50,50\n")
    (tmp_path / "bad.txt").write_text("10,10,fifty,50\n")
    extra = [e.format(boxes=tmp_path / "boxes.txt", bad=tmp_path / "bad.txt") for e in extra]
    out = tmp_path / "out"
    argv = ["teach", "--video", str(sample_dir / SWAN), "--out", str(out), *extra]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse rejects an option's value itself
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.strip().count("\n") == 0
    assert not out.exists()


@pytest.mark.parametrize("ahead", ["-1", "many", "1001"])
def test_a_bad_self_training_horizon_is_one_error_and_nothing_written(
    tmp_path, sample_dir, run_cli, expect_one_line, ahead
):
    out = tmp_path / "out"
    result = run_cli("teach", "--video", sample_dir / SWAN, "--box", "1,2,30,40", "--self-train", ahead, "--out", out)
    expect_one_line(result, "--self-train", f"self-training looks 0 to 1000 frames ahead, got {ahead!r}")
    assert not out.exists()


def test_a_drawn_start_box_is_what_the_trackers_start_from(tmp_path, sample_dir, first):
    """CSRT started from a box drawn 60 px off the swan tracks something else; written to a folder or
    not, the same box gives the same scores."""
    video = sample_dir / SWAN
    x, y, w, h = first.truth.box
    off = (x + 60, y + 60, w, h)
    truth_start = brainprog.track(video, tracker="csrt", start_frame=1)
    drawn = brainprog.track(video, tracker="csrt", start_frame=1, box=off)
    written = brainprog.track(video, tracker="csrt", start_frame=1, box=off, out=tmp_path / "t")
    assert drawn["otb_success_auc"] < truth_start["otb_success_auc"]
    assert written["otb_success_auc"] == drawn["otb_success_auc"]


def test_no_video_writes_the_scores_and_plots_only(tmp_path, sample_dir, capsys):
    out = tmp_path / "t"
    argv = ["track", "--video", str(sample_dir / SWAN), "--tracker", "kcf", "--no-video", "--plots", "--out", str(out)]
    assert main(argv) == 0
    written = sorted(p.name for p in out.iterdir())
    assert written == sorted(
        ["frames.csv", "summary.json", "trajectory.png", "errors.png", "precision.png", "success.png"]
    )
    assert main(["report", str(out), "--out", str(tmp_path / "r")]) == 0


def test_a_budget_of_generations_gives_the_same_self_trained_model_for_the_same_seed(tmp_path, sample_dir, first):
    """The seconds' budget depends on the machine's load; a number of generations does not, with
    self-training too: its frames are every third ahead that the tracker found, scoring still from frame 1."""
    video = sample_dir / SWAN
    summaries = [
        brainprog.teach(
            video,
            box=first.truth.box,
            out=tmp_path / name,
            generations=2,
            seed=3,
            jobs=1,
            references=False,
            video_out=False,
            self_train=7,
        )
        for name in ("a", "b")
    ]
    models = [json.loads((tmp_path / name / "model.json").read_text()) for name in ("a", "b")]
    assert models[0]["programs"] == models[1]["programs"] and models[0]["box_offsets"] == models[1]["box_offsets"]
    assert models[0]["meta"]["generations"] == 2 and models[0]["meta"]["budget_seconds"] is None
    assert models[0]["meta"]["fitness"]["bu"]["generations"] == 2
    self_taught = models[0]["meta"]["self_taught_frames"]
    assert self_taught and set(self_taught) <= {1, 4, 7} and models[0]["meta"]["teaching_frames"] == [0, *self_taught]
    assert summaries[0]["self_taught_frames"] == self_taught and summaries[0]["scored_from_frame"] == 1
    assert not list((tmp_path / "a").glob("annotated.*"))


def test_the_truth_scores_the_top_of_every_measure(swan):
    """On the swan (a raised neck: its centroid can leave the mask) every measure's best score is an
    oracle's: the truth mask for the box, region and inside measures, the truth centroid for the
    distance to the centroid; and no other reference beats them."""
    from brainprog.tracking.references import reference_trackers
    from brainprog.tracking.scoring import evaluate

    results = {label: evaluate(t, swan, start_frame=10)[1] for label, t in reference_trackers(swan, 10)}
    mask, centroid = results["oracle: truth mask"], results["oracle: truth centroid"]
    assert mask["otb_precision_20px"] == 1.0 and mask["otb_success_auc"] == pytest.approx(20 / 21)
    assert mask["davis_j"] == 1.0 and mask["davis_f"] == 1.0 and mask["inside_rate"] == 1.0
    assert centroid["centroid_precision_20px"] == 1.0 and centroid["centroid_error_px"] == 0.0
    for key in ("otb_precision_20px", "otb_success_auc", "davis_j", "davis_f", "inside_rate"):
        assert all(r[key] <= mask[key] for r in results.values()), key
    assert all(r["centroid_error_px"] >= 0.0 for r in results.values())


def test_the_references_scored_in_one_pass_equal_each_scored_alone(swan, first):
    """score_references decodes the frames once and gives each reference every frame in turn: the
    same scores as evaluating each alone (timing aside). MIL is left out: it draws its samples from a
    random stream OpenCV keeps for the whole process, so a second MIL in one process tracks otherwise
    (a command's MIL, the process's first, is the same run to run)."""
    from brainprog.tracking.references import reference_trackers, score_references
    from brainprog.tracking.scoring import evaluate

    timing = {"seconds", "fps", "tracker"}
    together = score_references(swan, 10, box=first.truth.box, gaze_offset=(0.1, -0.2))
    alone = {
        label: evaluate(tracker, swan, start_frame=10, start_box=first.truth.box, gaze_offset=(0.1, -0.2))[1]
        for label, tracker in reference_trackers(swan, 10, box=first.truth.box)
    }
    assert list(together) == list(alone) and "csrt" in together and "oracle: truth mask" in together
    for label, summary in alone.items():
        if label == "mil":
            continue
        assert {k: v for k, v in together[label].items() if k not in timing} == {
            k: v for k, v in summary.items() if k not in timing
        }, label
