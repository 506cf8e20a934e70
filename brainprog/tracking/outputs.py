"""Files of a tracked sequence: the per-frame CSV and the summary, written and read back.

Folders written by the first scorer (before the OTB / DAVIS / gaze conventions, no ``scorer``
key) keep loading: :func:`read_summary` and :func:`read_frames_csv` rename what that scorer
measured to the key of the same convention (its ``precision_20px`` and ``mean_center_error_px``
were gaze measures against the mask centroid, its success measures already OTB's box IoU) and
leave what it never measured (the OTB centre error, DAVIS F) undefined.
"""

from __future__ import annotations

import csv
import io
import json
import math
import numbers
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING

from brainprog.errors import DataError
from brainprog.records import check_complete_csv
from brainprog.safety import read_json_document, read_text, write_atomic
from brainprog.tracking.scoring import FrameScore
from brainprog.tracking.tables import TABLE_COLUMNS

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "CSV_COLUMNS",
    "FIRST_SCORER_COLUMNS",
    "FIRST_SCORER_KEYS",
    "write_frames_csv",
    "FIXATION_COLUMNS",
    "write_fixations_csv",
    "MAX_TABLE_BYTES",
    "TEXT_COLUMNS",
    "read_frames_csv",
    "NUMBER_KEYS",
    "LIST_KEYS",
    "NESTED_KEYS",
    "check_summary_numbers",
    "read_summary",
    "upgraded_summary",
    "REFERENCES_JSON",
    "read_references",
]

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
    """One row per frame (columns :data:`CSV_COLUMNS`; empty cell = undefined), written atomically."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(CSV_COLUMNS)
    for score in scores:
        row = {f.name: getattr(score, f.name) for f in fields(score)}
        for key in ("box", "truth_box"):
            box = row.pop(key)
            for part, value in zip("xywh", box if box is not None else (None,) * 4):
                row[f"{key}_{part}"] = value
        writer.writerow([_cell(row[column]) for column in CSV_COLUMNS])
    write_atomic(path, text.getvalue())


FIXATION_COLUMNS = ("frame", "order", "x", "y", "saliency", "p_fix", "inside")
"""The columns of ``fixations.csv``: one row per fixation (``inside`` empty without ground truth)."""


def write_fixations_csv(rows: Sequence[tuple], path: str | Path) -> None:
    """One row per fixation (columns :data:`FIXATION_COLUMNS`; ``inside`` 1, 0 or empty), written atomically."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(FIXATION_COLUMNS)
    writer.writerows(
        ["" if value is None else int(value) if isinstance(value, bool) else value for value in row] for row in rows
    )
    write_atomic(path, text.getvalue())


MAX_TABLE_BYTES = 256 * 2**20
"""Largest per-frame or bench table read (256 MB: about a million frames)."""
TEXT_COLUMNS = ("mode", "region")
"""The ``frames.csv`` columns that hold words; every other one holds numbers or nothing."""


def read_frames_csv(path: str | Path) -> pd.DataFrame:
    """The table of a ``frames.csv`` (empty cells as NaN; a first-scorer table's columns renamed and
    its missing measures NaN); a one-line DataError when it is unusable (cut short, a word where a
    number belongs, a column missing)."""
    import pandas as pd

    text = read_text(path, what="per-frame table", error=DataError, limit=MAX_TABLE_BYTES)
    check_complete_csv(text, path, what="per-frame table", error=DataError)
    try:
        table = pd.read_csv(io.StringIO(text))
    except ValueError as exc:
        raise DataError(f"{path}: cannot read the per-frame table ({exc.__class__.__name__})") from None
    if "center_error" in table.columns and "centroid_error" not in table.columns:
        table = table.rename(columns=FIRST_SCORER_COLUMNS)
        for column in ("otb_center_error", "davis_f", "region"):
            table[column] = math.nan
    missing = [c for c in CSV_COLUMNS if c not in table.columns]
    if missing:
        raise DataError(f"{path}: not a frames.csv of brainprog (no column {missing[0]!r})")
    for column in CSV_COLUMNS:
        if column in TEXT_COLUMNS:
            continue
        values = pd.to_numeric(table[column], errors="coerce")
        bad = values.isna() & table[column].notna()
        if bad.any():
            line = int(bad.to_numpy().argmax()) + 2
            raise DataError(f"{path}: line {line}, column {column!r}: {table[column][bad].iloc[0]!r} is not a number")
        table[column] = values
    return table


NUMBER_KEYS = (*TABLE_COLUMNS, "frames", "scored_frames", "first_estimate_frame")
"""Keys of a tracking summary that hold a number or nothing."""
LIST_KEYS = ("size", "otb_precision_curve", "otb_success_curve", "centroid_precision_curve")
"""Keys of a tracking summary that hold a list of numbers, or nothing."""
NESTED_KEYS = ("trajectory", "truth_trajectory", "line_fit", "truth_line_fit")
"""Keys of a tracking summary that hold an object of numbers and lists of numbers, or nothing."""


def _number(value) -> bool:
    return value is None or (isinstance(value, numbers.Real) and not isinstance(value, bool))


def _numbers(value) -> bool:
    """Whether ``value`` is a number (or None) or a list of such, at any depth."""
    return all(_numbers(item) for item in value) if isinstance(value, list) else _number(value)


def check_summary_numbers(summary: dict, path) -> None:
    """DataError naming ``path`` and the key of the first value of ``summary`` that should be numbers and is not."""
    checks = [(key, summary.get(key), _number) for key in NUMBER_KEYS]
    checks += [
        (key, summary.get(key), lambda v: v is None or (isinstance(v, list) and _numbers(v))) for key in LIST_KEYS
    ]
    for key in NESTED_KEYS:
        nested = summary.get(key)
        if nested is not None and not isinstance(nested, dict):
            raise DataError(f"{path}: {key} must be an object of numbers, got {type(nested).__name__}")
        checks += [(f"{key}.{name}", value, _numbers) for name, value in (nested or {}).items()]
    for key, value, check in checks:
        if not check(value):
            raise DataError(f"{path}: {key} must be numbers, got {json.dumps(value)[:40]}")


def read_summary(path: str | Path) -> dict:
    """A tracking ``summary.json`` (a first scorer's keys renamed, see the module docstring); a
    one-line DataError when it is unusable (not JSON, a word where numbers belong)."""
    summary = read_json_document(path, what="tracking summary", error=DataError)
    if not isinstance(summary, dict):
        raise DataError(f"{path}: not a tracking summary (a JSON object)")
    summary = summary if "scorer" in summary else upgraded_summary(summary)
    check_summary_numbers(summary, path)
    return summary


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
    found = {str(label): s if "scorer" in s else upgraded_summary(s) for label, s in found.items()}
    for summary in found.values():
        check_summary_numbers(summary, path)
    return found
