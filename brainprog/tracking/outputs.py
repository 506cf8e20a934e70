"""Files of a tracked sequence: the per-frame CSV and the summary, written and read back.

Folders written by the first scorer (before the OTB / DAVIS / gaze conventions, no ``scorer``
key) keep loading: :func:`read_summary` and :func:`read_frames_csv` rename what that scorer
measured to the key of the same convention (its ``precision_20px`` and ``mean_center_error_px``
were gaze measures against the mask centroid, its success measures already OTB's box IoU) and
leave what it never measured (the OTB centre error, DAVIS F) undefined.
"""

from __future__ import annotations

import csv
import json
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
    "centroid_error",
    "inside",
    "otb_center_error",
    "iou",
    "davis_j",
    "davis_f",
    "f",
    "precision",
    "recall",
    "tp_pct",
    "fp_pct",
    "fn_pct",
    "lost",
    "mode",
    "seconds",
    "region",
)
FIRST_SCORER_COLUMNS = {"center_error": "centroid_error", "j": "davis_j"}
"""``frames.csv`` columns of the first scorer, by their name today."""
FIRST_SCORER_KEYS = {
    "precision_20px": "centroid_precision_20px",
    "precision_curve": "centroid_precision_curve",
    "mean_center_error_px": "centroid_error_px",
    "success_rate": "otb_success_rate",
    "success_auc": "otb_success_auc",
    "success_curve": "otb_success_curve",
    "mean_iou": "otb_mean_iou",
}
"""``summary.json`` keys of the first scorer, by their name today."""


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
    """The table of a ``frames.csv`` (empty cells as NaN; a first-scorer table's columns renamed and
    its missing measures NaN); a one-line DataError when it is unusable."""
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise DataError(f"{path}: cannot read the per-frame table ({exc.__class__.__name__})") from None
    if "center_error" in table.columns and "centroid_error" not in table.columns:
        table = table.rename(columns=FIRST_SCORER_COLUMNS)
        for column in ("otb_center_error", "davis_f", "region"):
            table[column] = math.nan
    missing = [c for c in CSV_COLUMNS if c not in table.columns]
    if missing:
        raise DataError(f"{path}: not a frames.csv of brainprog (no column {missing[0]!r})")
    return table


def read_summary(path: str | Path) -> dict:
    """A tracking ``summary.json`` (a first scorer's keys renamed, see the module docstring); a
    one-line DataError when it is unusable."""
    try:
        summary = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DataError(f"{path}: cannot read the tracking summary ({exc.__class__.__name__})") from None
    if not isinstance(summary, dict):
        raise DataError(f"{path}: not a tracking summary (a JSON object)")
    return summary if "scorer" in summary else upgraded_summary(summary)


def upgraded_summary(summary: dict) -> dict:
    """A first scorer's summary under today's keys (unmeasured conventions None)."""
    out = {FIRST_SCORER_KEYS.get(key, key): value for key, value in summary.items()}
    for key in ("otb_precision_20px", "otb_precision_curve", "otb_center_error_px", "davis_f", "davis_jf"):
        out.setdefault(key, None)
    out["scorer"] = "first (gaze against the mask centroid; no OTB centre error, no DAVIS F)"
    return out


REFERENCES_JSON = "references.json"
"""The summaries of the references a taught tracker was compared with, by label (``brainprog teach``)."""


def read_references(path: str | Path) -> dict[str, dict]:
    """The reference summaries of a ``references.json`` by label (each read as :func:`read_summary`
    reads one); a one-line DataError when the file is unusable."""
    try:
        found = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DataError(f"{path}: cannot read the reference summaries ({exc.__class__.__name__})") from None
    if not isinstance(found, dict) or not all(isinstance(v, dict) for v in found.values()):
        raise DataError(f"{path}: not a set of reference summaries (a JSON object of objects)")
    return {str(label): s if "scorer" in s else upgraded_summary(s) for label, s in found.items()}
