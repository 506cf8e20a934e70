"""The raw kernels' contract (before the clipping wrapper), the wrapper itself, the registry and the terminals.

``primitives/kernels.py`` documents: images are 2-D float32 arrays, constants Python
floats, and every kernel is protected, i.e. on finite input it returns a finite
float32 array of the input's shape. The inputs a kernel ever sees are bounded: the
terminals lie in small ranges and every primitive's output is clipped into
``[-BOUND, BOUND]`` by :func:`kernels.finite`. So the raw kernels are tested on
inputs in that range, without the wrapper (which would make any output finite by
construction).
"""

import inspect

import numpy as np
import pytest

from brainprog import primitives
from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals
from brainprog.primitives import CONSTANT, IMAGE, PRIMITIVES, TREE_KINDS, Primitive
from brainprog.primitives import kernels as k
from brainprog.primitives.registry import DERIVATIVES, declare

SHAPE = (24, 32)
SHAPES = ("diamond", "square", "disk")


def _images():
    """Inputs in the documented range [-BOUND, BOUND], including the awkward ones (zero, ~EPS, +-BOUND)."""
    rng = np.random.default_rng(0)
    checker = np.indices(SHAPE).sum(0) % 2 == 0
    return {
        "random": rng.random(SHAPE, dtype=np.float32),
        "signed_bound": rng.uniform(-k.BOUND, k.BOUND, SHAPE).astype(np.float32),
        "constant": np.full(SHAPE, 0.37, np.float32),
        "zero": np.zeros(SHAPE, np.float32),
        "plus_bound": np.full(SHAPE, k.BOUND, np.float32),
        "minus_bound": np.full(SHAPE, -k.BOUND, np.float32),
        "checker_bound": np.where(checker, k.BOUND, -k.BOUND).astype(np.float32),
        "near_eps": rng.uniform(-2 * k.EPS, 2 * k.EPS, SHAPE).astype(np.float32),
    }


def _raw_kernels():
    """Every raw kernel once: (id, function, params, argument types), from the registry and the derivatives."""
    cases = {name: (p.function, p.params, p.arg_types) for name, p in PRIMITIVES.items()}
    for kernel_name, _ in DERIVATIVES.values():
        cases.setdefault(kernel_name, (getattr(k, kernel_name), (), (IMAGE,)))
    return cases


KERNELS = _raw_kernels()


def _call(name, image, second=None, constant=0.39):
    function, params, arg_types = KERNELS[name]
    args = [constant if t == CONSTANT else image for t in arg_types]
    if second is not None and arg_types.count(IMAGE) == 2:
        args[1] = second
    return function(*args, *params)


def test_every_public_kernel_is_under_test():
    """Guards against a kernel added to kernels.py (hence to exported programs) that no test calls raw."""
    public = {
        name
        for name, f in inspect.getmembers(k, inspect.isfunction)
        if f.__module__ == k.__name__ and not name.startswith("_")
    }
    tested = {function.__name__ for function, _, _ in KERNELS.values()}
    assert public - {"finite"} <= tested


@pytest.mark.parametrize("name", sorted(KERNELS))
@pytest.mark.parametrize("image_kind", sorted(_images()))
def test_raw_kernel_returns_finite_float32_of_the_input_shape(name, image_kind):
    """The kernels' documented contract, checked on the raw function (no clipping wrapper).

    Fails if a kernel overflows to inf, produces NaN (e.g. an unprotected log of 0), promotes
    to float64, or changes the shape. Binary kernels get every input kind as second argument.
    """
    images = _images()
    arity = KERNELS[name][2].count(IMAGE)
    seconds = images.items() if arity == 2 else [(None, None)]
    for second_kind, second in seconds:
        out = _call(name, images[image_kind], second)
        where = f"{name}({image_kind}, {second_kind})"
        assert isinstance(out, np.ndarray) and out.dtype == np.float32, where
        assert out.shape == SHAPE, where
        assert np.all(np.isfinite(out)), where


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_raw_kernel_does_not_modify_its_inputs(name):
    """A kernel writing into its argument (``out=a``) would corrupt cached terminals and maps."""
    images = _images()
    a, b = images["signed_bound"], images["random"]
    before_a, before_b = a.copy(), b.copy()
    _call(name, a, b)
    np.testing.assert_array_equal(a, before_a)
    np.testing.assert_array_equal(b, before_b)


