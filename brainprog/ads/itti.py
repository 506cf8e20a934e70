"""The hand-designed Itti-Koch instance of the ADS skeleton: the no-evolution baseline.

Intensity, colour opponency (red-green, blue-yellow) and Gabor orientation at
0, 45, 90 and 135 degrees, each through the same centre-surround operator and
N(.); SM = (N(CM_I) + N(CM_O) + N(CM_C)) / 3; the same proto-object spreading.
:class:`IttiFeatures` also forms the top-down weighted map (:mod:`brainprog.ads.topdown`).
"""

from __future__ import annotations

import json

import cv2
import numpy as np

from brainprog.ads import skeleton
from brainprog.ads.saliency import Detection, ImageTerminals, StreamParams, detection_from_saliency
from brainprog.primitives.kernels import finite

__all__ = [
    "GABOR_ANGLES",
    "GABOR_KERNELS",
    "gabor_energy",
    "MAP_WEIGHTS",
    "BOTTOM_UP",
    "IttiFeatures",
    "itti_saliency",
    "itti_detect",
    "itti_text",
]

GABOR_ANGLES = (0.0, 45.0, 90.0, 135.0)
GABOR_KERNELS = tuple(
    cv2.getGaborKernel((9, 9), sigma=2.0, theta=np.deg2rad(a), lambd=5.0, gamma=1.0, psi=0.0, ktype=cv2.CV_32F)
    for a in GABOR_ANGLES
)


def gabor_energy(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """|image * kernel|: the oriented Gabor response magnitude."""
    return np.abs(cv2.filter2D(image, cv2.CV_32F, kernel, borderType=cv2.BORDER_REFLECT))


MAP_WEIGHTS = ("I", "O", "C", "R", "G", "B", "Y", "O0", "O45", "O90", "O135")
"""The maps a top-down weight vector scales (papers/003 §4.2 without its texture cue T): the intensity,
orientation and colour conspicuity maps, the broadly tuned colours R, G, B, Y and the four orientations."""
BOTTOM_UP = dict.fromkeys(MAP_WEIGHTS, 1.0)
"""All weights one: the bottom-up Itti-Koch map."""


class IttiFeatures:
    """The parts of one image's Itti-Koch stream that no weight changes, and the map a weight vector makes.

    With ``weights`` w (keys :data:`MAP_WEIGHTS`), papers/003 §4.2:
    RG = w_R·R − w_G·G and BY = w_B·B − w_Y·Y through the centre-surround operator,
    CM_C = N(C(RG) + C(BY)); CM_O = N(Σ_θ w_θ·C(|Gabor_θ|)); CM_I = C(I); and
    SM = (w_I·N(CM_I) + w_O·N(CM_O) + w_C·N(CM_C)) / 3. The paper writes w_θ inside the
    per-scale N(.), where Itti's N (a rescaling to [0, 1]) would divide it out; here it scales each
    orientation's normalised map before they are summed, as VOCUS weights its normalised maps.
    With every weight one this is exactly the bottom-up map.
    """

    def __init__(self, terminals: ImageTerminals, params: StreamParams):
        self.params = params
        lum = terminals["VM_I"]
        self.cm_i = params.conspicuity(lum)
        self.orientations = tuple(params.conspicuity(gabor_energy(lum, k)) for k in GABOR_KERNELS)
        self.colours = skeleton.broadly_tuned({name: terminals[name] for name in ("Ir", "Ig", "Ib")})
        self._colour_maps: dict = {}

    def _colour(self, first: str, second: str, w_first: float, w_second: float) -> np.ndarray:
        """C(w1·X1 − w2·X2), kept for the last weights asked (fitting varies one weight at a time)."""
        key = (first, second, w_first, w_second)
        if key not in self._colour_maps:
            opponency = finite(np.float32(w_first) * self.colours[first] - np.float32(w_second) * self.colours[second])
            self._colour_maps = {k: v for k, v in self._colour_maps.items() if k[0] != first} | {
                key: self.params.conspicuity(opponency)
            }
        return self._colour_maps[key]

    def conspicuity_maps(self, weights: dict = BOTTOM_UP) -> dict:
        """CM_I, CM_O and CM_C under ``weights``."""
        w = weights
        cm_o = skeleton.itti_normalize(
            sum(np.float32(w[f"O{a:g}"]) * m for a, m in zip(GABOR_ANGLES, self.orientations))
        )
        cm_c = skeleton.itti_normalize(self._colour("R", "G", w["R"], w["G"]) + self._colour("B", "Y", w["B"], w["Y"]))
        return {"CM_I": self.cm_i, "CM_O": cm_o, "CM_C": cm_c}

    def saliency(self, weights: dict = BOTTOM_UP) -> tuple[np.ndarray, dict]:
        """The saliency map under ``weights`` and its three conspicuity maps."""
        maps = self.conspicuity_maps(weights)
        total = sum(np.float32(weights[d]) * skeleton.itti_normalize(maps[f"CM_{d}"]) for d in ("I", "O", "C"))
        return total / np.float32(3.0), maps


def itti_saliency(terminals: ImageTerminals, params: StreamParams) -> tuple[np.ndarray, dict]:
    """The Itti-Koch saliency map and its three conspicuity maps (the bottom-up :class:`IttiFeatures`)."""
    return IttiFeatures(terminals, params).saliency(BOTTOM_UP)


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
