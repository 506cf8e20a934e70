"""Top-down attention for taught trackers: combined maps, gating by the prediction, online appearance.

A taught model (:class:`TaughtModel`, written by ``brainprog teach``) holds an appearance
model (:mod:`brainprog.tracking.appearance`), up to two programs taught on the annotated
frames and the settings below. Per frame, at the model's resolution, :class:`Attention`

1. computes the maps its combination needs: ``td`` the back-projection P(object | colour),
   ``bu`` the |SM| of the bottom-up program (normalised to [0, 1]) and ``evolved`` the |SM| of
   the program evolved with the ``Iap`` terminal (the back-projection as an EVO_C input, so
   evolution decides how bottom-up and top-down evidence mix);
2. combines them (:data:`COMBINATIONS`): ``fixed`` SM = k·SM_BU + (1 − k)·SM_TD; ``dynamic``
   the same with k following papers/003 §4.3, dk/dt = −c·k + a·E_BU/E_TD (one Euler step per
   frame, k clipped to [0, 1]; E is the energy of :func:`energy`); ``product`` SM_BU × SM_TD;
   ``ensemble`` the mean of ``td``, ``bu`` and ``evolved``;
3. gates it (:class:`Gate`): the object is sought only in a window around the tracker's
   prediction (``scale`` × the running box, at least ``min_side`` pixels), the whole frame
   only on re-acquisition (after a lost frame, or with no prediction);
   optionally passed through a dynamic neural field (:mod:`brainprog.tracking.field`,
   papers/000 §3-4) on the conspicuity lattice, the temporal stage whose output f(u)
   replaces the combined map;
4. localises the object: the seed is the maximum, inside the gate, of the combined map
   averaged over a box of the object's running size; the region is the pixels of that box
   enlarged ``grow`` times (clipped to the gate) whose value is at least ``threshold`` × its
   peak; the running size follows (at rate ``size_rate``, at most ±25 % a frame) the region's
   extent (``sizing="extent"``) or, by default, its area (``"area"``: the box scales by
   sqrt(share of the box the region fills / that share on the first tracked frame), so a box
   can grow with its object although the region never leaves the box); the gaze point is
   the region's centroid, and the box of the running size is centred where the teaching
   frames put the truth box's centre relative to that centroid (the model's ``box_offsets``,
   in box units, one per combination);
   the frame is *lost* when the seed's box mean is below ``lost_level`` × the map's maximum;
5. updates the appearance model (papers/000 Eq. 4) from the region, guarded: only when the
   frame is not lost, the region's area lies within [1/``area_ratio``, ``area_ratio``] × the
   taught area and its mean P(object | colour) is at least ``min_support``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from brainprog.ads.saliency import ImageTerminals, StreamParams
from brainprog.errors import DataError
from brainprog.geometry import centre
from brainprog.programs.json_form import program_from_dict, program_to_dict
from brainprog.programs.run import integration_terminals, map_keys, visual_map, visual_map_tree
from brainprog.programs.trees import evaluate_tree, used_maps
from brainprog.records import check_header
from brainprog.safety import read_json_document, write_atomic
from brainprog.tracking.appearance import AppearanceModel, model_from_dict
from brainprog.tracking.detectors import Measurement
from brainprog.tracking.field import FieldParams, NeuralField

__all__ = [
    "COMBINATIONS",
    "FRAME_RESIZES",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "MAX_MODEL_BYTES",
    "Combination",
    "Gate",
    "GAZE_POINTS",
    "Localisation",
    "normalised",
    "energy",
    "TaughtModel",
    "model_from_document",
    "model_path",
    "load_model",
    "save_model",
    "box_offset",
    "Attention",
    "with_settings",
]

COMBINATIONS = {
    "bu": "the bottom-up program's |SM| alone",
    "td": "the appearance back-projection alone",
    "fixed": "k·SM_BU + (1 − k)·SM_TD, k fixed",
    "dynamic": "k·SM_BU + (1 − k)·SM_TD, k from the energy ratio (papers/003 §4.3)",
    "product": "SM_BU × SM_TD",
    "evolved": "the |SM| of the program evolved with the Iap terminal",
    "ensemble": "the mean of SM_TD, SM_BU and the Iap program's |SM|",
}
"""Every way of forming the map the object is sought in."""
_NEEDS = {
    "bu": ("bu",),
    "td": ("td",),
    "fixed": ("bu", "td"),
    "dynamic": ("bu", "td"),
    "product": ("bu", "td"),
    "evolved": ("evolved",),
    "ensemble": ("bu", "td", "evolved"),
}
FRAME_RESIZES = {
    "area": cv2.INTER_AREA,
    "linear": cv2.INTER_LINEAR,
}
"""How a frame is brought to the model's resolution: ``area`` (the default, what teaching does) or the
cheaper ``linear``, which gives other pixels (other maps) at a 4x downscale."""
MODEL_FORMAT = "brainprog-model"
MODEL_VERSION = 2
MAX_MODEL_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True)
class Combination:
    """How the maps are combined (see :data:`COMBINATIONS`).

    Attributes
    ----------
    mode : str
        A key of :data:`COMBINATIONS`.
    k : float
        ``fixed``: the weight of SM_BU; ``dynamic``: the initial k.
    concentration, alertness : float
        c and a of papers/003 §4.3 (``dynamic``).
    """

    mode: str = "ensemble"
    k: float = 0.5
    concentration: float = 0.5
    alertness: float = 0.5

    def __post_init__(self):
        if self.mode not in COMBINATIONS:
            raise ValueError(f"unknown combination {self.mode!r}; choose one of {', '.join(COMBINATIONS)}")
        if not 0.0 <= self.k <= 1.0:
            raise ValueError(f"k must lie in [0, 1], got {self.k}")
        if not (self.concentration > 0 and self.alertness > 0):
            raise ValueError("concentration and alertness must be > 0")

    @property
    def maps(self) -> tuple[str, ...]:
        """The maps this combination reads (``td``, ``bu``, ``evolved``)."""
        return _NEEDS[self.mode]


@dataclass(frozen=True)
class Gate:
    """The search window around the prediction: ``scale`` × the running box, at least ``min_side`` px a side."""

    enabled: bool = True
    scale: float = 1.5
    min_side: int = 48

    def __post_init__(self):
        if not (self.scale > 0 and self.min_side >= 1):
            raise ValueError("gate scale must be > 0 and min_side >= 1")


GAZE_POINTS = {
    "centroid": "the region's centroid",
    "peak": "the region's most salient place: the maximum inside it of the map averaged over a quarter of the box",
}
"""Where a taught tracker looks (its gaze point); its box is placed from the centroid either way."""


@dataclass(frozen=True)
class Localisation:
    """Region, lost test, size adaptation and update guard (see the module docstring)."""

    threshold: float = 0.5
    grow: float = 1.0
    sizing: str = "area"
    lost_level: float = 0.2
    size_rate: float = 0.5
    area_ratio: float = 3.0
    min_support: float = 0.5
    update: bool = True
    gaze: str = "centroid"

    def __post_init__(self):
        for name in ("threshold", "lost_level", "size_rate", "min_support"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {getattr(self, name)}")
        if not self.area_ratio >= 1.0:
            raise ValueError(f"area_ratio must be >= 1, got {self.area_ratio}")
        if self.sizing not in ("extent", "area"):
            raise ValueError(f"sizing must be 'extent' or 'area', got {self.sizing!r}")
        if self.gaze not in GAZE_POINTS:
            raise ValueError(f"gaze must be one of {', '.join(GAZE_POINTS)}, got {self.gaze!r}")
        if not 1.0 <= self.grow <= 4.0:
            raise ValueError(f"grow must lie in [1, 4], got {self.grow}")


def normalised(saliency: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """|SM| scaled to [0, 1] at ``shape`` (H, W); all zeros for a constant or non-finite map."""
    magnitude = np.abs(np.nan_to_num(saliency.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0))
    if magnitude.shape != shape:
        magnitude = cv2.resize(magnitude, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
    peak = float(magnitude.max())
    return magnitude / peak if peak > 0 else np.zeros(shape, np.float32)


def energy(values: np.ndarray, *, level: float = 0.5) -> float:
    """papers/003 §4.3 energy: the saliency of the salient points (≥ ``level`` × max) over their convex hull's area."""
    peak = float(values.max())
    if not peak > 0:
        return 0.0
    ys, xs = np.nonzero(values >= level * peak)
    if xs.size < 3:
        return float(values[ys, xs].sum())
    hull = cv2.convexHull(np.stack([xs, ys], axis=1).astype(np.int32))
    return float(values[ys, xs].sum()) / max(cv2.contourArea(hull), 1.0)