def test_protected_operators_raise_no_floating_point_error():
    """div, log2, sqrt and exp are protected by construction: not even an intermediate 1/0, log(0) or overflow."""
    zero = np.zeros((1, 4), np.float32)
    values = np.array([[0.0, -3.0, k.EPS / 2, -k.BOUND]], np.float32)
    with np.errstate(all="raise"):
        assert not k.div(values, zero).any()
        assert not k.div(values, np.full_like(values, -k.EPS / 2)).any()
        assert k.log2(values)[0, 0] == 0.0 and k.log2(values)[0, 2] == 0.0
        assert np.all(k.sqrt(values) >= 0)
        assert np.isfinite(k.exp(np.array([[k.BOUND, -k.BOUND]], np.float32))).all()
        assert np.isfinite(k.scaled_exp(np.array([[k.BOUND, -k.BOUND]], np.float32), 1.0)).all()


def test_protected_arithmetic_known_answers():
    a = np.array([[4.0, -8.0, 0.0, 6.0]], np.float32)
    b = np.array([[2.0, 0.0, 0.0, k.EPS / 2]], np.float32)
    np.testing.assert_array_equal(k.div(a, b), [[2.0, 0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(
        k.sqrt(a), [[2.0, np.sqrt(8.0, dtype=np.float32), 0.0, np.sqrt(6.0, dtype=np.float32)]]
    )
    np.testing.assert_array_equal(k.log2(a), [[2.0, 3.0, 0.0, np.log2(6.0, dtype=np.float32)]])
    np.testing.assert_array_equal(k.supr(a, b), [[4.0, 0.0, 0.0, 6.0]])


def test_arithmetic_known_values():
    a = np.array([[1.0, -2.0, 0.5, 3.0]], np.float32)
    b = np.array([[2.0, 1.0, -0.5, -4.0]], np.float32)
    np.testing.assert_array_equal(k.add(a, b), [[3.0, -1.0, 0.0, -1.0]])
    np.testing.assert_array_equal(k.abs_add(a, b), [[3.0, 1.0, 0.0, 1.0]])
    np.testing.assert_array_equal(k.sub(a, b), [[-1.0, -3.0, 1.0, 7.0]])
    np.testing.assert_array_equal(k.abs_sub(a, b), [[1.0, 3.0, 1.0, 7.0]])
    np.testing.assert_array_equal(k.absolute(a), [[1.0, 2.0, 0.5, 3.0]])
    np.testing.assert_array_equal(k.mul(a, b), [[2.0, -2.0, -0.25, -12.0]])
    np.testing.assert_array_equal(k.half(a), [[0.5, -1.0, 0.25, 1.5]])
    np.testing.assert_array_equal(k.square(a), [[1.0, 4.0, 0.25, 9.0]])
    np.testing.assert_array_equal(k.complement(a), [[0.0, 3.0, 0.5, -2.0]])
    np.testing.assert_array_equal(k.thresh(a), [[1.0, 0.0, 0.0, 1.0]])  # mean 0.625
    r = np.array([[0.5, 1.5, -1.7, 2.2]], np.float32)
    np.testing.assert_array_equal(k.round_(r), [[0.0, 2.0, -2.0, 2.0]])  # NumPy rounds halves to even
    np.testing.assert_array_equal(k.floor(r), [[0.0, 1.0, -2.0, 2.0]])
    np.testing.assert_array_equal(k.ceil(r), [[1.0, 2.0, -1.0, 3.0]])


def test_exponentials_are_capped_at_exp_limit():
    a = np.array([[0.0, 1.0, 100.0, -100.0, k.BOUND]], np.float32)
    top, bottom = np.exp(np.float32(k.EXP_LIMIT)), np.exp(np.float32(-k.EXP_LIMIT))
    np.testing.assert_allclose(k.exp(a), [[1.0, np.e, top, bottom, top]], rtol=1e-6)
    np.testing.assert_allclose(k.scaled_exp(a, 0.5), [[1.0, np.exp(0.5), top, bottom, top]], rtol=1e-6)
    assert k.scaled_exp(a, 0.0).tolist() == [[1.0] * 5]


def test_derivatives_and_smoothing_of_a_constant():
    c = np.full(SHAPE, 0.37, np.float32)
    for name in ("dx", "dy", "dxx", "dyy", "dxy"):
        np.testing.assert_allclose(getattr(k, name)(c), 0.0, atol=1e-6, err_msg=name)
    for name in ("gauss1", "gauss2"):
        np.testing.assert_allclose(getattr(k, name)(c), 0.37, rtol=1e-6, err_msg=name)


def test_derivatives_known_values_inside_the_border():
    """The Sobel scales (1/8, 1/4) make the kernels true per-pixel derivatives."""
    y, x = np.indices(SHAPE).astype(np.float32)
    inner = (slice(1, -1), slice(1, -1))
    cases = [
        ("dx", x, 1.0),
        ("dy", x, 0.0),
        ("dy", y, 1.0),
        ("dxx", x * x, 2.0),
        ("dyy", y * y, 2.0),
        ("dxx", x, 0.0),
        ("dxy", x * y, 1.0),
    ]
    for name, image, want in cases:
        np.testing.assert_allclose(getattr(k, name)(image)[inner], want, atol=1e-4, err_msg=name)


@pytest.mark.parametrize("shape", SHAPES)
def test_morphology_keeps_shape_and_order(shape):
    """Flat elements containing their centre: erosion <= image <= dilation; hit-or-miss is floored at 0."""
    a = _images()["random"]
    dilated, eroded, hm = k.dilate(a, shape), k.erode(a, shape), k.hit_or_miss(a, shape)
    assert dilated.shape == eroded.shape == hm.shape == SHAPE
    assert np.all(eroded <= a) and np.all(a <= dilated)
    assert np.all(hm >= 0)
    c = _images()["constant"]
    assert np.all(k.dilate(c, shape) == c) and np.all(k.erode(c, shape) == c) and not k.hit_or_miss(c, shape).any()


def test_opening_closing_and_their_residues():
    a = _images()["random"]
    assert np.all(k.opening(a) <= a) and np.all(a <= k.closing(a))
    assert np.all(k.top_hat(a) >= 0) and np.all(k.bottom_hat(a) >= 0) and np.all(k.boundary(a) >= 0)
    c = _images()["constant"]
    for name in ("top_hat", "bottom_hat", "boundary"):
        assert not getattr(k, name)(c).any(), name


def test_region_kernels_are_binary_and_inside_the_region():
    a = _images()["random"]
    region = k.thresh(a)
    for name in ("thresh", "perim", "skeleton"):
        out = getattr(k, name)(a)
        assert set(np.unique(out)) <= {0.0, 1.0}, name
        assert np.all(out <= region), name


def test_a_constant_image_has_no_above_mean_region():
    """'1 above the image mean, else 0': no pixel of a constant image is above its mean (the mean is
    taken in float64; a float32 mean of 0.37 rounds to 0.36999997, below every pixel)."""
    c = _images()["constant"]
    assert not k.thresh(c).any()
    assert not k.skeleton(c).any()


def test_hit_or_miss_finds_an_isolated_bright_dot():
    image = np.zeros((9, 9), np.float32)
    image[4, 4] = 1.0
    image[3:6, 3:6][[0, 1, 1, 1, 2], [1, 0, 1, 2, 1]] = 1.0  # a 3x3 diamond
    out = k.hit_or_miss(image, "diamond")
    assert out[4, 4] == 1.0 and out.sum() == 1.0


def test_skeleton_of_a_bar_is_thin():
    image = np.zeros((20, 40), np.float32)
    image[5:15, 5:35] = 1.0
    out = k.skeleton(image)
    assert 0 < out.sum() < image.sum() / 3
    assert out[:, 20].sum() <= 2


# --- the wrapper ---------------------------------------------------------------


def test_finite_clips_to_bound_and_zeroes_nan():
    raw = np.array([[np.inf, -np.inf, np.nan, 2.0 * k.BOUND, -3.0]], np.float64)
    out = k.finite(raw)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, [[k.BOUND, -k.BOUND, 0.0, k.BOUND, -3.0]])


def test_wrapper_clips_a_copy_when_the_kernel_returns_its_input():
    """The wrapper clips in place; it must not clip the caller's array when a kernel hands it back."""
    identity = Primitive("identity", lambda a: a, (IMAGE,), "{0}", "test only")
    image = np.array([[np.inf, 3.0 * k.BOUND, 1.0]], np.float32)
    before = image.copy()
    out = identity(image)
    np.testing.assert_array_equal(out, [[k.BOUND, k.BOUND, 1.0]])
    np.testing.assert_array_equal(image, before)


BOUNDED = sorted(name for name, p in PRIMITIVES.items() if p.bounded)


def test_the_bounded_primitives_are_the_ones_that_cannot_leave_the_bound():
    """Where ``apply`` skips the clip, :func:`finite` would have changed nothing; the others can leave it."""
    assert {"abs", "supr", "dilate_disk", "open", "thresh"} <= set(BOUNDED)
    assert not {"add", "complement", "exp", "boundary", "hitmiss_disk", "G1", "Dx"} & set(BOUNDED)
    images = _images()
    for name in BOUNDED:
        for first in images.values():
            for second in (None, images["checker_bound"], images["signed_bound"]):
                out = _call(name, first, second)
                assert out.dtype == np.float32, name
                np.testing.assert_array_equal(k.finite(out.copy()), out, err_msg=name)
    leaves = {name for name in PRIMITIVES if name not in BOUNDED}
    escaped = set()
    for name in leaves:
        for first in images.values():
            out = np.asarray(_call(name, first, images["checker_bound"]), np.float32)
            if not np.array_equal(k.finite(out.copy()), out):
                escaped.add(name)
    assert {"add", "complement", "exp", "boundary", "top_hat", "G1", "G2"} <= escaped


def test_a_bounded_primitive_called_directly_still_clips_what_it_is_given():
    out = PRIMITIVES["abs"](np.array([[np.inf, -3.0 * k.BOUND, 2.0]], np.float32))
    np.testing.assert_array_equal(out, [[k.BOUND, k.BOUND, 2.0]])


# --- registry and terminals ------------------------------------------------------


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
    kinds = [kind for kind in TREE_KINDS if kind.name != "EFI"]
    for name in {t for kind in kinds for t in kind.terminals}:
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


def test_every_primitive_on_a_stack_equals_it_image_by_image():
    """``apply_stack`` on a stack of the awkward inputs gives, image by image, what ``apply`` gives, bit for bit."""
    images = list(_images().values())
    stack = np.stack(images)
    seconds = np.stack(images[::-1])
    for name, primitive in PRIMITIVES.items():
        args = [0.39 if t == CONSTANT else stack for t in primitive.arg_types]
        if primitive.arg_types.count(IMAGE) == 2:
            args[1] = seconds
        with np.errstate(all="ignore"):
            got = primitive.apply_stack(*args)
            expected = [
                primitive.apply(*[a if isinstance(a, float) else a[i] for a in args]) for i in range(len(images))
            ]
        np.testing.assert_array_equal(got, np.stack(expected), err_msg=name)
    assert not PRIMITIVES["thresh"].elementwise and PRIMITIVES["exp_k"].elementwise


def test_a_primitive_that_is_not_elementwise_must_take_one_image():
    with pytest.raises(ValueError, match="not elementwise takes one image"):
        declare("pairwise_blur", np.add, ("image", "image"), "{0}~{1}", "not elementwise")
