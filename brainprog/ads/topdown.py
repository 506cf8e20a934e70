"""Top-down weighted Itti-Koch (papers/003 §4.2, after VOCUS): per-map weights fitted to the object's ROI.

The weighted stream is :class:`~brainprog.ads.itti.IttiFeatures`: eleven weights
(:data:`~brainprog.ads.itti.MAP_WEIGHTS`: I, O, C; R, G, B, Y; the four orientations;
papers/003's texture cue T is not part of brainprog's Itti-Koch stream).

* ``itti-topdown`` (§4.2.1): on every training image the weights minimise the paper's
  e_ROI(w) = (max SM_TD − max SM_TD|ROI) / max SM_TD (the ROI is the object's mask), solved
  with Levenberg–Marquardt (``scipy.optimize.least_squares(method="lm")``); the per-image
  optima are averaged. e_ROI alone is one residual for eleven unknowns and is unchanged by
  some rescalings (all of w_I, w_O, w_C together, w_R with w_G, ...), so the least-squares
  problem adds :data:`RIDGE` · log w_i per weight: among equally good weights it picks those
  nearest the bottom-up map (all ones). The weights are fitted as log w, so they stay positive.
* ``itti-topdown-context`` (§4.2.2): the context of an image is the energy (mean square) of each
  of the eleven maps in its bottom-up stream; a small network (scikit-learn's ``MLPRegressor``)
  learns the per-image optimal log-weights from the context, and predicts an image's weights
  from its own context. The network is stored as numbers and run with NumPy.

A weights file is data (format ``brainprog-itti-topdown``), checked strictly on load.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brainprog.ads import skeleton
from brainprog.ads.itti import BOTTOM_UP, GABOR_ANGLES, MAP_WEIGHTS, IttiFeatures
from brainprog.ads.saliency import (
    Detection,
    ImageTerminals,
    StreamParams,
    detection_from_saliency,
    is_resolution,
    params_from_dict,
)
from brainprog.errors import ProgramError
from brainprog.records import check_header, write_json
from brainprog.safety import read_json_document

__all__ = [
    "METHODS",
    "SPEC_PREFIX",
    "FORMAT",
    "VERSION",
    "MAX_FILE_BYTES",
    "RIDGE",
    "DIFF_STEP",
    "MAX_ITERATIONS",
    "HIDDEN_UNITS",
    "LOG_WEIGHT_BOUND",
    "ACTIVATIONS",
    "roi_error",
    "ImageFit",
    "fit_image",
    "context_vector",
    "ContextNetwork",
    "fit_context_network",
    "TopDownWeights",
    "fit_topdown",
    "fit_images",
    "save_weights",
    "weights_from_dict",
    "load_weights",
]

METHODS = ("itti-topdown", "itti-topdown-context")
"""The two fitted variants."""
SPEC_PREFIX = "itti-topdown:"
"""``--program itti-topdown:FILE`` runs the weights file FILE."""
FORMAT = "brainprog-itti-topdown"
VERSION = 1
MAX_FILE_BYTES = 4 * 1024 * 1024
RIDGE = 0.05
"""Weight of the residuals RIDGE · log w_i that make the per-image fit well posed (see the module docstring)."""
DIFF_STEP = 0.05
"""Finite-difference step in log-weight (the maps are float32: a smaller step measures rounding noise)."""
MAX_ITERATIONS = 30
"""Residual evaluations of one per-image fit (each Jacobian costs eleven more maps)."""
HIDDEN_UNITS = 8
"""Hidden units of the context network (one tanh layer)."""
LOG_WEIGHT_BOUND = 5.0
"""Predicted log-weights are clipped to ±this (weights within e^±5)."""
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0), "identity": lambda x: x}


def roi_error(features: IttiFeatures, weights: dict, roi: np.ndarray) -> float:
    """papers/003 §4.2.1: e_ROI = (max SM − max SM inside the ROI) / max SM, on |SM| at the ROI's size
    (where the proto-object looks for its peak); 1 for a map without any positive value."""
    sm, _ = features.saliency(weights)
    magnitude = skeleton.resize_to(np.abs(sm).astype(np.float32), roi.shape)
    peak = float(magnitude.max())
    if not (math.isfinite(peak) and peak > 0.0):
        return 1.0
    return (peak - float(magnitude[roi].max())) / peak


def _weights(log_weights: np.ndarray) -> dict:
    return {name: float(math.exp(v)) for name, v in zip(MAP_WEIGHTS, log_weights)}


@dataclass(frozen=True)
class ImageFit:
    """The optimal weights of one image (as log-weights, :data:`MAP_WEIGHTS` order), its context and e_ROI."""

    log_weights: np.ndarray
    context: np.ndarray
    error_bottom_up: float
    error_fitted: float


def fit_image(features: IttiFeatures, roi: np.ndarray) -> ImageFit:
    """Levenberg–Marquardt on e_ROI (plus the ridge) for one image, from the bottom-up weights."""
    from scipy.optimize import least_squares

    if not roi.any():
        raise ValueError("the ROI is empty")

    def residuals(log_weights):
        return np.concatenate([[roi_error(features, _weights(log_weights), roi)], RIDGE * log_weights])

    def jacobian(log_weights):
        """Forward differences of step :data:`DIFF_STEP` (the maps are float32; see its note)."""
        here = residuals(log_weights)
        steps = np.eye(log_weights.size) * DIFF_STEP
        return np.stack([(residuals(log_weights + step) - here) / DIFF_STEP for step in steps], axis=1)

    start = np.zeros(len(MAP_WEIGHTS))
    before = roi_error(features, BOTTOM_UP, roi)
    if before == 0.0:  # the bottom-up peak is already inside: the residuals are all zero
        return ImageFit(start, context_vector(features), before, before)
    solution = least_squares(residuals, start, jac=jacobian, method="lm", max_nfev=MAX_ITERATIONS)
    log_weights = np.clip(solution.x, -LOG_WEIGHT_BOUND, LOG_WEIGHT_BOUND)
    after = roi_error(features, _weights(log_weights), roi)
    if after > before:  # LM's last step is its best, but clipping may undo it: never hand back a worse map
        log_weights, after = start, before
    return ImageFit(log_weights, context_vector(features), before, after)


def context_vector(features: IttiFeatures) -> np.ndarray:
    """papers/003 §4.2.2's context: the energy (mean square) of each map a weight scales, bottom-up."""
    maps = features.conspicuity_maps(BOTTOM_UP)
    energies = {d: skeleton.itti_normalize(maps[f"CM_{d}"]) for d in ("I", "O", "C")}
    energies |= features.colours
    energies |= {f"O{a:g}": m for a, m in zip(GABOR_ANGLES, features.orientations)}
    return np.array([float(np.mean(np.square(energies[name], dtype=np.float64))) for name in MAP_WEIGHTS])


