r"""Brain program exported by brainprog 0.1.0: standalone, NumPy and OpenCV only.

EVO_O = Dx(Im)
EVO_C = log2(Ih)
EVO_S = Ig    [unused]
EFI   = ||||((Dxy(CM_I) + |Dy(CM_C)|) + |||Dyy(CM_I) - CM_I| + (CM_O + CM_O)| - |Dx(CM_O) - |Dy(CM_C)|||) + (Dxy(CM_I) + Dy(CM_C))| + Dxy(CM_O)| + (||Dy(CM_C) + (Dxy(CM_I) + Dy(CM_C))| + (Dxy(CM_I) + (Dxy(CM_I) + Dxy(CM_I)))| + |Dy(CM_C)|)| - ((Dxy(CM_I))^2 - |(CP - Dyy(CM_I))|)|

EVO_O   1 node , depth  0, gives CM_O
EVO_C   2 nodes, depth  1, gives CM_C
EVO_S   1 node , depth  0, unused (the EFI does not read CM_S)
EFI    46 nodes, depth  8, reads CM_I, CM_O, CM_C, CP
Skeleton: levels 9, centres (2, 3, 4), deltas (3, 4), CM level 2, proto-object threshold 0.3.
Meta experiment: "horse_5fold_committee"
Meta fold: 1
Meta run: 0
Meta train_f: 0.6813677549794097
Meta test_f: 0.6876449890688321
Meta resolution: [160, 120]

Use: python THIS.py IMAGE OUT.png  (writes the proto-object as a 0/255 PNG), or import it:
saliency_map(rgb) -> float32 array, proto_object(rgb) -> bool array (rgb: HxWx3 uint8),
both at the image's own size; proto_object_as_evolved(rgb) runs at EVALUATION_RESOLUTION
(the size the program was evolved at), as brainprog detect/track and the script do.
The program is at the end of this file, after the fixed skeleton (brainprog's
primitives/kernels.py and brainprog/ads/skeleton.py, verbatim but for their docstrings and imports).
"""
import sys

import cv2
import numpy as np

# ---- brainprog.primitives.kernels ----
__all__ = [
    "BOUND",
    "EPS",
    "EXP_LIMIT",
    "SKELETON_MAX_ITERATIONS",
    "STRUCTURING_ELEMENTS",
    "finite",
    "add",
    "abs_add",
    "sub",
    "abs_sub",
    "absolute",
    "mul",
    "div",
    "square",
    "sqrt",
    "log2",
    "half",
    "exp",
    "scaled_exp",
    "complement",
    "thresh",
    "supr",
    "round_",
    "floor",
    "ceil",
    "dx",
    "dy",
    "dxx",
    "dyy",
    "dxy",
    "gauss1",
    "gauss2",
    "dilate",
    "erode",
    "hit_or_miss",
    "opening",
    "closing",
    "top_hat",
    "bottom_hat",
    "boundary",
    "perim",
    "skeleton",
]

BOUND = 1.0e6
"""Magnitude to which every primitive's output is clipped."""
EPS = 1.0e-6
"""Smallest magnitude treated as non-zero by protected operators."""
EXP_LIMIT = 20.0
"""Exponent range of the protected exponential."""
SKELETON_MAX_ITERATIONS = 16
"""Erosion steps of the morphological skeleton (bounds its cost)."""

_DIAMOND3 = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
_DIAMOND5 = np.array([[0, 0, 1, 0, 0], [0, 1, 1, 1, 0], [1, 1, 1, 1, 1], [0, 1, 1, 1, 0], [0, 0, 1, 0, 0]], np.uint8)
_SQUARE3 = np.ones((3, 3), np.uint8)
_SQUARE5 = np.ones((5, 5), np.uint8)
_DISK5 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
_DISK7 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (7, 7))


def _ring(inner, outer):
    """The pixels of ``outer`` not in ``inner`` (centred), as a structuring element."""
    pad = (outer.shape[0] - inner.shape[0]) // 2
    grown = np.pad(inner, pad)
    return (outer.astype(bool) & ~grown.astype(bool)).astype(np.uint8)


STRUCTURING_ELEMENTS = {
    "diamond": (_DIAMOND3, _ring(_DIAMOND3, _DIAMOND5)),
    "square": (_SQUARE3, _ring(_SQUARE3, _SQUARE5)),
    "disk": (_DISK5, _ring(_DISK5, _DISK7)),
}
"""Per shape: the element itself and the ring around it (the 'miss' part of hit-or-miss)."""


