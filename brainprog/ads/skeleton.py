"""The fixed artificial dorsal stream (ADS), with NumPy and OpenCV only.

Colour terminals, the centre-surround operator with Itti's normalisation N(.),
the proto-object and the F-measure. Exported standalone programs copy this
module verbatim (minus the kernels import), so it depends on nothing else.
"""

import cv2
import numpy as np

from brainprog.primitives.kernels import BOUND, EPS, finite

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
    if image.ndim == 2:
        return cv2.resize(image, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
    return _resize_stack(image, tuple(shape))


_CHANNELS = 128
"""The most channels OpenCV takes in one array from Python."""


def _resize_stack(stack, shape):
    """:func:`resize_to` of each map of a stack (N x h x w), with the numbers of one ``cv2.resize`` per map.

    Maps of two rows or more go through OpenCV as one tall image. OpenCV resizes them with IPP, which
    reads past a map's first and last rows copies of them; so each map is framed above and below by
    ``p`` such copies, ``p`` the fewest rows that the scale maps to a whole number of output rows, and
    the output rows of its own rows are cut out. Without IPP (switched off, or not built in) OpenCV's own
    code weighs each output row by its place in the image, so the maps then go one at a time. Maps of one
    row, which OpenCV resizes with its own code (and there each channel gets the numbers of one map
    alone), go as the channels of one array. Maps as channels of more rows would not: IPP takes one
    channel, or three, or four. The result of a tall image is a view of it, each map's rows contiguous.
    """
    count, h, w = stack.shape
    height, width = shape
    if not count:
        return np.empty((0, height, width), stack.dtype)
    if h == 1:
        out = np.empty((count, height, width), stack.dtype)
        for start in range(0, count, _CHANNELS):
            channels = np.ascontiguousarray(stack[start : start + _CHANNELS].transpose(1, 2, 0))
            resized = cv2.resize(channels, (width, height), interpolation=cv2.INTER_LINEAR)
            out[start : start + _CHANNELS] = resized.reshape(height, width, -1).transpose(2, 0, 1)
        return out
    if not cv2.ipp.useIPP():
        return _each(stack, shape, lambda one: cv2.resize(one, (width, height), interpolation=cv2.INTER_LINEAR))
    rows, framed, offset = _resize_frame(h, height)
    tall = cv2.resize(stack[:, rows].reshape(-1, w), (width, count * framed), interpolation=cv2.INTER_LINEAR)
    return tall.reshape(count, framed, width)[:, offset : offset + height]  # each map's rows are contiguous


_RESIZE_FRAMES = {}


def _resize_frame(h, height):
    """How :func:`_resize_stack` frames a map of ``h`` rows resized to ``height``: the row indices of the framed
    map, its number of output rows, and the first output row of the map's own (kept per pair)."""
    frame = _RESIZE_FRAMES.get((h, height))
    if frame is None:
        p = h // int(np.gcd(h, height))
        frame = _RESIZE_FRAMES[(h, height)] = (
            np.clip(np.arange(-p, h + p), 0, h - 1),
            (h + 2 * p) * height // h,
            p * height // h,
        )
    return frame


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

    A constant map gives zeros. ``image`` may be a stack of maps (N x H x W), each normalised alone; the maps
    are scaled into one tall image, each followed by a row of -inf, so that one 3x3 dilation finds every
    map's local maxima (the row is never the largest value near a map's pixel, as the border is not).
    """
    if image.ndim == 2:
        return itti_normalize(image[None])[0]
    count, height, width = image.shape
    flat = image.reshape(count, -1)
    lows = np.minimum.reduce(flat, axis=1).tolist()
    highs = np.maximum.reduce(flat, axis=1).tolist()
    live = [high - low > EPS for low, high in zip(lows, highs)]
    scales = [1.0 / (high - low) if alive else 0.0 for low, high, alive in zip(lows, highs, live)]
    framed = np.empty((count, height + 1, width), np.float32)
    framed[:, height] = -np.inf
    scaled = framed[:, :height]
    np.subtract(image, np.array(lows, np.float32).reshape(count, 1, 1), out=scaled)
    np.multiply(scaled, np.array(scales, np.float32).reshape(count, 1, 1), out=scaled)
    tall = framed.reshape(-1, width)
    at = np.flatnonzero((tall == cv2.dilate(tall, _NEIGHBOURHOOD)) & (tall > 0.05))
    values = tall.reshape(-1)[at]  # the local maxima, map after map
    found = np.bincount(at // ((height + 1) * width), minlength=count).tolist()
    factors, end = [], 0
    for alive, peaks in zip(live, found):
        end += peaks
        if not alive:
            factors.append(0.0)
            continue
        mean_others = (float(np.add.reduce(values[end - peaks : end])) - 1.0) / (peaks - 1) if peaks > 1 else 0.0
        factors.append((1.0 - mean_others) ** 2)
    return np.multiply(scaled, np.array(factors, np.float32).reshape(count, 1, 1), out=scaled)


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
    """:func:`proto_region` of each map of a stack (N x h x w), as one stack of framed regions.

    Returns ``(framed, peaks, areas)``: ``framed`` (N x (H + 2) x (W + 2) uint8, ``shape`` = (H, W)) holds the
    region of map ``i`` as 0/1 in ``framed[i, 1:-1, 1:-1]`` (its frame holds what ``cv2.floodFill`` leaves
    there); ``peaks[i]`` is the (x, y) of its peak and ``areas[i]`` its pixel count, 0 for a degenerate map,
    whose region is empty. The upsampling, peaks and thresholds run on the whole stack; the fill image by image.
    """
    height, width = shape
    degenerate = is_degenerate(saliency)
    live = np.flatnonzero(~degenerate).tolist()
    framed = np.zeros((len(saliency), height + 2, width + 2), np.uint8)
    peaks, areas = [(0, 0)] * len(saliency), [0] * len(saliency)
    if not live:
        return framed, peaks, areas
    magnitudes = resize_to(_magnitude(saliency[live]), shape).reshape(len(live), -1)
    indices = magnitudes.argmax(axis=1)
    values = magnitudes[np.arange(len(live)), indices].tolist()
    levels = np.array([np.float32(threshold * peak) for peak in values], np.float32)
    above = (magnitudes >= levels[:, None]).view(np.uint8).reshape(len(live), height, width)
    for row, index, flat_index, peak in zip(live, range(len(live)), indices.tolist(), values):
        py, px = divmod(flat_index, width)
        peaks[row] = (px, py)
        areas[row] = _fill(above[index], framed[row], (px, py), peak > 0.0)
    return framed, peaks, areas


def _magnitude(saliency):
    """|SM|, clipped to BOUND, float32."""
    return np.abs(np.clip(saliency, -BOUND, BOUND)).astype(np.float32)


def _region_of(magnitude, shape, threshold, single=False):
    """:func:`proto_region` of |SM| upsampled to ``shape``."""
    peak_index = int(np.argmax(magnitude))
    py, px = divmod(peak_index, shape[1])
    peak = float(magnitude[py, px])
    live = not single and peak > 0.0
    above = (magnitude >= np.float32(threshold * peak)).view(np.uint8) if live else None  # 0/1 bytes, not copied
    framed = np.zeros((shape[0] + 2, shape[1] + 2), np.uint8)
    area = _fill(above, framed, (px, py), live)
    return framed[1:-1, 1:-1], (px, py), area


def _fill(above, framed, peak, live):
    """The region of ``peak`` (x, y) among the 1s of ``above`` (8-connected), written as 1s into ``framed`` (a
    mask one pixel larger on every side, as ``cv2.floodFill`` takes it); its pixel count. Not ``live``: the peak
    pixel alone."""
    if not live:
        framed[peak[1] + 1, peak[0] + 1] = 1
        return 1
    return cv2.floodFill(above, framed, peak, 1, 0, 0, 8 | cv2.FLOODFILL_MASK_ONLY | (1 << 8))[0]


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
