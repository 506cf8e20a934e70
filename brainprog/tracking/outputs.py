"""Files of a tracked sequence: the per-frame CSV and the summary JSON."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path

from brainprog.tracking.scoring import FrameScore

CSV_COLUMNS = (
    "index",
    "scored",
    "x",
    "y",
    "box_x",
    "box_y",
    "box_w",
    "box_h",
    "truth_x",
    "truth_y",
    "truth_box_x",
    "truth_box_y",
    "truth_box_w",
    "truth_box_h",
    "center_error",
    "inside",
    "iou",
    "f",
    "precision",
    "recall",
    "tp_pct",
    "fp_pct",
    "fn_pct",
    "j",
    "lost",
    "mode",
    "seconds",
)


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def write_frames_csv(scores: Sequence[FrameScore], path: str | Path) -> None:
    """One row per frame (columns :data:`CSV_COLUMNS`; empty cell = undefined)."""
    with Path(path).open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        for score in scores:
            row = {f.name: getattr(score, f.name) for f in fields(score)}
            for key in ("box", "truth_box"):
                box = row.pop(key)
                for part, value in zip("xywh", box if box is not None else (None,) * 4):
                    row[f"{key}_{part}"] = value
            writer.writerow([_cell(row[column]) for column in CSV_COLUMNS])


def write_json(summary: dict, path: str | Path) -> None:
    """Write a summary as JSON (NaN becomes null)."""

    def clean(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value

    Path(path).write_text(json.dumps(clean(summary), indent=2) + "\n")