def finite(image, *, copy=False):
    """Clip into [-BOUND, BOUND] and replace NaN by 0; float32.

    A float32 input is changed in place, unless ``copy``: it is then returned as it is when already
    in range, else a clipped copy.
    """
    out = image if isinstance(image, np.ndarray) and image.dtype == np.float32 else np.asarray(image, np.float32)
    # Most outputs are already in range: two reductions (a NaN fails both tests) instead of a clip and a NaN scan.
    if out.size and -BOUND <= np.minimum.reduce(out, axis=None) and np.maximum.reduce(out, axis=None) <= BOUND:
        return out
    out = out.copy() if copy and out is image else out
    np.clip(out, -BOUND, BOUND, out=out)
    if np.isnan(out).any():
        np.nan_to_num(out, copy=False, nan=0.0)
    return out


# --- arithmetic ---------------------------------------------------------------


def add(a, b):
    return a + b


def abs_add(a, b):
    return np.abs(a + b)


def sub(a, b):
    return a - b


def abs_sub(a, b):
    return np.abs(a - b)


def absolute(a):
    return np.abs(a)


def mul(a, b):
    return a * b


def div(a, b):
    return np.divide(a, b, out=np.zeros_like(a), where=np.abs(b) > EPS)


def square(a):
    return a * a


def sqrt(a):
    return np.sqrt(np.abs(a))


def log2(a):
    magnitude = np.abs(a)
    return np.log2(magnitude, out=np.zeros_like(a), where=magnitude > EPS)


def half(a):
    return a * np.float32(0.5)


def exp(a):
    return np.exp(np.clip(a, -EXP_LIMIT, EXP_LIMIT))


def scaled_exp(a, k):
    return np.exp(np.clip(a * np.float32(k), -EXP_LIMIT, EXP_LIMIT))


def complement(a):
    return np.float32(1.0) - a


def _above_mean(a):
    """Where the image is above its mean, the mean taken in float64: a float32 mean can round below a
    constant image's value (0.37 -> 0.36999997) and put every pixel above it."""
    return a > a.mean(dtype=np.float64)


def thresh(a):
    return _above_mean(a).astype(np.float32)


def supr(a, b):
    return np.maximum(a, b)


def round_(a):
    return np.round(a)


def floor(a):
    return np.floor(a)


def ceil(a):
    return np.ceil(a)


# --- derivatives and smoothing ------------------------------------------------


def dx(a):
    return cv2.Sobel(a, cv2.CV_32F, 1, 0, ksize=3, scale=0.125, borderType=cv2.BORDER_REFLECT)


def dy(a):
    return cv2.Sobel(a, cv2.CV_32F, 0, 1, ksize=3, scale=0.125, borderType=cv2.BORDER_REFLECT)


def dxx(a):
    return cv2.Sobel(a, cv2.CV_32F, 2, 0, ksize=3, scale=0.25, borderType=cv2.BORDER_REFLECT)


def dyy(a):
    return cv2.Sobel(a, cv2.CV_32F, 0, 2, ksize=3, scale=0.25, borderType=cv2.BORDER_REFLECT)


def dxy(a):
    return cv2.Sobel(a, cv2.CV_32F, 1, 1, ksize=3, scale=0.25, borderType=cv2.BORDER_REFLECT)


def gauss1(a):
    return cv2.GaussianBlur(a, (0, 0), 1.0, borderType=cv2.BORDER_REFLECT)


def gauss2(a):
    return cv2.GaussianBlur(a, (0, 0), 2.0, borderType=cv2.BORDER_REFLECT)


# --- morphology (grayscale, OpenCV) --------------------------------------------


def dilate(a, shape):
    return cv2.dilate(a, STRUCTURING_ELEMENTS[shape][0], borderType=cv2.BORDER_REFLECT)


def erode(a, shape):
    return cv2.erode(a, STRUCTURING_ELEMENTS[shape][0], borderType=cv2.BORDER_REFLECT)