@dataclass(frozen=True)
class ContextNetwork:
    """A fitted multilayer perceptron, context → log-weights, as plain arrays (run with NumPy)."""

    input_mean: np.ndarray
    input_scale: np.ndarray
    layers: tuple[tuple[np.ndarray, np.ndarray], ...]
    activation: str = "tanh"

    def log_weights(self, context: np.ndarray) -> np.ndarray:
        values = (np.asarray(context, np.float64) - self.input_mean) / self.input_scale
        for index, (matrix, bias) in enumerate(self.layers):
            values = values @ matrix + bias
            if index < len(self.layers) - 1:
                values = ACTIVATIONS[self.activation](values)
        return np.clip(values, -LOG_WEIGHT_BOUND, LOG_WEIGHT_BOUND)

    def to_dict(self) -> dict:
        return {
            "input_mean": self.input_mean.tolist(),
            "input_scale": self.input_scale.tolist(),
            "activation": self.activation,
            "layers": [{"weights": m.tolist(), "bias": b.tolist()} for m, b in self.layers],
        }


def fit_context_network(fits: list[ImageFit], *, seed: int) -> tuple[ContextNetwork, dict]:
    """Train the context network on the per-image optima (scikit-learn ``MLPRegressor``, L-BFGS); also
    return its iterations and whether L-BFGS converged (recorded, not warned: the optima are often all zero)."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    contexts = np.stack([f.context for f in fits])
    targets = np.stack([f.log_weights for f in fits])
    mean = contexts.mean(axis=0)
    scale = contexts.std(axis=0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    network = MLPRegressor(
        hidden_layer_sizes=(HIDDEN_UNITS,),
        activation="tanh",
        solver="lbfgs",
        alpha=1.0,
        max_iter=2000,
        random_state=seed,
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        network.fit((contexts - mean) / scale, targets)
    layers = tuple(
        (np.asarray(m, np.float64), np.asarray(b, np.float64)) for m, b in zip(network.coefs_, network.intercepts_)
    )
    converged = not any(issubclass(w.category, ConvergenceWarning) for w in caught)
    return ContextNetwork(mean, scale, layers, "tanh"), {"iterations": int(network.n_iter_), "converged": converged}


@dataclass
class TopDownWeights:
    """A fitted top-down Itti-Koch: fixed ``weights`` (itti-topdown) or a context ``network``."""

    method: str
    weights: dict | None = None
    network: ContextNetwork | None = None
    params: StreamParams = field(default_factory=StreamParams)
    resolution: tuple[int, int] | None = None
    fit: dict = field(default_factory=dict)

    def weights_for(self, features: IttiFeatures) -> dict:
        """The weights for one image: the fixed ones, or the network's for the image's context."""
        if self.network is None:
            return self.weights
        return _weights(self.network.log_weights(context_vector(features)))

    def detect(self, rgb: np.ndarray) -> Detection:
        """The top-down Itti-Koch detection of an HxWx3 uint8 RGB image."""
        terminals = ImageTerminals(rgb)
        features = IttiFeatures(terminals, self.params)
        sm, maps = features.saliency(self.weights_for(features))
        return detection_from_saliency(sm, terminals.shape, self.params, maps)

    def to_dict(self) -> dict:
        document = {"format": FORMAT, "version": VERSION, "method": self.method, "maps": list(MAP_WEIGHTS)}
        if self.network is None:
            document["weights"] = dict(self.weights)
        else:
            document["network"] = self.network.to_dict()
        return document | {
            "ads": self.params.as_dict(),
            "resolution": None if self.resolution is None else list(self.resolution),
            "fit": self.fit,
        }


def fit_topdown(
    fits: list[ImageFit],
    *,
    method: str,
    seed: int = 0,
    params: StreamParams = StreamParams(),
    resolution: tuple[int, int] | None = None,
) -> TopDownWeights:
    """A :class:`TopDownWeights` from per-image fits: their mean weights, or the context network on them."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not fits:
        raise ValueError("no image to fit the weights on")
    record = {
        "images": len(fits),
        "mean_e_roi_bottom_up": float(np.mean([f.error_bottom_up for f in fits])),
        "mean_e_roi_fitted": float(np.mean([f.error_fitted for f in fits])),
        "ridge": RIDGE,
        "seed": seed,
    }
    if method == "itti-topdown":
        mean = np.mean([np.exp(f.log_weights) for f in fits], axis=0)
        weights = {name: float(v) for name, v in zip(MAP_WEIGHTS, mean)}
        return TopDownWeights(method, weights=weights, params=params, resolution=resolution, fit=record)
    network, training = fit_context_network(fits, seed=seed)
    record["network_training"] = training
    return TopDownWeights(method, network=network, params=params, resolution=resolution, fit=record)


