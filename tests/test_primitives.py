"""Every registered primitive and terminal: finite float32 output of the right shape."""

import numpy as np
import pytest

from brainprog import primitives
from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals
from brainprog.primitives import CONSTANT, PRIMITIVES, TREE_KINDS
from brainprog.primitives.registry import declare

SHAPE = (48, 64)


def _images():
    rng = np.random.default_rng(0)
    return {
        "random": rng.random(SHAPE, dtype=np.float32),
        "signed_large": (rng.standard_normal(SHAPE) * 1e5).astype(np.float32),
        "constant": np.full(SHAPE, 0.37, np.float32),
        "zero": np.zeros(SHAPE, np.float32),
        "extreme": np.full(SHAPE, 1e6, np.float32),
    }


@pytest.mark.parametrize("name", sorted(PRIMITIVES))
@pytest.mark.parametrize("image_kind", sorted(_images()))
def test_primitive_output_is_finite_float32(name, image_kind):
    prim = PRIMITIVES[name]
    image = _images()[image_kind]
    args = [0.39 if t == CONSTANT else image for t in prim.arg_types]
    out = prim(*args)
    assert out.dtype == np.float32
    assert out.shape == SHAPE
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("name", sorted(PRIMITIVES))
def test_primitive_does_not_modify_its_inputs(name):
    prim = PRIMITIVES[name]
    image = _images()["random"]
    before = image.copy()
    prim(*[0.5 if t == CONSTANT else image for t in prim.arg_types])
    np.testing.assert_array_equal(image, before)


def test_every_kind_lists_only_registered_names():
    for kind in TREE_KINDS:
        assert set(kind.functions) <= set(PRIMITIVES)
        assert set(kind.terminals) <= set(primitives.TERMINALS)
        assert len(set(kind.functions)) == len(kind.functions)


def test_declaring_a_name_twice_is_an_error():
    with pytest.raises(ValueError, match="declared twice"):
        declare("add", np.add, ("image", "image"), "{0}+{1}", "again")


@pytest.mark.parametrize("rgb_kind", ["random", "black", "white", "grey"])
def test_every_colour_and_derivative_terminal_is_finite(rgb_kind):
    rng = np.random.default_rng(1)
    rgb = {
        "random": rng.integers(0, 256, (*SHAPE, 3), dtype=np.uint8),
        "black": np.zeros((*SHAPE, 3), np.uint8),
        "white": np.full((*SHAPE, 3), 255, np.uint8),
        "grey": np.full((*SHAPE, 3), 128, np.uint8),
    }[rgb_kind]
    terminals = ImageTerminals(rgb)
    kinds = [k for k in TREE_KINDS if k.name != "EFI"]
    for name in {t for k in kinds for t in k.terminals}:
        value = terminals[name]
        assert value.dtype == np.float32 and value.shape == SHAPE and np.all(np.isfinite(value)), name


def test_colour_channels_lie_in_unit_interval():
    rgb = np.random.default_rng(2).integers(0, 256, (*SHAPE, 3), dtype=np.uint8)
    for name, channel in skeleton.colour_channels(rgb).items():
        assert channel.min() >= 0.0 and channel.max() <= 1.0, name


def test_known_colour_values():
    rgb = np.zeros((1, 1, 3), np.uint8)
    rgb[0, 0] = (255, 0, 0)
    ch = skeleton.colour_channels(rgb)
    assert ch["Ir"][0, 0] == 1.0 and ch["Ig"][0, 0] == 0.0
    assert ch["Ic"][0, 0] == 0.0 and ch["Im"][0, 0] == 1.0 and ch["Iy"][0, 0] == 1.0
    assert ch["Ik"][0, 0] == 0.0 and ch["Ih"][0, 0] == 0.0 and ch["Is"][0, 0] == pytest.approx(1.0, abs=1e-6)
    opp = skeleton.opponents(ch)
    assert opp["rgopon"][0, 0] > 0 and opp["byopon"][0, 0] == 0


def test_protected_arithmetic_known_answers():
    a = np.array([[4.0, -8.0, 0.0]], np.float32)
    b = np.array([[2.0, 0.0, 0.0]], np.float32)
    np.testing.assert_array_equal(PRIMITIVES["div"](a, b), [[2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(PRIMITIVES["sqrt"](a), [[2.0, np.sqrt(8.0, dtype=np.float32), 0.0]])
    np.testing.assert_array_equal(PRIMITIVES["log2"](a), [[2.0, 3.0, 0.0]])
    np.testing.assert_array_equal(PRIMITIVES["supr"](a, b), [[4.0, 0.0, 0.0]])


def test_hit_or_miss_finds_an_isolated_bright_dot():
    image = np.zeros((9, 9), np.float32)
    image[4, 4] = 1.0
    image[3:6, 3:6][[0, 1, 1, 1, 2], [1, 0, 1, 2, 1]] = 1.0  # a 3x3 diamond
    out = PRIMITIVES["hitmiss_diamond"](image)
    assert out[4, 4] == 1.0 and out.sum() == 1.0


def test_skeleton_of_a_bar_is_thin():
    image = np.zeros((20, 40), np.float32)
    image[5:15, 5:35] = 1.0
    out = PRIMITIVES["skeleton"](image)
    assert 0 < out.sum() < image.sum() / 3
    assert out[:, 20].sum() <= 2
