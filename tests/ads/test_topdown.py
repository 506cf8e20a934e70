"""Top-down weighted Itti-Koch (papers/003 §4.2): the weighted stream, the e_ROI fit, the weights file, the verbs."""

import json

import numpy as np
import pytest

import brainprog
from brainprog.ads import skeleton
from brainprog.ads.itti import BOTTOM_UP, GABOR_KERNELS, MAP_WEIGHTS, IttiFeatures, gabor_energy, itti_detect
from brainprog.ads.saliency import ImageTerminals, StreamParams
from brainprog.ads.topdown import (
    ContextNetwork,
    fit_context_network,
    fit_image,
    fit_images,
    fit_topdown,
    load_weights,
    roi_error,
    save_weights,
)
from brainprog.cli.main import main
from brainprog.datasets.images import ImageSet
from brainprog.errors import ProgramError

RESOLUTION = (80, 60)


@pytest.fixture(scope="module")
def horses(sample_dir):
    """The 30 sample horses and masks at 80x60."""
    return ImageSet.open(sample_dir / "weizmann_horse").load_all(resolution=RESOLUTION)


def _features(rgb):
    return IttiFeatures(ImageTerminals(rgb), StreamParams())


def test_all_weights_one_is_the_bottom_up_stream_written_out_plainly(horses):
    """The weighted stream against the Itti-Koch formula spelt out with the skeleton's own functions."""
    params = StreamParams()
    for rgb in horses[0][:5]:
        channels = skeleton.colour_channels(rgb)
        lum = skeleton.intensity(channels)
        opp = skeleton.opponents(channels)
        cm_i = params.conspicuity(lum)
        cm_o = skeleton.itti_normalize(sum(params.conspicuity(gabor_energy(lum, k)) for k in GABOR_KERNELS))
        cm_c = skeleton.itti_normalize(params.conspicuity(opp["rgopon"]) + params.conspicuity(opp["byopon"]))
        n = skeleton.itti_normalize
        reference = (n(cm_i) + n(cm_o) + n(cm_c)) / np.float32(3.0)
        weighted, _ = _features(rgb).saliency(BOTTOM_UP)
        assert np.array_equal(weighted, reference)
        assert np.array_equal(itti_detect(rgb).saliency, reference)


def test_a_weight_changes_the_map_and_a_common_scale_of_the_top_weights_does_not(horses):
    features = _features(horses[0][0])
    base, _ = features.saliency(BOTTOM_UP)
    for name in ("I", "R", "O90"):
        changed, _ = features.saliency(BOTTOM_UP | {name: 3.0})
        assert not np.allclose(changed, base), name
    scaled, _ = features.saliency(BOTTOM_UP | {"I": 2.0, "O": 2.0, "C": 2.0})
    np.testing.assert_allclose(scaled, 2 * base, rtol=1e-5)


def test_e_roi_is_zero_with_the_peak_inside_and_the_relative_gap_otherwise(horses):
    features = _features(horses[0][0])
    sm, _ = features.saliency(BOTTOM_UP)
    magnitude = skeleton.resize_to(np.abs(sm), RESOLUTION[::-1])
    assert roi_error(features, BOTTOM_UP, np.ones(magnitude.shape, bool)) == 0.0
    corner = np.zeros(magnitude.shape, bool)
    corner[0, 0] = True
    expected = (magnitude.max() - magnitude[0, 0]) / magnitude.max()
    assert roi_error(features, BOTTOM_UP, corner) == pytest.approx(expected, rel=1e-6)


def test_levenberg_marquardt_lowers_e_roi_where_the_bottom_up_peak_misses(horses):
    images, masks = horses
    misses = [i for i, (rgb, m) in enumerate(zip(images, masks)) if roi_error(_features(rgb), BOTTOM_UP, m) > 0.05]
    assert misses, "every bottom-up peak of the sample lies in its horse"
    fit = fit_image(_features(images[misses[0]]), masks[misses[0]])
    assert fit.error_fitted < fit.error_bottom_up
    assert not np.allclose(fit.log_weights, 0.0)
    hit = next(i for i in range(len(images)) if roi_error(_features(images[i]), BOTTOM_UP, masks[i]) == 0.0)
    assert np.array_equal(fit_image(_features(images[hit]), masks[hit]).log_weights, np.zeros(len(MAP_WEIGHTS)))


def test_the_averaged_weights_are_the_mean_of_the_per_image_optima(horses):
    fits = fit_images(*(part[:8] for part in horses))
    weights = fit_topdown(fits, method="itti-topdown")
    expected = np.mean([np.exp(f.log_weights) for f in fits], axis=0)
    np.testing.assert_allclose([weights.weights[k] for k in MAP_WEIGHTS], expected)


