"""Files of a tracked sequence: the per-frame CSV, written and read back (the summary JSON is
:func:`brainprog.records.write_json`)."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path

import pandas as pd

from brainprog.errors import DataError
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


def read_frames_csv(path: str | Path) -> pd.DataFrame:
    """The table of a ``frames.csv`` (empty cells as NaN); a one-line DataError when it is unusable."""
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise DataError(f"{path}: cannot read the per-frame table ({exc.__class__.__name__})") from None
    missing = [c for c in CSV_COLUMNS if c not in table.columns]
    if missing:
        raise DataError(f"{path}: not a frames.csv of brainprog (no column {missing[0]!r})")
    return table