def fit_images(images, masks, params: StreamParams = StreamParams()) -> list[ImageFit]:
    """The per-image fit of every (RGB image, boolean mask) pair."""
    return [
        fit_image(IttiFeatures(ImageTerminals(np.asarray(rgb)), params), np.asarray(m, bool))
        for rgb, m in zip(images, masks)
    ]


def save_weights(path: str | Path, weights: TopDownWeights) -> Path:
    """Write a weights file (versioned JSON, atomically)."""
    return write_json(path, weights.to_dict())


def _numbers(value, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A finite float array of exactly ``shape`` from nested JSON lists; ValueError naming ``name``."""

    def check(item, dims, where):
        if not dims:
            if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
                raise ValueError(f"{where} must be a finite number, got {item!r}"[:160])
            return
        if not isinstance(item, list) or len(item) != dims[0]:
            raise ValueError(f"{where} must be a list of {dims[0]} values")
        for index, sub in enumerate(item):
            check(sub, dims[1:], f"{where}[{index}]")

    check(value, shape, name)
    return np.asarray(value, np.float64).reshape(shape)


def _network_from_dict(data) -> ContextNetwork:
    if not isinstance(data, dict) or set(data) != {"input_mean", "input_scale", "activation", "layers"}:
        raise ValueError("'network' must be an object with input_mean, input_scale, activation and layers")
    n = len(MAP_WEIGHTS)
    mean = _numbers(data["input_mean"], "network.input_mean", (n,))
    scale = _numbers(data["input_scale"], "network.input_scale", (n,))
    if not (scale > 0).all():
        raise ValueError("network.input_scale must be positive")
    if data["activation"] not in ACTIVATIONS:
        raise ValueError(f"network.activation must be one of {', '.join(ACTIVATIONS)}, got {data['activation']!r}")
    layers, width = [], n
    if not isinstance(data["layers"], list) or not 1 <= len(data["layers"]) <= 8:
        raise ValueError("network.layers must be a list of 1 to 8 layers")
    for index, layer in enumerate(data["layers"]):
        where = f"network.layers[{index}]"
        if not isinstance(layer, dict) or set(layer) != {"weights", "bias"}:
            raise ValueError(f"{where} must be an object with weights and bias")
        rows = layer["weights"]
        out = len(rows[0]) if isinstance(rows, list) and rows and isinstance(rows[0], list) else 0
        last = index == len(data["layers"]) - 1
        if not 1 <= out <= 256 or (last and out != n):
            raise ValueError(f"{where}.weights must be {width} rows of {n if last else '1 to 256'} numbers")
        layers.append(
            (_numbers(rows, f"{where}.weights", (width, out)), _numbers(layer["bias"], f"{where}.bias", (out,)))
        )
        width = out
    return ContextNetwork(mean, scale, tuple(layers), data["activation"])


_KEYS = {"format", "version", "method", "maps", "weights", "network", "ads", "resolution", "fit"}


def weights_from_dict(data) -> TopDownWeights:
    """A :class:`TopDownWeights` from its JSON document; ValueError naming the first problem."""
    check_header(
        data,
        label="a weights",
        what="a top-down Itti-Koch weights file",
        fmt=FORMAT,
        version=VERSION,
        keys=_KEYS,
        optional={"weights", "network"},
    )
    method = data["method"]
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}"[:200])
    if data["maps"] != list(MAP_WEIGHTS):
        raise ValueError(f"maps must be {list(MAP_WEIGHTS)}")
    wanted = "weights" if method == "itti-topdown" else "network"
    other = "network" if wanted == "weights" else "weights"
    if wanted not in data or other in data:
        raise ValueError(f"a {method} file holds '{wanted}' and no '{other}'")
    weights = network = None
    if method == "itti-topdown":
        given = data["weights"]
        if not isinstance(given, dict) or set(given) != set(MAP_WEIGHTS):
            raise ValueError(f"weights must hold exactly the {len(MAP_WEIGHTS)} maps {', '.join(MAP_WEIGHTS)}")
        values = _numbers([given[name] for name in MAP_WEIGHTS], "weights", (len(MAP_WEIGHTS),))
        if (values < 0).any() or not (values[:3] > 0).any():
            raise ValueError("weights must be >= 0, and one of I, O, C > 0")
        weights = {name: float(v) for name, v in zip(MAP_WEIGHTS, values)}
    else:
        network = _network_from_dict(data["network"])
    resolution = data["resolution"]
    if resolution is not None and not is_resolution(resolution):
        raise ValueError("resolution must be null or [width, height], integers in [8, 4096]")
    if not isinstance(data["fit"], dict):
        raise ValueError("'fit' must be an object")
    return TopDownWeights(
        method,
        weights=weights,
        network=network,
        params=params_from_dict(data["ads"]),
        resolution=None if resolution is None else tuple(resolution),
        fit=data["fit"],
    )


def load_weights(path: str | Path) -> TopDownWeights:
    """Read a weights file; any problem is one :class:`ProgramError` line naming the file."""
    path = Path(path)
    data = read_json_document(path, what="weights file", error=ProgramError, limit=MAX_FILE_BYTES)
    try:
        return weights_from_dict(data)
    except ValueError as exc:
        raise ProgramError(f"{path}: {exc}") from None
