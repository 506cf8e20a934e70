"""The hand-designed Itti-Koch instance of the ADS skeleton: the no-evolution baseline.

Intensity, colour opponency (red-green, blue-yellow) and Gabor orientation at
0, 45, 90 and 135 degrees, each through the same centre-surround operator and
N(.); SM = (N(CM_I) + N(CM_O) + N(CM_C)) / 3; the same proto-object spreading.
"""

from __future__ import annotations

import json

import cv2
import numpy as np

from brainprog.ads import skeleton
from brainprog.ads.saliency import Detection, ImageTerminals, StreamParams, detection_from_saliency

GABOR_ANGLES = (0.0, 45.0, 90.0, 135.0)
GABOR_KERNELS = tuple(
    cv2.getGaborKernel((9, 9), sigma=2.0, theta=np.deg2rad(a), lambd=5.0, gamma=1.0, psi=0.0, ktype=cv2.CV_32F)
    for a in GABOR_ANGLES
)


def gabor_energy(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """|image * kernel|: the oriented Gabor response magnitude."""
    return np.abs(cv2.filter2D(image, cv2.CV_32F, kernel, borderType=cv2.BORDER_REFLECT))


def itti_saliency(terminals: ImageTerminals, params: StreamParams) -> tuple[np.ndarray, dict]:
    """The Itti-Koch saliency map and its three conspicuity maps."""
    lum = terminals["VM_I"]
    cm_i = params.conspicuity(lum)
    cm_o = skeleton.itti_normalize(sum(params.conspicuity(gabor_energy(lum, k)) for k in GABOR_KERNELS))
    cm_c = skeleton.itti_normalize(params.conspicuity(terminals["rgopon"]) + params.conspicuity(terminals["byopon"]))
    maps = {"CM_I": cm_i, "CM_O": cm_o, "CM_C": cm_c}
    sm = (skeleton.itti_normalize(cm_i) + skeleton.itti_normalize(cm_o) + skeleton.itti_normalize(cm_c)) / np.float32(
        3.0
    )
    return sm, maps


def itti_detect(
    rgb: np.ndarray, params: StreamParams = StreamParams(), terminals: ImageTerminals | None = None
) -> Detection:
    """Run the Itti-Koch baseline on an HxWx3 uint8 RGB image."""
    terminals = ImageTerminals(rgb) if terminals is None else terminals
    sm, maps = itti_saliency(terminals, params)
    return detection_from_saliency(sm, terminals.shape, params, maps)


def itti_text(params: StreamParams = StreamParams()) -> str:
    """The Itti-Koch stream in the text form's layout, for ``brainprog show itti`` (not loadable)."""
    angles = ", ".join(f"{a:g}" for a in GABOR_ANGLES)
    return (
        "# The hand-designed Itti-Koch stream (brainprog's baseline), built in: it is not a program file,\n"
        "# since its orientation channel uses Gabor filters, which are not primitives.\n"
        "VM_I  = (Ir + Ig + Ib)/3\n"
        f"VM_O  = |Gabor(VM_I, theta)|, theta in {{{angles}}} degrees, one conspicuity map each, summed and N()\n"
        "VM_C  = rgopon and byopon, one conspicuity map each, summed and N()\n"
        "EFI   = (N(CM_I) + N(CM_O) + N(CM_C)) / 3\n"
        f"ADS   = {json.dumps(params.as_dict())}\n"
    )
