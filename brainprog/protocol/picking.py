"""Picking a program for a frame budget: the most accurate member of a results folder's Pareto fronts
that runs at the wanted frames per second when measured on this machine.

Members are measured in order of accuracy (test F of the cross-validation runs; training F of the
final runs trained on every item, which are preferred when present, as for the handed-on program)
until one meets the budget, so a pick measures few programs. Each is timed as ``detect`` runs it on
real images of the experiment's data at the wanted resolution (the frame already at that size). A
committee of runs (``protocol.committee``) is a member like the others, at its predicted cost (the
sum of its members'), timed as ``detect`` runs all its members and their combination.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from brainprog.datasets.images import ImageSet
from brainprog.evolution.costs import measure_committee_ms, measure_ms
from brainprog.programs.committee import Committee
from brainprog.programs.files import load_program_file
from brainprog.protocol.config import config_from_dict
from brainprog.protocol.experiment import config_dataset
from brainprog.protocol.results import FINAL, ResultsFolder
from brainprog.records import read_json

__all__ = ["MEASURE_IMAGES", "MEASURE_REPEATS", "measurement_images", "evolution_resolution", "pick"]

MEASURE_IMAGES = 6
"""Images, spread over the data, each member is timed on."""
MEASURE_REPEATS = 3
"""Timings per image; the median is kept."""


def measurement_images(folder: ResultsFolder, resolution: tuple[int, int], images: Path | None = None) -> list:
    """:data:`MEASURE_IMAGES` RGB images of ``images`` (an image set) or of the experiment's data, at ``resolution``."""
    if images is None:
        found = config_dataset(config_from_dict(read_json(folder.experiment_json, what="experiment record")["config"]))
    else:
        found = ImageSet.open(images)
    picked = np.linspace(0, len(found) - 1, min(MEASURE_IMAGES, len(found))).astype(int)
    rgb, _ = found.subset([found.stems[i] for i in picked]).load_all(resolution=resolution)
    return rgb


def evolution_resolution(folder: ResultsFolder) -> tuple[int, int]:
    """The resolution an experiment evolved at (``data.resolution`` of its record)."""
    config = read_json(folder.experiment_json, what="experiment record")["config"]
    return tuple(config_from_dict(config).data.resolution)


def pick(root: Path, *, fps: float, resolution: tuple[int, int] | None = None, images: Path | None = None) -> dict:
    """The most accurate front member of the results folder ``root`` that reaches ``fps`` at ``resolution``
    (default: the evolution's) on this machine, with every member measured on the way.

    Returns a record: ``picked`` (a row, or None when no member is fast enough), ``measured`` (the rows
    timed, most accurate first; ``predicted_ms`` is the cost model's, at the evolution's resolution), the budget
    and the resolutions.
    """
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"--fps must be a positive number, got {fps}")
    folder = ResultsFolder(root)
    evolved_at = evolution_resolution(folder)  # a folder without an experiment record is refused first
    table = folder.front_table()
    final = table["fold"].astype(str) == FINAL
    by = "train_f" if final.any() else "test_f"
    table = table[final] if final.any() else table
    table = table.sort_values([by, "predicted_ms"], ascending=[False, True], kind="stable")
    resolution = tuple(resolution or evolved_at)
    frames = measurement_images(folder, resolution, images)
    budget_ms = 1000.0 / fps
    measured, picked = [], None
    for row in table.to_dict("records"):
        loaded = load_program_file(folder.root / row["program"])
        if isinstance(loaded, Committee):
            ms = measure_committee_ms(loaded, frames, repeats=MEASURE_REPEATS)
        else:
            ms = measure_ms(loaded.program, frames, loaded.params, repeats=MEASURE_REPEATS)
        entry = {k: _plain(v) for k, v in row.items()} | {"measured_ms": round(ms, 3), "fps": round(1000.0 / ms, 1)}
        measured.append(entry)
        if ms <= budget_ms:
            picked = entry
            break
    return {
        "results": str(root),
        "fps": fps,
        "budget_ms": round(budget_ms, 3),
        "resolution": list(resolution),
        "evolution_resolution": list(evolved_at),
        "ranked_by": by,
        "images": len(frames),
        "picked": picked,
        "measured": measured,
    }


def _plain(value):
    """A table cell as plain JSON (numpy scalars as Python ones, NaN as None)."""
    if isinstance(value, float | np.floating):
        return None if math.isnan(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    return json.loads(json.dumps(value))
