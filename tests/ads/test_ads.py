"""Known-answer tests of the fixed skeleton: F-measure, centre-surround, proto-object."""

import numpy as np
import pytest

from brainprog.ads import skeleton
from brainprog.ads.itti import itti_detect
from brainprog.ads.saliency import StreamParams
from brainprog.metrics import f_measure


def test_f_measure_known_answers():
    truth = np.zeros((10, 10), bool)
    truth[:, :5] = True  # 50 pixels
    pred = np.zeros((10, 10), bool)
    pred[:, 3:8] = True  # 50 pixels, 20 overlap
    f, p, r = f_measure(pred, truth)
    assert p == pytest.approx(0.4) and r == pytest.approx(0.4) and f == pytest.approx(0.4)
    assert f_measure(truth, truth) == (1.0, 1.0, 1.0)


def test_f_measure_of_empty_prediction_is_zero():
    truth = np.ones((4, 4), bool)
    assert f_measure(np.zeros((4, 4), bool), truth) == (0.0, 0.0, 0.0)
    assert f_measure(np.zeros((4, 4), bool), np.zeros((4, 4), bool)) == (0.0, 0.0, 0.0)


def _square_scene(height=120, width=160, top=40, left=60, side=30):
    rgb = np.full((height, width, 3), 60, np.uint8)
    rgb[top : top + side, left : left + side] = 230
    truth = np.zeros((height, width), bool)
    truth[top : top + side, left : left + side] = True
    return rgb, truth


def test_conspicuity_maximum_lies_inside_a_bright_square():
    rgb, truth = _square_scene()
    params = StreamParams()
    cm = params.conspicuity(skeleton.intensity(skeleton.colour_channels(rgb)))
    py, px = np.unravel_index(np.argmax(cm), cm.shape)
    scale_y, scale_x = truth.shape[0] / cm.shape[0], truth.shape[1] / cm.shape[1]
    assert truth[int((py + 0.5) * scale_y), int((px + 0.5) * scale_x)]


def test_proto_object_of_a_synthetic_scene_matches_its_object():
    rgb, truth = _square_scene()
    found = itti_detect(rgb)
    f, _, _ = f_measure(found.proto_object, truth)
    assert f > 0.7
    assert truth[found.peak[1], found.peak[0]]


def test_constant_saliency_gives_a_single_pixel_proto_object():
    mask, peak = skeleton.proto_object(np.ones((5, 5), np.float32), (20, 20))
    assert mask.sum() == 1 and skeleton.is_degenerate(np.ones((5, 5), np.float32))


def test_itti_normalize_of_constant_map_is_zero():
    assert not skeleton.itti_normalize(np.full((8, 8), 3.0, np.float32)).any()


def test_itti_normalize_promotes_a_single_peak_over_many():
    one = np.zeros((32, 32), np.float32)
    one[16, 16] = 1.0
    many = np.zeros((32, 32), np.float32)
    many[4::8, 4::8] = 1.0
    many[16, 16] = 1.0
    assert skeleton.itti_normalize(one).max() > skeleton.itti_normalize(many).max()


@pytest.mark.parametrize("shape", [(1, 1), (3, 2), (7, 300), (480, 854)])
def test_pyramid_and_detection_cope_with_any_size(shape):
    rgb = np.random.default_rng(0).integers(0, 256, (*shape, 3), dtype=np.uint8)
    pyramid = skeleton.gaussian_pyramid(np.zeros(shape, np.float32))
    assert len(pyramid) == skeleton.PYRAMID_LEVELS and all(min(p.shape) >= 1 for p in pyramid)
    found = itti_detect(rgb)
    assert found.proto_object.shape == shape and found.proto_object.any()
    assert np.all(np.isfinite(found.saliency))


def test_stream_params_reject_bad_values():
    with pytest.raises(ValueError, match="proto_threshold"):
        StreamParams(proto_threshold=0.0)
    with pytest.raises(ValueError, match="cm_level"):
        StreamParams(cm_level=12)
