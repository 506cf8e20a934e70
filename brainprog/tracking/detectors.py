"""Detectors: anything with ``detect(rgb) -> Detection``, by name (``itti``), weights file or program file.

A :class:`Detector` is the concept (the protocol the trackers need); :class:`ADSDetector`
runs an artificial dorsal stream (an evolved program, a committee of programs, Itti-Koch or
the top-down weighted Itti-Koch of ``itti-topdown:FILE``) as one. A detection is
measured in frame coordinates by :func:`measure_detection`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from brainprog.ads.itti import itti_detect
from brainprog.ads.saliency import Detection, StreamParams, is_resolution
from brainprog.ads.topdown import SPEC_PREFIX, TopDownWeights, load_weights
from brainprog.allocator import keep_freed_memory
from brainprog.errors import ProgramError
from brainprog.paths import BUILTIN_PROGRAMS, builtin_program
from brainprog.programs.committee import Committee
from brainprog.programs.files import RUN_PROGRAM, Loaded, load_program_file
from brainprog.programs.run import detect
from brainprog.programs.trees import Program

__all__ = [
    "Detector",
    "ADSDetector",
    "PROGRAM_RESOLUTION",
    "load_program_source",
    "resolve_detector",
    "Measurement",
    "measure",
    "measure_detection",
    "load_detectors",
]


class Detector(Protocol):
    """Anything with ``detect(rgb) -> Detection`` (rgb: H x W x 3 uint8; the proto-object and
    peak in frame pixels, the saliency map at any size)."""

    def detect(self, rgb: np.ndarray) -> Detection: ...


class ADSDetector:
    """Runs an ADS instance on frames, optionally at a fixed evaluation resolution.

    ``resolution`` is (width, height) or None for the frame's own size; the proto-object
    and peak are always returned in frame coordinates. ``all_maps`` also computes the
    conspicuity maps the EFI does not read (for display; of a committee, each member's share).
    Without a ``program`` or ``committee`` it runs Itti-Koch, weighted by ``topdown`` when given.
    """

    def __init__(
        self,
        name: str,
        *,
        program: Program | None = None,
        params: StreamParams = StreamParams(),
        resolution: tuple[int, int] | None = None,
        all_maps: bool = False,
        topdown: TopDownWeights | None = None,
        committee: Committee | None = None,
    ):
        self.name = name
        self.program = program
        self.topdown = topdown
        self.committee = committee
        self.params = params
        self.resolution = resolution
        self.all_maps = all_maps
        keep_freed_memory()  # every frame makes and drops the stream's arrays

    def _run(self, rgb: np.ndarray) -> Detection:
        if self.topdown is not None:
            return self.topdown.detect(rgb)
        if self.committee is not None:
            return self.committee.detect(rgb, all_maps=self.all_maps)
        if self.program is None:
            return itti_detect(rgb, self.params)
        return detect(self.program, rgb, self.params, all_maps=self.all_maps)

    def detect(self, rgb: np.ndarray) -> Detection:
        """Saliency map and proto-object of one HxWx3 uint8 RGB frame."""
        return self.to_frame(self.detect_at_resolution(rgb), (rgb.shape[1], rgb.shape[0]))

    def detect_at_resolution(self, rgb: np.ndarray) -> Detection:
        """The detection at the evaluation resolution (the frame resized to it first), before :meth:`to_frame`."""
        height, width = rgb.shape[:2]
        if self.resolution is None or self.resolution == (width, height):
            return self._run(rgb)
        return self._run(cv2.resize(rgb, self.resolution, interpolation=cv2.INTER_AREA))

    def to_frame(self, found: Detection, size: tuple[int, int]) -> Detection:
        """``found`` (at the evaluation resolution) with its proto-object and peak in a frame of ``size`` (w, h)."""
        width, height = size
        if found.proto_object.shape == (height, width):
            return found
        mask = cv2.resize(found.proto_object.astype(np.uint8), (width, height), interpolation=cv2.INTER_NEAREST).astype(
            bool
        )
        sx, sy = width / found.proto_object.shape[1], height / found.proto_object.shape[0]
        peak = (min(int(found.peak[0] * sx), width - 1), min(int(found.peak[1] * sy), height - 1))
        return replace(found, proto_object=mask, peak=peak)


PROGRAM_RESOLUTION = "program"
"""``resolve_detector(resolution=...)`` default: the resolution the program was evolved at."""


def load_program_source(source: str | Path) -> Loaded:
    """The program (or committee) of a built-in name (``table7``), a program file, or a run folder (its best.json)."""
    if str(source) in BUILTIN_PROGRAMS:
        source = builtin_program(str(source))
    source = Path(source)
    if source.is_dir():
        if not (source / RUN_PROGRAM).is_file():
            raise ProgramError(f"{source}: a folder without {RUN_PROGRAM}, not a run folder")
        source = source / RUN_PROGRAM
    return load_program_file(source)


def resolve_detector(
    spec: str,
    *,
    resolution: tuple[int, int] | None | str = PROGRAM_RESOLUTION,
    params: StreamParams | None = None,
    all_maps: bool = False,
) -> ADSDetector:
    """``"itti"`` for the Itti-Koch baseline, ``"itti-topdown:FILE"`` for a top-down weights file
    (``brainprog fit-baseline``), or the path of a program or committee file (.json or .txt) or run folder.

    ``resolution`` is (width, height), None for each frame's own size, or the default
    ``"program"``: the evaluation resolution recorded in the program or weights file
    (``meta.resolution``, ``resolution``), else the frame's own size.
    """
    if spec.startswith(SPEC_PREFIX):
        path = Path(spec.removeprefix(SPEC_PREFIX))
        topdown = load_weights(path)
        if resolution == PROGRAM_RESOLUTION:
            resolution = topdown.resolution
        return ADSDetector(
            f"{topdown.method}:{path.stem}", params=topdown.params, resolution=resolution, topdown=topdown
        )
    if spec == "itti":
        native = resolution == PROGRAM_RESOLUTION or resolution is None
        return ADSDetector("itti", params=params or StreamParams(), resolution=None if native else resolution)
    loaded = load_program_source(spec)
    committee = loaded if isinstance(loaded, Committee) else None
    if committee is None and loaded.program.reads_appearance:
        raise ProgramError(
            f"{spec}: the program reads Iap, a taught appearance model's map; run its model (track --model DIR)"
        )
    if resolution == PROGRAM_RESOLUTION:
        recorded = loaded.meta.get("resolution")
        resolution = tuple(recorded) if is_resolution(recorded) else None
    return ADSDetector(
        spec if spec in BUILTIN_PROGRAMS else Path(spec).stem,
        program=None if committee else loaded.program,
        committee=committee,
        params=params or loaded.params,
        resolution=resolution,
        all_maps=all_maps,
    )


@dataclass(frozen=True)
class Measurement:
    """A proto-object measured in frame coordinates, with its saliency support."""

    position: tuple[float, float]
    box: tuple[int, int, int, int]
    mask: np.ndarray
    support: float
    peak: tuple[float, float] | None = None
    """The saliency maximum the proto-object was spread from (frame pixels); None when not known."""

    @property
    def diagonal(self) -> float:
        return math.hypot(self.box[2], self.box[3])


def measure(mask: np.ndarray, support: float, peak: tuple[float, float] | None = None) -> Measurement | None:
    """Centroid (papers/001 Eq. 9) and bounding box of a proto-object (``peak`` kept with them); None if empty
    or unsupported."""
    if not (math.isfinite(support) and support > 0.0):
        return None
    mask8 = mask.view(np.uint8) if mask.dtype == np.bool_ else (mask > 0).astype(np.uint8)
    moments = cv2.moments(mask8, binaryImage=True)
    if moments["m00"] <= 0:
        return None
    position = (moments["m10"] / moments["m00"], moments["m01"] / moments["m00"])
    return Measurement(
        position,
        tuple(int(v) for v in cv2.boundingRect(mask8)),
        mask.astype(bool, copy=False),
        float(support),
        None if peak is None else (float(peak[0]), float(peak[1])),
    )


def measure_detection(detection: Detection, proto_object: np.ndarray | None = None) -> Measurement | None:
    """Measure ``detection`` (its proto-object and peak, or ``proto_object`` if given, then without the peak,
    whose coordinates may differ); None if degenerate."""
    if detection.degenerate:
        return None
    if proto_object is None:
        return measure(detection.proto_object, float(detection.peak_value), detection.peak)
    return measure(proto_object, float(detection.peak_value))


def load_detectors(
    program: str, resolution: tuple[int, int] | None = None, *, params: StreamParams | None = None
) -> tuple[ADSDetector, ADSDetector | None]:
    """The frame detector (at ``resolution``, default the program's; ``params``, default the program's) and,
    when that is not the frame's own size, a native-size one for search windows."""
    detector = resolve_detector(program, resolution=resolution or PROGRAM_RESOLUTION, params=params)
    native = None if detector.resolution is None else resolve_detector(program, resolution=None, params=params)
    return detector, native
