"""The fixed artificial dorsal stream (ADS), with NumPy and OpenCV only.

Colour terminals, the centre-surround operator with Itti's normalisation N(.),
the proto-object and the F-measure. Exported standalone programs copy this
module verbatim (minus the kernels import), so it depends on nothing else.
"""

import cv2
import numpy as np

from brainprog.primitives.kernels import BOUND, EPS, finite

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
    region, peak, _ = proto_region(saliency, shape, threshold, single=is_degenerate(saliency))
    return region.astype(bool), peak


def proto_region(saliency, shape, threshold=PROTO_THRESHOLD, single=False):
    """:func:`proto_object` as a 0/1 uint8 array, with the peak (x, y) and the region's pixel count.

    ``single`` gives the peak pixel alone (what a degenerate map gets), as does a zero peak.
    """
    magnitude = resize_to(np.abs(np.clip(saliency, -BOUND, BOUND)).astype(np.float32), shape)
    peak_index = int(np.argmax(magnitude))
    py, px = divmod(peak_index, shape[1])
    peak = float(magnitude[py, px])
    if single or not peak > 0.0:
        region = np.zeros(shape, np.uint8)
        region[py, px] = 1
        return region, (px, py), 1
    above = (magnitude >= np.float32(threshold * peak)).astype(np.uint8)
    region = np.zeros((shape[0] + 2, shape[1] + 2), np.uint8)
    area = cv2.floodFill(above, region, (px, py), 1, 0, 0, 8 | cv2.FLOODFILL_MASK_ONLY | (1 << 8))[0]
    return region[1:-1, 1:-1], (px, py), area