def hit_or_miss(a, shape):
    """Grayscale hit-or-miss: erosion by the element minus dilation by its ring, floored at 0."""
    hit, miss = STRUCTURING_ELEMENTS[shape]
    fit = cv2.erode(a, hit, borderType=cv2.BORDER_REFLECT)
    around = cv2.dilate(a, miss, borderType=cv2.BORDER_REFLECT)
    return np.maximum(fit - around, 0.0)


def opening(a):
    return cv2.morphologyEx(a, cv2.MORPH_OPEN, _DISK5, borderType=cv2.BORDER_REFLECT)


def closing(a):
    return cv2.morphologyEx(a, cv2.MORPH_CLOSE, _DISK5, borderType=cv2.BORDER_REFLECT)


def top_hat(a):
    return a - opening(a)


def bottom_hat(a):
    return closing(a) - a


def boundary(a):
    """Inner morphological gradient: the image minus its 3x3 erosion."""
    return a - cv2.erode(a, _SQUARE3, borderType=cv2.BORDER_REFLECT)


def _binary(a):
    """Foreground (1) where the image is above its mean, as uint8."""
    return _above_mean(a).astype(np.uint8)


def perim(a):
    """Perimeter of the above-mean region: foreground pixels with a 4-neighbour in the background."""
    region = _binary(a)
    inner = cv2.erode(region, _DIAMOND3, borderType=cv2.BORDER_REPLICATE)
    return (region - inner).astype(np.float32)


