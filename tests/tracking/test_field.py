"""The dynamic neural field (papers/000 §3-4, Amari): its equation, its filtering, and its place in the trackers."""

from __future__ import annotations

import numpy as np
import pytest

from brainprog.cli.main import main
from brainprog.datasets.videos import open_video
from brainprog.tracking.detectors import load_detectors, resolve_detector
from brainprog.tracking.field import FieldDetector, FieldParams, NeuralField
from brainprog.tracking.scoring import evaluate
from brainprog.tracking.trackers import tracker_for

SAMPLE = "brainprog/sample/davis2016-blackswan"


def blob(shape, centre, sigma, height=1.0):
    ys, xs = np.mgrid[: shape[0], : shape[1]]
    return (height * np.exp(-((xs - centre[0]) ** 2 + (ys - centre[1]) ** 2) / (2 * sigma**2))).astype(np.float32)


@pytest.mark.parametrize(
    "bad",
    [
        {"tau": 0.5},
        {"resting": 0.2},
        {"excite_sigma": 0.2, "inhibit_sigma": 0.1},
        {"excite_sigma": 0.0},
        {"inhibit": -1.0},
    ],
)
def test_parameters_are_checked(bad):
    with pytest.raises(ValueError, match="field"):
        FieldParams(**bad)


def test_euler_step_of_amaris_equation_without_coupling():
    """With a_e = a_i = 0, u_{t+1} = u_t + (−u_t + h + S)/τ exactly; the first input sets u = h + S."""
    params = FieldParams(tau=4.0, resting=-0.1, excite=0.0, inhibit=0.0)
    field = NeuralField(params)
    rng = np.random.default_rng(0)
    first, second = rng.random((2, 12, 16), dtype=np.float32)
    out = field.step(first)
    np.testing.assert_allclose(out, np.clip(first - 0.1, 0, 1), atol=1e-7)
    out = field.step(second)
    u = (first - 0.1) + ((-(first - 0.1)) - 0.1 + second) / 4.0
    np.testing.assert_allclose(out, np.clip(u, 0, 1), atol=1e-6)


def test_leak_forgets_a_vanished_input_at_rate_one_over_tau():
    field = NeuralField(FieldParams(tau=3.0, resting=0.0, excite=0.0, inhibit=0.0))
    stimulus = blob((30, 40), (20, 15), 3)
    field.step(stimulus)
    for n in range(1, 4):
        out = field.step(np.zeros_like(stimulus))
        assert out[15, 20] == pytest.approx((2 / 3) ** n, rel=1e-5)


def test_mexican_hat_suppresses_a_weaker_distant_blob():
    """Local excitation and broader inhibition: after a few frames a weak blob within the
    inhibitory reach loses ground against a strong one, compared with a field without coupling."""
    stimulus = blob((60, 80), (30, 30), 3, 0.9) + blob((60, 80), (45, 30), 3, 0.5)
    coupled = NeuralField(FieldParams(tau=2.0, resting=-0.05, excite=1.0, inhibit=10.0))
    plain = NeuralField(FieldParams(tau=2.0, resting=-0.05, excite=0.0, inhibit=0.0))
    for _ in range(10):
        with_coupling, without = coupled.step(stimulus), plain.step(stimulus)
    assert with_coupling[30, 45] / with_coupling[30, 30] < 0.9 * without[30, 45] / without[30, 30]


def test_field_detector_keeps_the_proto_object_on_a_static_scene_and_resets_on_new_shapes():
    rgb = np.zeros((48, 64, 3), np.uint8)
    rgb[16:32, 20:36] = 255
    detector = resolve_detector("itti")
    plain = detector.detect(rgb)
    filtered = FieldDetector(detector, FieldParams(tau=2.0))
    for _ in range(3):
        found = filtered.detect(rgb)
    assert found.proto_object.shape == plain.proto_object.shape
    assert found.proto_object[24, 28] and not found.proto_object[5, 5]
    assert filtered.detect(np.zeros((40, 40, 3), np.uint8)).degenerate


def test_a_bp_tracker_with_the_field_tracks_the_sample_swan():
    """The field sits in the frame detector only (search windows are detected without it)."""
    source = open_video(SAMPLE)
    detectors = load_detectors("itti", (160, 120))
    tracker = tracker_for("closed", detectors, source.size, reacquire=True, neural_field=FieldParams(tau=2.0))
    assert isinstance(tracker.detector, FieldDetector) and tracker.reacquirer.crop_detector is detectors[1]
    _, summary = evaluate(tracker, source)
    assert summary["frames"] == 25 and summary["centroid_error_px"] is not None


@pytest.mark.parametrize(
    "argv, message",
    [(["--field", "--field-tau", "0.5"], "tau must lie in"), (["--field-tau", "2"], "needs --field")],
)
def test_bad_field_options_are_one_line_errors(tmp_path, capsys, argv, message):
    code = main(["track", "--program", "itti", "--video", SAMPLE, *argv, "--out", str(tmp_path / "t")])
    assert code == 2
    assert message in capsys.readouterr().err