def test_the_numpy_context_network_predicts_what_scikit_learn_predicts(horses):
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    from brainprog.ads import topdown

    fits = fit_images(*(part[:8] for part in horses))
    network, _ = fit_context_network(fits, seed=3)
    contexts = np.stack([f.context for f in fits])
    reference = MLPRegressor(
        hidden_layer_sizes=(topdown.HIDDEN_UNITS,),
        activation="tanh",
        solver="lbfgs",
        alpha=1.0,
        max_iter=2000,
        random_state=3,
    )
    scale = np.where(contexts.std(axis=0) > 1e-12, contexts.std(axis=0), 1.0)
    with pytest.warns(ConvergenceWarning):  # which fit_context_network records instead
        reference.fit((contexts - contexts.mean(axis=0)) / scale, np.stack([f.log_weights for f in fits]))
    expected = np.clip(reference.predict((contexts - contexts.mean(axis=0)) / scale), -5, 5)
    np.testing.assert_allclose([network.log_weights(c) for c in contexts], expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("method", ["itti-topdown", "itti-topdown-context"])
def test_a_weights_file_round_trips_to_the_same_detection(horses, tmp_path, method):
    fits = fit_images(*(part[:10] for part in horses))
    weights = fit_topdown(fits, method=method, seed=1, resolution=RESOLUTION)
    path = save_weights(tmp_path / "w.json", weights)
    loaded = load_weights(path)
    assert loaded.resolution == RESOLUTION and loaded.method == method
    for rgb in horses[0][10:13]:
        assert np.array_equal(loaded.detect(rgb).saliency, weights.detect(rgb).saliency)
    if method == "itti-topdown-context":
        assert isinstance(loaded.network, ContextNetwork) and loaded.weights is None


def _document(tmp_path, horses):
    weights = fit_topdown(fit_images(*(part[:4] for part in horses)), method="itti-topdown", resolution=RESOLUTION)
    return json.loads(save_weights(tmp_path / "good.json", weights).read_text())


BAD_DOCUMENTS = {
    "unknown key": (lambda d: d | {"extra": 1}, "unknown key 'extra'"),
    "wrong count": (lambda d: d | {"weights": {k: 1.0 for k in MAP_WEIGHTS[:-1]}}, "exactly the 11 maps"),
    "not finite": (lambda d: d | {"weights": d["weights"] | {"R": float("nan")}}, "finite number"),
    "negative": (lambda d: d | {"weights": d["weights"] | {"G": -1.0}}, "must be >= 0"),
    "maps": (lambda d: d | {"maps": list(reversed(d["maps"]))}, "maps must be"),
    "method": (lambda d: d | {"method": "vocus"}, "method must be one of"),
    "version": (lambda d: d | {"version": 7}, "unsupported weights version 7"),
    "network missing": (lambda d: d | {"method": "itti-topdown-context"}, "holds 'network' and no 'weights'"),
    "resolution": (lambda d: d | {"resolution": [3, 3]}, "resolution must be"),
}


@pytest.mark.parametrize("case", sorted(BAD_DOCUMENTS))
def test_a_bad_weights_file_is_one_line_and_exit_2(horses, sample_dir, tmp_path, capsys, case):
    change, message = BAD_DOCUMENTS[case]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(change(_document(tmp_path, horses))))
    with pytest.raises(ProgramError, match=message):
        load_weights(path)
    images = str(sample_dir / "weizmann_horse")
    assert main(["score", "--program", f"itti-topdown:{path}", "--images", images]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and message.split("'")[0] in err


def test_a_context_network_of_the_wrong_shape_is_refused(horses, tmp_path):
    weights = fit_topdown(fit_images(*(part[:6] for part in horses)), method="itti-topdown-context")
    document = json.loads(save_weights(tmp_path / "c.json", weights).read_text())
    document["network"]["layers"][-1]["bias"] = document["network"]["layers"][-1]["bias"][:-1]
    (tmp_path / "c.json").write_text(json.dumps(document))
    with pytest.raises(ProgramError, match=r"layers\[1\].bias must be a list of 11 values"):
        load_weights(tmp_path / "c.json")


def test_fit_baseline_then_score_detect_and_track_with_the_weights(sample_dir, tmp_path, capsys):
    horses = str(sample_dir / "weizmann_horse")
    out = tmp_path / "weights.json"
    assert (
        main(
            ["fit-baseline", "--method", "itti-topdown", "--images", horses, "--out", str(out), "--resolution", "64x48"]
        )
        == 0
    )
    spec = f"itti-topdown:{out}"
    assert main(["score", "--program", spec, "--images", horses, "--json", str(tmp_path / "s.json")]) == 0
    scored = json.loads((tmp_path / "s.json").read_text())
    assert scored["n"] == 30 and scored["resolution"] == [64, 48] and scored["program"] == "itti-topdown:weights"
    image = sample_dir / "weizmann_horse" / "images" / "horse001.jpg"
    assert main(["detect", "--program", spec, str(image), "--out", str(tmp_path / "detect")]) == 0
    assert (tmp_path / "detect" / "horse001_CM_C.png").is_file()
    # track goes through the same detector loading as the Python API (brainprog.track, no files written)
    summary = brainprog.track(sample_dir / "davis2016-blackswan", program=spec, tracker="open")
    assert summary["scored_frames"] == 25 and summary["inside_rate"] is not None


def test_the_fit_baseline_methods_kept_light_agree_with_the_library():
    from brainprog.ads import topdown
    from brainprog.cli import fit_baseline

    assert fit_baseline.METHODS == topdown.METHODS


def test_a_weights_file_cannot_warm_start_teach(sample_dir, tmp_path, capsys):
    args = ["teach", "--video", str(sample_dir / "davis2016-blackswan"), "--frames", "0", "--out", str(tmp_path)]
    assert main(args + ["--from", f"itti-topdown:{tmp_path / 'w.json'}"]) == 2
    assert "not a program" in capsys.readouterr().err
