"""Detectors: anything with ``detect(rgb) -> Detection``, by name (``itti``) or program file."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from brainprog.ads.itti import itti_detect
from brainprog.ads.saliency import Detection, StreamParams, detect
from brainprog.programs.files import is_resolution, load_program_file
from brainprog.programs.trees import Program


class Detector:
    """Runs an ADS instance on frames, optionally at a fixed evaluation resolution.

    ``resolution`` is (width, height) or None for the frame's own size; the proto-object
    and peak are always returned in frame coordinates. ``all_maps`` also computes the
    conspicuity maps the EFI does not read (for display).
    """

    def __init__(
        self,
        name: str,
        *,
        program: Program | None = None,
        params: StreamParams = StreamParams(),
        resolution: tuple[int, int] | None = None,
        all_maps: bool = False,
    ):
        self.name = name
        self.program = program
        self.params = params
        self.resolution = resolution
        self.all_maps = all_maps

    def _run(self, rgb: np.ndarray) -> Detection:
        if self.program is None:
            return itti_detect(rgb, self.params)
        return detect(self.program, rgb, self.params, all_maps=self.all_maps)

    def detect(self, rgb: np.ndarray) -> Detection:
        """Saliency map and proto-object of one HxWx3 uint8 RGB frame."""
        height, width = rgb.shape[:2]
        if self.resolution is None or self.resolution == (width, height):
            return self._run(rgb)
        small = cv2.resize(rgb, self.resolution, interpolation=cv2.INTER_AREA)
        found = self._run(small)
        mask = cv2.resize(found.proto_object.astype(np.uint8), (width, height), interpolation=cv2.INTER_NEAREST).astype(
            bool
        )
        sx, sy = width / self.resolution[0], height / self.resolution[1]
        peak = (min(int(found.peak[0] * sx), width - 1), min(int(found.peak[1] * sy), height - 1))
        return replace(found, proto_object=mask, peak=peak)


PROGRAM_RESOLUTION = "program"
"""``resolve_detector(resolution=...)`` default: the resolution the program was evolved at."""


def resolve_detector(
    spec: str,
    *,
    resolution: tuple[int, int] | None | str = PROGRAM_RESOLUTION,
    params: StreamParams | None = None,
    all_maps: bool = False,
) -> Detector:
    """``"itti"`` for the Itti-Koch baseline, or the path of a program file (.json or .txt).

    ``resolution`` is (width, height), None for each frame's own size, or the default
    ``"program"``: the evaluation resolution recorded in the program file (``meta.resolution``),
    else the frame's own size.
    """
    if spec == "itti":
        native = resolution == PROGRAM_RESOLUTION or resolution is None
        return Detector("itti", params=params or StreamParams(), resolution=None if native else resolution)
    loaded = load_program_file(Path(spec))
    if resolution == PROGRAM_RESOLUTION:
        recorded = loaded.meta.get("resolution")
        resolution = tuple(recorded) if is_resolution(recorded) else None
    return Detector(
        Path(spec).stem,
        program=loaded.program,
        params=params or loaded.params,
        resolution=resolution,
        all_maps=all_maps,
    )
