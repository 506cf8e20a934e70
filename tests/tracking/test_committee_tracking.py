"""A committee drives a BP tracker: ``track --program COMMITTEE`` and :func:`brainprog.track`, scored as every
tracker is (the live stream's test is in test_live.py)."""

import json

import cv2
import numpy as np

import brainprog
from brainprog.cli import main
from brainprog.programs.committee import Committee, committee_from_dict, committee_to_dict
from brainprog.programs.files import load_program_file
from brainprog.tracking.trackers import BPTracker, chosen_tracker, track


def test_the_tracker_chosen_for_a_committee_runs_it_as_its_detector(horse_committee, swan):
    tracker, settings = chosen_tracker("open", swan.size, program=str(horse_committee))
    committee = load_program_file(horse_committee)
    assert isinstance(tracker, BPTracker) and isinstance(tracker.detector.committee, Committee)
    assert settings["program"] == str(horse_committee) and settings["resolution"] == [160, 120]
    assert settings["committee"] == committee_to_dict(committee)
    assert committee_from_dict(settings["committee"]).weights == (2.0, 1.0, 1.0, 1.0, 1.0)
    frame, step = next(iter(track(tracker, swan)))
    small = cv2.resize(frame.rgb, (160, 120), interpolation=cv2.INTER_AREA)
    expected = cv2.resize(
        committee.detect(small).proto_object.astype(np.uint8), swan.size, interpolation=cv2.INTER_NEAREST
    )
    np.testing.assert_array_equal(step.mask, expected.astype(bool))


def test_track_verb_and_api_score_a_committee_as_every_tracker(horse_committee, swan, tmp_path, capsys):
    out = tmp_path / "track"
    argv = ["track", "--program", str(horse_committee), "--video", str(swan.path), "--tracker", "open"]
    assert main([*argv, "--no-video", "--out", str(out)]) == 0
    assert f"open (program {horse_committee})" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == summary["scored_frames"] == len(swan)
    assert summary["committee"]["rule"] == "mean" and len(summary["committee"]["members"]) == 5
    api = brainprog.track(swan.path, program=horse_committee, tracker="open")
    for key in ("otb_precision_20px", "otb_success_auc", "davis_j", "davis_f", "inside_rate", "lost_frames"):
        assert summary[key] == api[key], key
    assert 0.0 <= summary["davis_j"] <= 1.0


def test_a_committee_tracker_reacquires_and_takes_the_neural_field(horse_committee, swan, tmp_path):
    out = tmp_path / "track"
    argv = ["track", "--program", str(horse_committee), "--video", str(swan.path), "--reacquire", "--field"]
    assert main([*argv, "--no-video", "--out", str(out), "--json", str(tmp_path / "s.json")]) == 0
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["reacquire"] is True and summary["field"] is not None and summary["committee"] is not None
    assert summary["tracker"] == "closed" and summary["scored_frames"] == len(swan)