@dataclass
class TaughtModel:
    """What ``brainprog teach`` learns: appearance, programs and the settings to track with.

    Attributes
    ----------
    appearance : AppearanceModel
        The object's colour model, fitted on the teaching frames.
    programs : dict
        ``bu`` (evolved without ``Iap``) and ``evolved`` (with ``Iap``), each a Program or absent.
    params : StreamParams
        The ADS settings both programs were evolved with.
    resolution : (int, int)
        (width, height) the programs were evolved and the tracker works at.
    box_offsets : dict
        Per combination mode, the median (truth box centre − region centroid) on the teaching
        frames, in box units (absent modes: none): where the tracker's box sits.
    area : float
        The object's mean area on the teaching frames, in pixels at ``resolution``.
    combination, gate, localisation
        Default tracking settings (any can be overridden when tracking).
    meta : dict
        Free-form provenance (video, teaching frames, budget, seed, fitness).
    """

    appearance: AppearanceModel
    programs: dict
    params: StreamParams
    resolution: tuple[int, int]
    box_offsets: dict = field(default_factory=dict)
    area: float = 0.0
    combination: Combination = field(default_factory=Combination)
    gate: Gate = field(default_factory=Gate)
    localisation: Localisation = field(default_factory=Localisation)
    meta: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The versioned ``model.json`` document (programs and appearance embedded)."""
        return {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION,
            "resolution": list(self.resolution),
            "ads": self.params.as_dict(),
            "programs": {name: program_to_dict(p)["trees"] for name, p in self.programs.items()},
            "appearance": self.appearance.to_dict(),
            "box_offsets": {mode: [float(v) for v in value] for mode, value in self.box_offsets.items()},
            "area": float(self.area),
            "combination": asdict(self.combination),
            "gate": asdict(self.gate),
            "localisation": asdict(self.localisation),
            "meta": self.meta,
        }


_MODEL_KEYS = {
    "format",
    "version",
    "resolution",
    "ads",
    "programs",
    "appearance",
    "box_offsets",
    "area",
    "combination",
    "gate",
    "localisation",
    "meta",
}


def _settings(cls, value, name: str):
    if not isinstance(value, dict):
        raise ValueError(f"{name!r} must be a JSON object")
    known = set(cls.__dataclass_fields__)
    unknown = sorted(set(value) - known)
    if unknown:
        raise ValueError(f"{name}: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
    for key, item in value.items():
        default = cls.__dataclass_fields__[key].default
        if isinstance(default, bool) != isinstance(item, bool) or not isinstance(item, (int, float, str)):
            raise ValueError(f"{name}.{key}: bad value {item!r}")
        if isinstance(default, str) != isinstance(item, str):
            raise ValueError(f"{name}.{key}: bad value {item!r}")
    return cls(**value)


def _offsets(value, name: str) -> dict:
    """Offsets per combination mode from a model document; ValueError naming the problem."""
    if not isinstance(value, dict) or set(value) - set(COMBINATIONS):
        raise ValueError(f"{name!r} must map combination modes ({', '.join(COMBINATIONS)}) to [dx, dy]")
    for mode, offset in value.items():
        if not (
            isinstance(offset, list)
            and len(offset) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in offset)
        ):
            raise ValueError(f"{name}.{mode} must be two finite numbers, got {offset!r}")
    return {mode: (float(v[0]), float(v[1])) for mode, v in value.items()}


def model_from_document(data) -> TaughtModel:
    """A :class:`TaughtModel` from its ``model.json`` document; ValueError naming the problem.

    A version-1 document (its ``offsets`` aimed the point and the box at the mask centroid) loads
    with no box offsets: its box is centred on the region's centroid, its point is that centroid.
    """
    if isinstance(data, dict) and data.get("version") == 1 and "offsets" in data:
        data = {key: value for key, value in data.items() if key != "offsets"}
        data |= {"version": MODEL_VERSION, "box_offsets": {}}
    check_header(
        data,
        label="a model",
        what="a taught model",
        fmt=MODEL_FORMAT,
        version=MODEL_VERSION,
        keys=_MODEL_KEYS,
    )
    resolution = data["resolution"]
    if not (
        isinstance(resolution, list)
        and len(resolution) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) and 8 <= v <= 8192 for v in resolution)
    ):
        raise ValueError(f"'resolution' must be [width, height], each in [8, 8192], got {resolution!r}")
    programs = data["programs"]
    if not isinstance(programs, dict) or not programs or set(programs) - {"bu", "evolved"}:
        raise ValueError("'programs' must map 'bu' and/or 'evolved' to program trees")
    loaded = {}
    for name, trees in programs.items():
        try:
            loaded[name] = program_from_dict(
                {"format": "brainprog-program", "version": 1, "trees": trees, "ads": data["ads"]}
            )
        except ValueError as exc:
            raise ValueError(f"programs.{name}: {exc}") from None
    box_offsets = _offsets(data["box_offsets"], "box_offsets")
    area = data["area"]
    if isinstance(area, bool) or not isinstance(area, (int, float)) or not (math.isfinite(area) and area >= 0):
        raise ValueError(f"'area' must be a finite number >= 0, got {area!r}")
    if not isinstance(data["meta"], dict):
        raise ValueError("'meta' must be a JSON object")
    try:
        appearance = model_from_dict(data["appearance"])
    except ValueError as exc:
        raise ValueError(f"appearance: {exc}") from None
    combination = _settings(Combination, data["combination"], "combination")
    missing_programs = {"bu", "evolved"} & set(combination.maps) - set(loaded)
    if missing_programs:
        raise ValueError(f"combination {combination.mode!r} needs the {sorted(missing_programs)[0]!r} program")
    return TaughtModel(
        appearance=appearance,
        programs={name: value.program for name, value in loaded.items()},
        params=next(iter(loaded.values())).params,
        resolution=(resolution[0], resolution[1]),
        box_offsets=box_offsets,
        area=float(area),
        combination=combination,
        gate=_settings(Gate, data["gate"], "gate"),
        localisation=_settings(Localisation, data["localisation"], "localisation"),
        meta=data["meta"],
    )


def model_path(path: str | Path) -> Path:
    """``path`` itself, or ``path/model.json`` for a folder."""
    path = Path(path)
    return path / "model.json" if path.is_dir() else path


def load_model(path: str | Path) -> TaughtModel:
    """Read a taught model (a ``model.json`` or the folder holding it); one DataError line naming the file."""
    path = model_path(path)
    data = read_json_document(path, what="model file", error=DataError, limit=MAX_MODEL_BYTES)
    try:
        return model_from_document(data)
    except (ValueError, TypeError) as exc:
        raise DataError(f"{path}: {exc}") from None


def save_model(path: str | Path, model: TaughtModel) -> Path:
    """Write ``model.json`` (indented; the histograms one line each), atomically."""
    return write_atomic(path, json.dumps(model.to_dict(), indent=1) + "\n")


def box_offset(maps, boxes, *, gate: Gate, localisation: Localisation) -> tuple[float, float]:
    """The median over teaching frames of (box centre − region centroid) / box size (see the
    module docstring); ``(0, 0)`` when no frame gives a region.

    ``maps`` are the combined maps of the teaching frames, ``boxes`` their object boxes (truth or
    drawn) at the maps' size; each frame is searched in the gate around its box's centre.
    """
    offsets = []
    for values, box in zip(maps, boxes):
        size = (max(1.0, float(box[2])), max(1.0, float(box[3])))
        cx, cy = centre(box)
        half_w, half_h = gate.scale * size[0] / 2, gate.scale * size[1] / 2
        window = (
            max(0, int(cx - half_w)),
            max(0, int(cy - half_h)),
            min(values.shape[1], int(cx + half_w) + 1),
            min(values.shape[0], int(cy + half_h) + 1),
        )
        region, _ = _locate(values, size, window, localisation.threshold, localisation.grow)
        if region is None:
            continue
        ry, rx = np.nonzero(region)
        offsets.append(((cx - rx.mean()) / size[0], (cy - ry.mean()) / size[1]))
    if not offsets:
        return 0.0, 0.0
    median = np.median(np.asarray(offsets), axis=0)
    return float(median[0]), float(median[1])


def _peak(values: np.ndarray, region: np.ndarray, size: tuple[float, float]) -> tuple[float, float]:
    """(x, y) of the maximum inside ``region`` of ``values`` averaged over a quarter of the box ``size``."""
    kw, kh = max(1, int(round(size[0] / 4))), max(1, int(round(size[1] / 4)))
    smooth = np.where(region, cv2.blur(values, (kw, kh)), -np.inf)
    row, col = np.unravel_index(int(np.argmax(smooth)), smooth.shape)
    return float(col), float(row)


def _locate(values, size, window, threshold, grow):
    """(region mask, seed level): the box of ``size`` whose mean is largest with its centre in ``window``;
    the region is sought in that box enlarged ``grow`` times (so the running size can grow)."""
    height, width = values.shape
    kw, kh = max(1, int(round(size[0]))), max(1, int(round(size[1])))
    means = cv2.blur(values, (kw, kh), borderType=cv2.BORDER_CONSTANT)
    x0, y0, x1, y1 = (0, 0, width, height) if window is None else window
    sub = means[y0:y1, x0:x1]
    if sub.size == 0:
        return None, 0.0
    row, col = np.unravel_index(int(np.argmax(sub)), sub.shape)
    level = float(sub[row, col])
    px, py = x0 + col, y0 + row
    half_w, half_h = grow * size[0] / 2, grow * size[1] / 2
    bx0, bx1 = max(x0, int(px - half_w)), min(x1, int(px + half_w) + 1)
    by0, by1 = max(y0, int(py - half_h)), min(y1, int(py + half_h) + 1)
    patch = values[by0:by1, bx0:bx1]
    if patch.size == 0 or not patch.max() > 0:
        return None, level
    region = np.zeros((height, width), bool)
    region[by0:by1, bx0:bx1] = patch >= threshold * patch.max()
    return region, level


class Attention:
    """One tracking run of a :class:`TaughtModel` (it copies the appearance model and updates the copy).

    ``combination``, ``gate`` and ``localisation`` override the model's defaults; ``neural_field``
    (off by default) filters the combined map in time with a :class:`NeuralField`. Positions
    and boxes are in frame pixels; maps are at the model's resolution.

    Two opt-in levers make a frame cheaper and its result other than the default's: ``resize``, a
    key of :data:`FRAME_RESIZES` (default ``area``); ``frame_size``, the (width, height) of the frames
    when each arrives decoded at a reduced resolution (``read_rgb(..., reduction=4)``): positions,
    boxes and masks are then reported at ``frame_size``, and a frame already at the model's
    resolution is not resized at all. None (the default): each frame's own size.
    """

    def __init__(
        self,
        model: TaughtModel,
        *,
        combination: Combination | None = None,
        gate: Gate | None = None,
        localisation: Localisation | None = None,
        neural_field: FieldParams | None = None,
        resize: str = "area",
        frame_size: tuple[int, int] | None = None,
    ):
        if resize not in FRAME_RESIZES:
            raise ValueError(f"unknown frame resize {resize!r}; choose one of {', '.join(FRAME_RESIZES)}")
        self.model = model
        self.resize = resize
        self.frame_size = frame_size
        self.field = None if neural_field is None else NeuralField(neural_field)
        self.combination = combination or model.combination
        self.gate = gate or model.gate
        self.localisation = localisation or model.localisation
        missing = {"bu", "evolved"} & set(self.combination.maps) - set(model.programs)
        if missing:
            raise DataError(f"combination {self.combination.mode!r} needs the model's {sorted(missing)[0]!r} program")
        self.appearance = model.appearance.copy()
        self._programs = {name: model.programs[name] for name in ("bu", "evolved") if name in self.combination.maps}
        # the CMs each program's EFI reads, by visual-map key, and the tree making each distinct visual map
        self._keys = {name: map_keys(one, used_maps(one.tree("EFI"))) for name, one in self._programs.items()}
        self._visual_maps = {}
        for name, keys in self._keys.items():
            for cm, key in keys.items():
                self._visual_maps.setdefault(key, visual_map_tree(self._programs[name], cm))
        self._upsampling: dict = {}  # (model shape, frame shape) -> the nearest-neighbour rows and columns
        self.box_offset = model.box_offsets.get(self.combination.mode, (0.0, 0.0))
        self._k = self.combination.k
        self._size: tuple[float, float] | None = None  # running box (w, h) at the model's resolution
        self._density: float | None = None  # the region's share of the box on the first measured frame
        self._searching = True
        self.searched = False

    @property
    def k(self) -> float:
        """The current weight of SM_BU (``fixed``, ``dynamic``)."""
        return self._k

    def maps(self, small: np.ndarray, *, index: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The maps the combination reads, for an image at the model's resolution (``index``: its
        appearance bins, :meth:`~brainprog.tracking.appearance.AppearanceModel.quantised`, when known).

        Both programs read one set of colour terminals and one memo of CMs; the distinct visual maps
        they read go through the centre-surround as one stack (the numbers each gets alone). Only the
        saliency maps are made: no proto-object.
        """
        td = self.appearance.back_project(small, index=index)
        out = {"td": td} if "td" in self.combination.maps else {}
        if not self._programs:
            return out
        terminals = ImageTerminals(small, appearance=td)
        memo = {}
        if self._visual_maps:
            stack = np.stack([visual_map(tree, terminals) for tree in self._visual_maps.values()])
            memo = {(key, None): cm for key, cm in zip(self._visual_maps, self.model.params.conspicuity(stack))}
        for name, program in self._programs.items():
            environment = integration_terminals(program, terminals, self.model.params, keys=self._keys[name], memo=memo)
            out[name] = normalised(evaluate_tree(program.tree("EFI"), environment), small.shape[:2])
        return out

    def combine(self, maps: dict[str, np.ndarray]) -> np.ndarray:
        """The combined map (see :data:`COMBINATIONS`); ``dynamic`` advances k by one step."""
        mode = self.combination.mode
        if mode in ("bu", "td", "evolved"):
            return maps[mode]
        if mode == "product":
            return maps["bu"] * maps["td"]
        if mode == "ensemble":
            return (maps["td"] + maps["bu"] + maps["evolved"]) / np.float32(3)
        if mode == "dynamic":
            ratio = energy(maps["bu"]) / max(energy(maps["td"]), 1e-9)
            step = -self.combination.concentration * self._k + self.combination.alertness * ratio
            self._k = min(1.0, max(0.0, self._k + step))
        k = np.float32(self._k)
        return k * maps["bu"] + (np.float32(1) - k) * maps["td"]

    def start(self, box: tuple[float, float, float, float] | None, frame_size: tuple[int, int]) -> None:
        """Begin at ``box`` (frame pixels, e.g. the last taught box) or, with None, by searching the whole frame.

        ``frame_size`` is the frame's (width, height); :attr:`frame_size`, when set, takes its place."""
        frame_size = self.frame_size or frame_size
        if box is None:
            self._searching = True
            return
        sx, sy = self.model.resolution[0] / frame_size[0], self.model.resolution[1] / frame_size[1]
        self._size = (max(2.0, box[2] * sx), max(2.0, box[3] * sy))
        self._searching = False

    def _window(self, prediction, scale) -> tuple[int, int, int, int] | None:
        if not self.gate.enabled or self._searching or prediction is None:
            return None
        width, height = self.model.resolution
        half_w = max(self.gate.scale * self._size[0], self.gate.min_side * scale[0]) / 2
        half_h = max(self.gate.scale * self._size[1], self.gate.min_side * scale[1]) / 2
        cx, cy = (prediction[0] + 0.5) * scale[0] - 0.5, (prediction[1] + 0.5) * scale[1] - 0.5
        x0, x1 = max(0, int(cx - half_w)), min(width, int(cx + half_w) + 1)
        y0, y1 = max(0, int(cy - half_h)), min(height, int(cy + half_h) + 1)
        return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None

    def measure(self, rgb: np.ndarray, prediction: tuple[float, float] | None) -> Measurement | None:
        """Find the object in a frame near ``prediction`` (frame pixels); None when lost.

        Sets :attr:`searched` when the whole frame was searched (re-acquisition).
        """
        frame_w, frame_h = self.frame_size or (rgb.shape[1], rgb.shape[0])
        width, height = self.model.resolution
        scale = (width / frame_w, height / frame_h)
        small = (
            rgb
            if rgb.shape[:2] == (height, width)
            else cv2.resize(rgb, (width, height), interpolation=FRAME_RESIZES[self.resize])
        )
        index = self.appearance.quantised(small)
        maps = self.maps(small, index=index)
        values = self.combine(maps)
        if self.field is not None:
            values = self.field.filter(values, level=self.model.params.cm_level)
        if self._size is None:
            side = math.sqrt(max(self.model.area, 4.0))
            self._size = (side, side)
        window = self._window(prediction, scale)
        self.searched = window is None
        region, level = _locate(values, self._size, window, self.localisation.threshold, self.localisation.grow)
        peak = float(values.max())
        if region is None or not peak > 0 or level < self.localisation.lost_level * peak or region.sum() < 4:
            self._searching = True
            return None
        self._searching = False
        ys, xs = np.nonzero(region)
        rate = self.localisation.size_rate
        w, h = self._size
        if self.localisation.sizing == "area":
            density = float(region.sum()) / (w * h)
            self._density = density if self._density is None else self._density
            factor = min(max(math.sqrt(density / self._density), 0.8), 1.25)
            w, h = w * (1 + rate * (factor - 1)), h * (1 + rate * (factor - 1))
        else:
            extent = (float(xs.max() - xs.min() + 1), float(ys.max() - ys.min() + 1))
            w += rate * (min(max(extent[0], 0.8 * w), 1.25 * w) - w)
            h += rate * (min(max(extent[1], 0.8 * h), 1.25 * h) - h)
        self._size = (w, h)
        rx, ry = float(xs.mean()), float(ys.mean())
        self._learn(small, region, maps.get("td"), index)
        gx, gy = (rx, ry) if self.localisation.gaze == "centroid" else _peak(values, region, (w, h))
        position = ((gx + 0.5) / scale[0] - 0.5, (gy + 0.5) / scale[1] - 0.5)
        bx, by = rx + self.box_offset[0] * w, ry + self.box_offset[1] * h
        box_w, box_h = max(1, int(round(w / scale[0]))), max(1, int(round(h / scale[1])))
        # the box's centre x + (w - 1) / 2 lands on the frame pixel of (bx, by)
        box = (
            int(round((bx + 0.5) / scale[0] - 0.5 - (box_w - 1) / 2)),
            int(round((by + 0.5) / scale[1] - 0.5 - (box_h - 1) / 2)),
            box_w,
            box_h,
        )
        return Measurement(position, box, self._frame_mask(region, (ys, xs), (frame_h, frame_w)), level)

    def _frame_mask(self, region: np.ndarray, pixels, shape: tuple[int, int]) -> np.ndarray:
        """``region`` at the frame's (H, W) ``shape``, as ``cv2.resize`` with INTER_NEAREST makes it: only the
        rows and columns that map into the region's bounding box (of its ``pixels``, rows and columns) are read.
        """
        rows, cols = self._upsampling.get((region.shape, shape), (None, None))
        if rows is None:
            # OpenCV's nearest neighbour of destination pixel i: floor(i / scale), at most the last pixel
            rows, cols = (
                np.minimum(np.floor(np.arange(out) * (1.0 / (out / size))).astype(np.intp), size - 1)
                for out, size in zip(shape, region.shape)
            )
            self._upsampling[(region.shape, shape)] = rows, cols
        ys, xs = pixels
        y0, y1, x0, x1 = int(ys.min()), int(ys.max()) + 1, int(xs.min()), int(xs.max()) + 1
        r0, r1 = rows.searchsorted(y0), rows.searchsorted(y1)
        c0, c1 = cols.searchsorted(x0), cols.searchsorted(x1)
        mask = np.zeros(shape, bool)
        box = region[y0:y1, x0:x1]
        mask[r0:r1, c0:c1] = box.take(rows[r0:r1] - y0, axis=0).take(cols[c0:c1] - x0, axis=1)
        return mask

    def supported(self, small: np.ndarray, region: np.ndarray, td: np.ndarray | None = None) -> bool:
        """Whether ``region`` (of ``small``, a frame at the model's resolution) looks like the taught
        object: its area within ``area_ratio`` times the taught one and its mean P(object | colour)
        (``td``, else back-projected) at least ``min_support``."""
        settings = self.localisation
        area = float(region.sum())
        taught = max(self.model.area, 1.0)
        if not taught / settings.area_ratio <= area <= taught * settings.area_ratio:
            return False
        td = self.appearance.back_project(small) if td is None else td
        return float(td[region].mean()) >= settings.min_support

    def _learn(self, small: np.ndarray, region: np.ndarray, td: np.ndarray | None, index: np.ndarray) -> None:
        """The guarded online update (papers/000 Eq. 4) of the appearance model: only from a
        :meth:`supported` region (``index``: ``small``'s appearance bins)."""
        if self.localisation.update and self.supported(small, region, td):
            self.appearance.update(small, region, index=index)


def with_settings(
    model: TaughtModel,
    *,
    combination: str | None = None,
    gate: bool | None = None,
    update: bool | None = None,
    sizing: str | None = None,
    size_rate: float | None = None,
    gaze: str | None = None,
    resize: str | None = None,
) -> dict:
    """Keyword overrides for :class:`Attention` from CLI-style options (None keeps the model's;
    ``size_rate`` 0 keeps the start box's size; ``resize``: a key of :data:`FRAME_RESIZES`, None the default)."""
    out = {} if resize is None else {"resize": resize}
    localisation = model.localisation
    if combination is not None:
        out["combination"] = replace(model.combination, mode=combination)
    if gate is not None:
        out["gate"] = replace(model.gate, enabled=gate)
    if update is not None:
        localisation = replace(localisation, update=update)
    if sizing is not None:
        localisation = replace(localisation, sizing=sizing)
    if size_rate is not None:
        localisation = replace(localisation, size_rate=size_rate)
    if gaze is not None:
        localisation = replace(localisation, gaze=gaze)
    if localisation != model.localisation:
        out["localisation"] = localisation
    return out