def skeleton(a):
    """Morphological (Lantuejoul) skeleton of the above-mean region, bounded erosion steps."""
    region = _binary(a)
    skel = np.zeros_like(region)
    for _ in range(SKELETON_MAX_ITERATIONS):
        if not region.any():
            break
        opened = cv2.morphologyEx(region, cv2.MORPH_OPEN, _DIAMOND3, borderType=cv2.BORDER_CONSTANT, borderValue=0)
        skel |= region - opened
        region = cv2.erode(region, _DIAMOND3, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return skel.astype(np.float32)


# ---- brainprog.ads.skeleton ----
__all__ = [
    "PYRAMID_LEVELS",
    "CENTRES",
    "DELTAS",
    "CM_LEVEL",
    "PROTO_THRESHOLD",
    "COLOUR_TERMINALS",
    "colour_channel",
    "colour_channels",
    "intensity",
    "broadly_tuned",
    "opponents",
    "gaussian_pyramid",
    "level_shape",
    "centre_prior",
    "resize_to",
    "itti_normalize",
    "conspicuity",
    "is_degenerate",
    "proto_object",
    "proto_region",
    "proto_regions",
    "COMBINATION_RULES",
    "member_map",
    "combine_saliency",
]

PYRAMID_LEVELS = 9
CENTRES = (2, 3, 4)
DELTAS = (3, 4)
CM_LEVEL = 2
"""Pyramid level at which conspicuity maps, the saliency map and the EFI live."""
PROTO_THRESHOLD = 0.3
"""Share of the peak |SM| a pixel needs to join the proto-object (chosen on Itti-Koch, horse set)."""


COLOUR_TERMINALS = ("Ir", "Ig", "Ib", "Ic", "Im", "Iy", "Ik", "Ih", "Is", "Iv")
"""The colour terminals: RGB, CMYK and HSV channels."""
_RGB = {"Ir": 0, "Ig": 1, "Ib": 2}
_CMY = {"Ic": "Ir", "Im": "Ig", "Iy": "Ib"}


def colour_channel(rgb, name, known):
    """One colour terminal (see :func:`colour_channels`) of an HxWx3 uint8 RGB image, float32 in [0, 1].

    ``known`` maps the terminals of this image computed so far to their values; the
    terminal, and those computed on the way to it, are added to it.
    """
    value = known.get(name)
    if value is not None:
        return value
    if name in _RGB:
        value = rgb[..., _RGB[name]] * np.float32(1.0 / 255.0)
    elif name == "Iv":
        r, g, b = (colour_channel(rgb, c, known) for c in _RGB)
        value = np.maximum(np.maximum(r, g), b)
    elif name == "Ik":
        value = np.float32(1.0) - colour_channel(rgb, "Iv", known)
    elif name in _CMY:
        v = colour_channel(rgb, "Iv", known)
        value = np.divide(v - colour_channel(rgb, _CMY[name], known), v, out=np.zeros_like(v), where=v > EPS)
    elif name in ("Ih", "Is"):
        hsv = cv2.cvtColor(rgb.astype(np.float32) * np.float32(1.0 / 255.0), cv2.COLOR_RGB2HSV)
        known["Ih"], known["Is"] = hsv[..., 0] * np.float32(1.0 / 360.0), np.ascontiguousarray(hsv[..., 1])
        return known[name]
    else:
        raise KeyError(f"{name!r} is not a colour terminal")
    known[name] = value
    return value


def colour_channels(rgb):
    """The ten colour terminals of an HxWx3 uint8 RGB image, float32 in [0, 1].

    Keys: Ir Ig Ib (RGB), Ic Im Iy Ik (CMYK), Ih Is Iv (HSV).
    """
    known = {}
    return {name: colour_channel(rgb, name, known) for name in COLOUR_TERMINALS}


def intensity(channels):
    """VM_I = (Ir + Ig + Ib) / 3, the fixed intensity visual map."""
    return (channels["Ir"] + channels["Ig"] + channels["Ib"]) * np.float32(1.0 / 3.0)


def broadly_tuned(channels):
    """Itti-Koch broadly tuned colour channels R, G, B, Y (keys ``R G B Y``), each >= 0.

    Hue is decoupled from intensity by dividing by it where it exceeds a tenth of its maximum.
    """
    r, g, b = channels["Ir"], channels["Ig"], channels["Ib"]
    lum = intensity(channels)
    bright = lum > max(float(lum.max()) * 0.1, EPS)
    scale = np.divide(np.float32(1.0), lum, out=np.zeros_like(lum), where=bright)
    rn, gn, bn = r * scale, g * scale, b * scale
    red = np.maximum(rn - (gn + bn) * 0.5, 0.0)
    green = np.maximum(gn - (rn + bn) * 0.5, 0.0)
    blue = np.maximum(bn - (rn + gn) * 0.5, 0.0)
    yellow = np.maximum((rn + gn) * 0.5 - np.abs(rn - gn) * 0.5 - bn, 0.0)
    return {"R": red, "G": green, "B": blue, "Y": yellow}


def opponents(channels):
    """Itti-Koch red-green and blue-yellow opponencies (rgopon, byopon) of the broadly tuned channels."""
    tuned = broadly_tuned(channels)
    return {"rgopon": finite(tuned["R"] - tuned["G"]), "byopon": finite(tuned["B"] - tuned["Y"])}


def gaussian_pyramid(image, levels=PYRAMID_LEVELS):
    """Dyadic Gaussian pyramid; a level never shrinks below 1x1 (it repeats the previous one).

    ``image`` may be a stack of images (N x H x W): each level is then the stack of theirs.
    """
    pyramid = [image]
    for _ in range(1, levels):
        prev = pyramid[-1]
        h, w = prev.shape[-2:]
        if h < 2 or w < 2:
            pyramid.append(prev)
        else:
            pyramid.append(_pyr_down(prev))
    return pyramid


def _pyr_down(image):
    """One pyramid step of an image, or of each image of a stack (N x H x W).

    A stack goes through OpenCV as one tall image, each image framed by the rows its own border
    would give (reflected, as ``pyrDown`` reflects), so every image gets the numbers it gets alone.
    OpenCV's own batch form, the images as channels of one array, does not.
    """
    h, w = image.shape[-2:]
    size = ((w + 1) // 2, (h + 1) // 2)
    if image.ndim == 2:
        return cv2.pyrDown(image, dstsize=size)
    if h * w >= _TALL_PIXELS:  # a large image is cheaper one call at a time than framed and copied
        return _each(image, (size[1], size[0]), lambda one: cv2.pyrDown(one, dstsize=size))
    framed = _framed_rows(h)
    tall = image[:, framed].reshape(-1, w)
    rows = len(framed) // 2
    down = cv2.pyrDown(tall, dstsize=(size[0], len(image) * rows)).reshape(len(image), rows, size[0])
    return np.ascontiguousarray(down[:, 1 : 1 + size[1]])


def level_shape(shape, level, levels=PYRAMID_LEVELS):
    """(height, width) of pyramid level ``level`` of an image of ``shape``, as :func:`gaussian_pyramid` makes it."""
    h, w = shape
    for _ in range(min(level, levels - 1)):
        if h < 2 or w < 2:
            break
        h, w = (h + 1) // 2, (w + 1) // 2
    return h, w


def centre_prior(shape):
    """The centre prior CP: a Gaussian at the centre of a (height, width) map, sigma a sixth of each side.

    Its region above 0.3 of the peak is the central ellipse of about half the width and height.
    Read-only float32 in (0, 1].
    """
    h, w = shape
    y = (np.arange(h, dtype=np.float64) - (h - 1) / 2) / (h / 6)
    x = (np.arange(w, dtype=np.float64) - (w - 1) / 2) / (w / 6)
    prior = np.exp(-0.5 * (y[:, None] ** 2 + x[None, :] ** 2)).astype(np.float32)
    prior.flags.writeable = False
    return prior


_TALL_PIXELS = 2048
"""Images of at least this many pixels go through ``pyrDown`` one by one; smaller ones as one tall image."""
_FRAMED_ROWS = {}


def _framed_rows(height):
    """Row indices of an image of ``height`` rows framed by two reflected rows above and two or three below
    (an even count), as OpenCV's BORDER_REFLECT_101 reflects them (kept per height)."""
    rows = _FRAMED_ROWS.get(height)
    if rows is None:
        rows = np.arange(-2, height + 2 + height % 2)
        while ((rows < 0) | (rows >= height)).any():
            rows = np.where(rows < 0, -rows, np.where(rows >= height, 2 * height - rows - 2, rows))
        _FRAMED_ROWS[height] = rows
    return rows


def resize_to(image, shape):
    """Bilinear resize to (height, width) (no-op when already that size); of each image of a stack (N x H x W)."""
    if image.shape[-2:] == tuple(shape):
        return image
    size = (shape[1], shape[0])
    if image.ndim == 2:
        return cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)
    # as channels of one array, the numbers differ
    return _each(image, shape, lambda one: cv2.resize(one, size, interpolation=cv2.INTER_LINEAR))


def _each(stack, shape, step):
    """``step`` (one image to one image of (height, width) ``shape``) of each image of a stack, as a stack."""
    out = np.empty((len(stack), *shape), stack.dtype)
    for one, result in zip(stack, out):
        result[...] = step(one)
    return out


_NEIGHBOURHOOD = np.ones((3, 3), np.uint8)
"""The 3x3 neighbourhood in which a local maximum of N(.) is the largest value."""


def itti_normalize(image):
    """Itti's N(.): scale to [0, 1], then multiply by (1 - m)^2, m = mean of the other local maxima.

    A constant map gives zeros. ``image`` may be a stack of maps (N x H x W), each normalised alone.
    """
    if image.ndim == 2:
        return itti_normalize(image[None])[0]
    count = len(image)
    flat = image.reshape(count, -1)
    lows = np.minimum.reduce(flat, axis=1).tolist()
    highs = np.maximum.reduce(flat, axis=1).tolist()
    live = [high - low > EPS for low, high in zip(lows, highs)]
    scales = [1.0 / (high - low) if alive else 0.0 for low, high, alive in zip(lows, highs, live)]
    low_of = np.array(lows, np.float32).reshape(count, 1, 1)
    scaled = (image - low_of) * np.array(scales, np.float32).reshape(count, 1, 1)
    peaks = (scaled == _dilate_each(scaled)) & (scaled > 0.05)
    values = scaled[peaks]  # the local maxima, image after image
    factors, end = [], 0
    for alive, found in zip(live, np.add.reduce(peaks.reshape(count, -1), axis=1, dtype=np.intp).tolist()):
        end += found
        if not alive:
            factors.append(0.0)
            continue
        mean_others = (float(values[end - found : end].sum()) - 1.0) / (found - 1) if found > 1 else 0.0
        factors.append((1.0 - mean_others) ** 2)
    return scaled * np.array(factors, np.float32).reshape(count, 1, 1)


def _dilate_each(stack):
    """The 3x3 dilation of each image of a stack, as the channels of one array (a maximum: the same numbers)."""
    if len(stack) == 1:
        return cv2.dilate(stack[0], _NEIGHBOURHOOD)[None]
    out = np.empty_like(stack)
    for start in range(0, len(stack), 128):  # OpenCV takes at most 128 channels from Python
        channels = np.ascontiguousarray(stack[start : start + 128].transpose(1, 2, 0))
        out[start : start + 128] = cv2.dilate(channels, _NEIGHBOURHOOD).reshape(channels.shape).transpose(2, 0, 1)
    return out


def conspicuity(visual_map, centres=CENTRES, deltas=DELTAS, cm_level=CM_LEVEL, levels=PYRAMID_LEVELS):
    """Centre-surround of one visual map: sum over c, s = c + delta of N(|VM(c) - VM(s)|) at cm_level.

    The result is normalised once more with N(.), so the four maps share a scale. ``visual_map``
    may be a stack of maps (N x H x W); the result is then the stack of their CMs.
    """
    pyramid = gaussian_pyramid(finite(np.asarray(visual_map, np.float32), copy=True), levels)
    out_shape = pyramid[cm_level].shape
    total = np.zeros(out_shape, np.float32)
    for c in centres:
        centre = pyramid[c]
        # the contrasts of one centre level share a shape: they go through N(.) and the resize as one stack
        contrasts = np.empty((len(deltas), *centre.shape), np.float32)
        for contrast, delta in zip(contrasts, deltas):
            np.subtract(centre, resize_to(pyramid[min(c + delta, levels - 1)], centre.shape[-2:]), out=contrast)
            np.abs(contrast, out=contrast)
        flat = contrasts.reshape(-1, *centre.shape[-2:])
        normalised = resize_to(itti_normalize(flat), out_shape[-2:]).reshape(len(deltas), *out_shape)
        for one in normalised:
            total += one
    return itti_normalize(total)


def is_degenerate(saliency):
    """True when a saliency map cannot define a proto-object (constant, or not finite).

    Of a stack of maps (N x H x W): a boolean array, one per map.
    """
    if saliency.ndim == 2:
        return bool(is_degenerate(saliency[None])[0])
    flat = saliency.reshape(len(saliency), -1)
    low = np.minimum.reduce(flat, axis=1).astype(np.float64)
    high = np.maximum.reduce(flat, axis=1).astype(np.float64)
    mixed = (low < 0.0) & (high > 0.0)
    nearest = np.zeros_like(low)
    if mixed.any():
        nearest[mixed] = np.abs(flat[mixed]).min(axis=1)
    smallest = np.where(low >= 0.0, low, np.where(high <= 0.0, -high, nearest))
    largest = np.where(low >= 0.0, high, np.where(high <= 0.0, -low, np.maximum(-low, high)))
    with np.errstate(invalid="ignore"):
        spread = largest - smallest > EPS * np.maximum(1.0, largest)
    return ~(np.isfinite(low) & np.isfinite(high) & spread)  # a NaN makes both reductions NaN


def proto_object(saliency, shape, threshold=PROTO_THRESHOLD):
    """The proto-object: spread from the peak of |SM| over the connected region above threshold * peak.

    ``saliency`` is upsampled to ``shape`` (height, width) first. Returns (mask, (x, y) of the peak).
    A degenerate map gives the single peak pixel.
    """
    region, peak, _ = proto_region(saliency, shape, threshold, single=is_degenerate(saliency))
    return region.astype(bool), peak


def proto_region(saliency, shape, threshold=PROTO_THRESHOLD, single=False):
    """:func:`proto_object` as a 0/1 uint8 array, with the peak (x, y) and the region's pixel count.

    ``single`` gives the peak pixel alone (what a degenerate map gets), as does a zero peak.
    """
    return _region_of(resize_to(_magnitude(saliency), shape), shape, threshold, single)


def proto_regions(saliency, shape, threshold=PROTO_THRESHOLD):
    """:func:`proto_region` of each map of a stack (N x H x W); None for a degenerate map."""
    degenerate = is_degenerate(saliency)
    magnitude = _magnitude(saliency)
    return [
        None if flat else _region_of(resize_to(one, shape), shape, threshold)
        for one, flat in zip(magnitude, degenerate)
    ]


def _magnitude(saliency):
    """|SM|, clipped to BOUND, float32."""
    return np.abs(np.clip(saliency, -BOUND, BOUND)).astype(np.float32)


def _region_of(magnitude, shape, threshold, single=False):
    """:func:`proto_region` of |SM| upsampled to ``shape``."""
    peak_index = int(np.argmax(magnitude))
    py, px = divmod(peak_index, shape[1])
    peak = float(magnitude[py, px])
    if single or not peak > 0.0:
        region = np.zeros(shape, np.uint8)
        region[py, px] = 1
        return region, (px, py), 1
    above = (magnitude >= np.float32(threshold * peak)).view(np.uint8)  # 0/1 bytes, not copied
    region = np.zeros((shape[0] + 2, shape[1] + 2), np.uint8)
    area = cv2.floodFill(above, region, (px, py), 1, 0, 0, 8 | cv2.FLOODFILL_MASK_ONLY | (1 << 8))[0]
    return region[1:-1, 1:-1], (px, py), area


COMBINATION_RULES = ("mean", "rank")
"""How a committee combines its members' saliency maps (see :func:`combine_saliency`)."""


def member_map(saliency, shape, rule="mean"):
    """One committee member's share of the combined map, at (height, width) ``shape``, float32 in [0, 1].

    ``mean``: |SM| (clipped to BOUND) divided by its maximum; ``rank``: each pixel's dense rank among
    the map's |SM| values, over the number of distinct values less one. A degenerate map abstains
    (all zeros).
    """
    if is_degenerate(saliency):
        return np.zeros(shape, np.float32)
    magnitude = resize_to(_magnitude(saliency), shape)
    if rule == "rank":
        values, inverse = np.unique(magnitude, return_inverse=True)
        return (inverse.reshape(shape) / np.float32(max(len(values) - 1, 1))).astype(np.float32)
    peak = float(magnitude.max())
    return magnitude / np.float32(peak) if peak > 0.0 else np.zeros(shape, np.float32)


def combine_saliency(saliencies, rule="mean", weights=None):
    """A committee's saliency map: the weighted mean of its members' :func:`member_map`.

    The members' maps are brought to the shape of the largest of them; ``weights`` (default: all 1)
    are non-negative with a positive sum. Returns the float32 map.
    """
    shape = max((s.shape for s in saliencies), key=lambda one: one[0] * one[1])
    weights = [1.0] * len(saliencies) if weights is None else weights
    total = np.zeros(shape, np.float32)
    for saliency, weight in zip(saliencies, weights):
        if weight:
            total += np.float32(weight) * member_map(saliency, shape, rule)
    return total / np.float32(sum(weights))


# ---- the program ----
skeleton_proto_object = proto_object  # skeleton.proto_object(saliency, shape, threshold)


def evo_o(channels):
    """EVO_O = Dx(Im)"""
    Dx_Im = finite(dx(channels["Im"]))  # horizontal derivative of Im
    return Dx_Im


def evo_c(channels):
    """EVO_C = log2(Ih)"""
    Ih = channels["Ih"]  # hue (HSV)
    c1 = finite(log2(Ih))  # protected log2 of the absolute value (0 near 0)
    return c1


def efi(cms):
    """EFI = ||||((Dxy(CM_I) + |Dy(CM_C)|) + |||Dyy(CM_I) - CM_I| + (CM_O + CM_O)| - |Dx(CM_O) - |Dy(CM_C)|||) + (Dxy(CM_I) + Dy(CM_C))| + Dxy(CM_O)| + (||Dy(CM_C) + (Dxy(CM_I) + Dy(CM_C))| + (Dxy(CM_I) + (Dxy(CM_I) + Dxy(CM_I)))| + |Dy(CM_C)|)| - ((Dxy(CM_I))^2 - |(CP - Dyy(CM_I))|)|"""
    Dxy_CM_I = finite(dxy(cms["CM_I"]))  # mixed second derivative of CM_I
    Dy_CM_C = finite(dy(cms["CM_C"]))  # vertical derivative of CM_C
    e1 = finite(absolute(Dy_CM_C))  # absolute value
    e2 = finite(add(Dxy_CM_I, e1))  # pixel-wise sum
    Dyy_CM_I = finite(dyy(cms["CM_I"]))  # second vertical derivative of CM_I
    CM_I = cms["CM_I"]  # intensity conspicuity map
    e3 = finite(abs_sub(Dyy_CM_I, CM_I))  # absolute difference
    CM_O = cms["CM_O"]  # orientation conspicuity map
    e4 = finite(add(CM_O, CM_O))  # pixel-wise sum
    e5 = finite(abs_add(e3, e4))  # absolute value of the sum
    Dx_CM_O = finite(dx(cms["CM_O"]))  # horizontal derivative of CM_O
    e6 = finite(absolute(Dy_CM_C))  # absolute value
    e7 = finite(abs_sub(Dx_CM_O, e6))  # absolute difference
    e8 = finite(abs_sub(e5, e7))  # absolute difference
    e9 = finite(add(e2, e8))  # pixel-wise sum
    e10 = finite(add(Dxy_CM_I, Dy_CM_C))  # pixel-wise sum
    e11 = finite(abs_add(e9, e10))  # absolute value of the sum
    Dxy_CM_O = finite(dxy(cms["CM_O"]))  # mixed second derivative of CM_O
    e12 = finite(abs_add(e11, Dxy_CM_O))  # absolute value of the sum
    e13 = finite(add(Dxy_CM_I, Dy_CM_C))  # pixel-wise sum
    e14 = finite(abs_add(Dy_CM_C, e13))  # absolute value of the sum
    e15 = finite(add(Dxy_CM_I, Dxy_CM_I))  # pixel-wise sum
    e16 = finite(add(Dxy_CM_I, e15))  # pixel-wise sum
    e17 = finite(abs_add(e14, e16))  # absolute value of the sum
    e18 = finite(absolute(Dy_CM_C))  # absolute value
    e19 = finite(add(e17, e18))  # pixel-wise sum
    e20 = finite(abs_add(e12, e19))  # absolute value of the sum
    e21 = finite(square(Dxy_CM_I))  # square
    CP = cms["CP"]  # centre prior: a Gaussian at the frame's centre, sigma a sixth of each side
    e22 = finite(sub(CP, Dyy_CM_I))  # pixel-wise difference
    e23 = finite(absolute(e22))  # absolute value
    e24 = finite(sub(e21, e23))  # pixel-wise difference
    e25 = finite(abs_sub(e20, e24))  # absolute difference
    return e25


def conspicuity_maps(rgb):
    """The maps the EFI reads (CM_I, CM_O, CM_C, CP) of an HxWx3 uint8 RGB image."""
    channels = colour_channels(rgb)
    return {
        "CM_I": conspicuity(intensity(channels), centres=(2, 3, 4), deltas=(3, 4), cm_level=2, levels=9),
        "CM_O": conspicuity(evo_o(channels), centres=(2, 3, 4), deltas=(3, 4), cm_level=2, levels=9),
        "CM_C": conspicuity(evo_c(channels), centres=(2, 3, 4), deltas=(3, 4), cm_level=2, levels=9),
        "CP": centre_prior(level_shape(rgb.shape[:2], 2, 9)),
    }


def saliency_map(rgb):
    """The saliency map SM (float32, pyramid level 2) of an HxWx3 uint8 RGB image."""
    with np.errstate(all="ignore"):
        return efi(conspicuity_maps(rgb))


def proto_object(rgb):
    """The proto-object (HxW bool mask) of an HxWx3 uint8 RGB image, at the image's own size."""
    return skeleton_proto_object(saliency_map(rgb), rgb.shape[:2], 0.3)[0]


EVALUATION_RESOLUTION = (160, 120)
"""(width, height) the program was evolved at, or None: what brainprog detect/track run it at."""


def proto_object_as_evolved(rgb):
    """The proto-object computed at EVALUATION_RESOLUTION and mapped back to the image's size."""
    size = (rgb.shape[1], rgb.shape[0])
    if EVALUATION_RESOLUTION is None or size == EVALUATION_RESOLUTION:
        return proto_object(rgb)
    small = proto_object(cv2.resize(rgb, EVALUATION_RESOLUTION, interpolation=cv2.INTER_AREA))
    return cv2.resize(small.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST).astype(bool)


def main(argv):
    """python THIS.py IMAGE OUT.png: write the proto-object of IMAGE (as evolved) as a 0/255 PNG."""
    if len(argv) != 3:
        print(f"usage: python {argv[0]} IMAGE OUT.png", file=sys.stderr)
        return 2
    bgr = cv2.imread(argv[1], cv2.IMREAD_COLOR)
    if bgr is None:
        print(f"{argv[0]}: cannot read image {argv[1]}", file=sys.stderr)
        return 2
    mask = proto_object_as_evolved(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    try:
        written = cv2.imwrite(argv[2], mask.astype(np.uint8) * 255)
    except cv2.error:
        written = False
    if not written:
        print(f"{argv[0]}: cannot write {argv[2]}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
