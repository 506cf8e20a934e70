"""Numeric definitions of every primitive, with NumPy and OpenCV only.

Images are 2-D float32 arrays; constants are Python floats. Every function is
protected: on finite input it returns a finite float32 array of the input's
shape (the caller clips the result into ``[-BOUND, BOUND]`` with :func:`finite`).
This module is copied verbatim into exported standalone programs, so it must not
import anything but NumPy and OpenCV.
"""

import cv2
import numpy as np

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
