r"""Brain program exported by brainprog 0.1.0: standalone, NumPy and OpenCV only.

EVO_O = Dxx(Ig)
EVO_C = log2(log2(Ih))
EVO_S = dilation_disk(dilation_disk(Im))
EFI   = (CM_S + ((CM_C + ((CM_O + Dy((CP + Dy(CM_C)))) - Dyy(CM_I))) + ((Dxy(CM_I) + (CP + ((Dy(CM_C) + Dyy(CM_I)) - Dyy(CM_I)))) - Dyy(CM_I)))) - Dyy(CM_I)

EVO_O   1 node , depth  0, gives CM_O
EVO_C   3 nodes, depth  2, gives CM_C
EVO_S   3 nodes, depth  2, gives CM_S
EFI    26 nodes, depth  8, reads CM_I, CM_O, CM_C, CM_S, CP
Skeleton: levels 9, centres (2, 3, 4), deltas (3, 4), CM level 2, proto-object threshold 0.3.
Meta experiment: "horse_5fold_prior"
Meta fold: null
Meta run: 0
Meta train_f: 0.6690636586561816
Meta test_f: null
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


def finite(image):
    """Clip into [-BOUND, BOUND] and replace NaN by 0; float32 (a float32 input is changed in place)."""
    out = image if isinstance(image, np.ndarray) and image.dtype == np.float32 else np.asarray(image, np.float32)
    # Most outputs are already in range: two reductions (a NaN fails both tests) instead of a clip and a NaN scan.
    if out.size and -BOUND <= np.minimum.reduce(out, axis=None) and np.maximum.reduce(out, axis=None) <= BOUND:
        return out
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


def thresh(a):
    return (a > a.mean()).astype(np.float32)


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
    return (a > a.mean()).astype(np.uint8)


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
    """Dyadic Gaussian pyramid; a level never shrinks below 1x1 (it repeats the previous one)."""
    pyramid = [image]
    for _ in range(1, levels):
        prev = pyramid[-1]
        h, w = prev.shape
        if h < 2 or w < 2:
            pyramid.append(prev)
        else:
            pyramid.append(cv2.pyrDown(prev, dstsize=((w + 1) // 2, (h + 1) // 2)))
    return pyramid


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


def resize_to(image, shape):
    """Bilinear resize to (height, width) (no-op when already that size)."""
    if image.shape == tuple(shape):
        return image
    return cv2.resize(image, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)


_NEIGHBOURHOOD = np.ones((3, 3), np.uint8)
"""The 3x3 neighbourhood in which a local maximum of N(.) is the largest value."""


def itti_normalize(image):
    """Itti's N(.): scale to [0, 1], then multiply by (1 - m)^2, m = mean of the other local maxima.

    A constant map gives zeros.
    """
    low, high, _, _ = cv2.minMaxLoc(image)
    if not high - low > EPS:
        return np.zeros_like(image)
    scaled = (image - np.float32(low)) * np.float32(1.0 / (high - low))
    peaks = (scaled == cv2.dilate(scaled, _NEIGHBOURHOOD)) & (scaled > 0.05)
    values = scaled[peaks]
    mean_others = (float(values.sum()) - 1.0) / (values.size - 1) if values.size > 1 else 0.0
    return scaled * np.float32((1.0 - mean_others) ** 2)


def conspicuity(visual_map, centres=CENTRES, deltas=DELTAS, cm_level=CM_LEVEL, levels=PYRAMID_LEVELS):
    """Centre-surround of one visual map: sum over c, s = c + delta of N(|VM(c) - VM(s)|) at cm_level.

    The result is normalised once more with N(.), so the four maps share a scale.
    """
    pyramid = gaussian_pyramid(finite(np.array(visual_map, np.float32)), levels)
    out_shape = pyramid[cm_level].shape
    total = np.zeros(out_shape, np.float32)
    for c in centres:
        for delta in deltas:
            s = min(c + delta, levels - 1)
            contrast = np.abs(pyramid[c] - resize_to(pyramid[s], pyramid[c].shape))
            total += resize_to(itti_normalize(contrast), out_shape)
    return itti_normalize(total)


def is_degenerate(saliency):
    """True when a saliency map cannot define a proto-object (constant, or not finite)."""
    low, high = float(np.minimum.reduce(saliency, axis=None)), float(np.maximum.reduce(saliency, axis=None))
    if not (np.isfinite(low) and np.isfinite(high)):  # a NaN makes both reductions NaN
        return True
    if low >= 0.0:
        smallest, largest = low, high
    elif high <= 0.0:
        smallest, largest = -high, -low
    else:
        smallest, largest = float(np.abs(saliency).min()), max(-low, high)
    return not largest - smallest > EPS * max(1.0, largest)


def proto_object(saliency, shape, threshold=PROTO_THRESHOLD):
    """The proto-object: spread from the peak of |SM| over the connected region above threshold * peak.

    ``saliency`` is upsampled to ``shape`` (height, width) first. Returns (mask, (x, y) of the peak).
    A degenerate map gives the single peak pixel.
    """
    magnitude = resize_to(np.abs(np.clip(saliency, -BOUND, BOUND)).astype(np.float32), shape)
    peak_index = int(np.argmax(magnitude))
    py, px = divmod(peak_index, shape[1])
    peak = float(magnitude[py, px])
    if is_degenerate(saliency) or not peak > 0.0:
        mask = np.zeros(shape, bool)
        mask[py, px] = True
        return mask, (px, py)
    above = (magnitude >= np.float32(threshold * peak)).astype(np.uint8)
    region = np.zeros((shape[0] + 2, shape[1] + 2), np.uint8)
    cv2.floodFill(above, region, (px, py), 1, 0, 0, 8 | cv2.FLOODFILL_MASK_ONLY | (1 << 8))
    return region[1:-1, 1:-1].astype(bool), (px, py)


# ---- the program ----
skeleton_proto_object = proto_object  # skeleton.proto_object(saliency, shape, threshold)


def evo_o(channels):
    """EVO_O = Dxx(Ig)"""
    Dxx_Ig = finite(dxx(channels["Ig"]))  # second horizontal derivative of Ig
    return Dxx_Ig


def evo_c(channels):
    """EVO_C = log2(log2(Ih))"""
    Ih = channels["Ih"]  # hue (HSV)
    c1 = finite(log2(Ih))  # protected log2 of the absolute value (0 near 0)
    c2 = finite(log2(c1))  # protected log2 of the absolute value (0 near 0)
    return c2


def evo_s(channels):
    """EVO_S = dilation_disk(dilation_disk(Im))"""
    Im = channels["Im"]  # magenta (CMYK)
    s1 = finite(dilate(Im, 'disk'))  # grayscale dilation by a disk
    s2 = finite(dilate(s1, 'disk'))  # grayscale dilation by a disk
    return s2


def efi(cms):
    """EFI = (CM_S + ((CM_C + ((CM_O + Dy((CP + Dy(CM_C)))) - Dyy(CM_I))) + ((Dxy(CM_I) + (CP + ((Dy(CM_C) + Dyy(CM_I)) - Dyy(CM_I)))) - Dyy(CM_I)))) - Dyy(CM_I)"""
    CM_S = cms["CM_S"]  # shape conspicuity map
    CM_C = cms["CM_C"]  # colour conspicuity map
    CM_O = cms["CM_O"]  # orientation conspicuity map
    CP = cms["CP"]  # centre prior: a Gaussian at the frame's centre, sigma a sixth of each side
    Dy_CM_C = finite(dy(cms["CM_C"]))  # vertical derivative of CM_C
    e1 = finite(add(CP, Dy_CM_C))  # pixel-wise sum
    e2 = finite(dy(e1))  # vertical derivative (Sobel / 8)
    e3 = finite(add(CM_O, e2))  # pixel-wise sum
    Dyy_CM_I = finite(dyy(cms["CM_I"]))  # second vertical derivative of CM_I
    e4 = finite(sub(e3, Dyy_CM_I))  # pixel-wise difference
    e5 = finite(add(CM_C, e4))  # pixel-wise sum
    Dxy_CM_I = finite(dxy(cms["CM_I"]))  # mixed second derivative of CM_I
    e6 = finite(add(Dy_CM_C, Dyy_CM_I))  # pixel-wise sum
    e7 = finite(sub(e6, Dyy_CM_I))  # pixel-wise difference
    e8 = finite(add(CP, e7))  # pixel-wise sum
    e9 = finite(add(Dxy_CM_I, e8))  # pixel-wise sum
    e10 = finite(sub(e9, Dyy_CM_I))  # pixel-wise difference
    e11 = finite(add(e5, e10))  # pixel-wise sum
    e12 = finite(add(CM_S, e11))  # pixel-wise sum
    e13 = finite(sub(e12, Dyy_CM_I))  # pixel-wise difference
    return e13


def conspicuity_maps(rgb):
    """The maps the EFI reads (CM_I, CM_O, CM_C, CM_S, CP) of an HxWx3 uint8 RGB image."""
    channels = colour_channels(rgb)
    return {
        "CM_I": conspicuity(intensity(channels), centres=(2, 3, 4), deltas=(3, 4), cm_level=2, levels=9),
        "CM_O": conspicuity(evo_o(channels), centres=(2, 3, 4), deltas=(3, 4), cm_level=2, levels=9),
        "CM_C": conspicuity(evo_c(channels), centres=(2, 3, 4), deltas=(3, 4), cm_level=2, levels=9),
        "CM_S": conspicuity(evo_s(channels), centres=(2, 3, 4), deltas=(3, 4), cm_level=2, levels=9),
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
