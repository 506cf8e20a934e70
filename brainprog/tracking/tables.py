"""Tracking tables: a readable summary of one run, and the per-sequence table of a bench."""

from __future__ import annotations

import csv
from pathlib import Path

__all__ = [
    "TABLE_COLUMNS",
    "COLUMN_LABELS",
    "OFFSET_KEYS",
    "PIXEL_COLUMNS",
    "BENCH_RUNS",
    "fmt",
    "format_summary",
    "looks_at_frames",
    "reference_line",
    "write_table_csv",
    "mean_row",
    "markdown_table",
    "HEADLINE_COLUMNS",
]

TABLE_COLUMNS = (
    "otb_precision_20px",
    "otb_success_auc",
    "otb_success_rate",
    "otb_center_error_px",
    "davis_j",
    "davis_f",
    "inside_rate",
    "centroid_precision_20px",
    "centroid_error_px",
    "mean_f",
    "lost_rate",
    "fps",
    "frames",
)
"""Summary keys of every tracker table (``bench-trackers``, ``compare``, ``teach``), in order: the
OTB box measures, DAVIS J and F, the gaze measures, papers/001's F, losses and speed."""
COLUMN_LABELS = {
    "otb_precision_20px": "OTB P@20px",
    "otb_success_auc": "OTB AUC",
    "otb_success_rate": "OTB IoU>0.5",
    "otb_center_error_px": "OTB err px",
    "davis_j": "DAVIS J",
    "davis_f": "DAVIS F",
    "inside_rate": "gaze inside",
    "centroid_precision_20px": "gaze P@20px",
    "centroid_error_px": "gaze err px",
    "mean_f": "F (p. 001)",
    "lost_rate": "lost",
    "fps": "fps",
    "frames": "frames",
    "inside_rate_offset": "+offset gaze inside",
    "centroid_precision_20px_offset": "+offset gaze P@20px",
    "lost_frames": "lost frames",
}
"""Short headers of the summary keys in tables a reader sees (the CSV keeps the keys)."""
OFFSET_KEYS = ("gaze_offset", "inside_rate_offset", "centroid_precision_20px_offset")
"""The gaze measures with a teaching-frame offset (:func:`brainprog.tracking.scoring.evaluate`)."""
HEADLINE_COLUMNS = (
    "otb_precision_20px",
    "otb_success_auc",
    "davis_j",
    "davis_f",
    "inside_rate",
    "centroid_precision_20px",
    *OFFSET_KEYS[1:],
    "lost_frames",
    "fps",
)
"""The measures :func:`reference_line` prints for each tracker of a comparison, in its order: every
convention's headline number, the gaze measures with the teaching offset where there is one."""
PIXEL_COLUMNS = ("otb_center_error_px", "centroid_error_px", "fps")
"""Columns printed with one decimal."""
BENCH_RUNS = "runs"
"""The folder of a bench's per-sequence summaries: ``runs/<sequence>/<tracker>/summary.json``."""


def fmt(value, digits: int = 3) -> str:
    if value is None:
        return "–"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}f}"


def format_summary(summary: dict) -> str:
    """A short, readable summary of one tracking run, one line per convention."""
    who = summary["tracker"] + (f" (program {summary['program']})" if summary.get("program") else "")
    head = (
        f"{summary['sequence']} · {who}: {summary['frames']} frames "
        f"({summary['scored_frames']} scored, {summary['skipped']} skipped), "
        f"{fmt(summary['fps'], 1)} fps, lost {summary['lost_frames']}"
    )
    lines = [
        head,
        f"  OTB box    precision@20px {fmt(summary['otb_precision_20px'])}  success AUC "
        f"{fmt(summary['otb_success_auc'])}  success@0.5 {fmt(summary['otb_success_rate'])}  "
        f"centre error {fmt(summary['otb_center_error_px'], 1)} px",
        f"  DAVIS      J {fmt(summary['davis_j'])}  F {fmt(summary['davis_f'])}  "
        f"(region: the tracker's {summary.get('davis_region', 'mask')})",
        f"  gaze       inside {fmt(summary['inside_rate'])}  centroid precision@20px "
        f"{fmt(summary['centroid_precision_20px'])}  centroid error {fmt(summary['centroid_error_px'], 1)} px",
    ]
    return "\n".join(lines)


def looks_at_frames(summary: dict) -> bool:
    """False for the floors and oracles, which answer without looking at the frame (their fps says nothing)."""
    return not set(summary.get("modes") or {}) <= {"fixed", "oracle", "lost"}


def reference_line(label: str, summary: dict, *, width: int = 30) -> str:
    """One row of a comparison printed in a terminal: the :data:`HEADLINE_COLUMNS`."""
    offset = ""
    if "inside_rate_offset" in summary:
        offset = (
            f"  | +offset inside {fmt(summary['inside_rate_offset'])}"
            f" P@20 {fmt(summary['centroid_precision_20px_offset'])}"
        )
    fps = fmt(summary["fps"], 1) if looks_at_frames(summary) else "–"
    return (
        f"    {label:{width}s} OTB P@20 {fmt(summary['otb_precision_20px'])} AUC {fmt(summary['otb_success_auc'])}"
        f"  J {fmt(summary['davis_j'])} F {fmt(summary['davis_f'])}"
        f"  inside {fmt(summary['inside_rate'])} centroid P@20 {fmt(summary['centroid_precision_20px'])}"
        f"{offset}  lost {summary['lost_frames']}  fps {fps}"
    )


def write_table_csv(path: Path, rows: list[dict]) -> None:
    """Rows of (sequence, tracker, TABLE_COLUMNS...) as CSV, None as an empty cell."""
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=("sequence", "tracker") + TABLE_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})


def mean_row(name: str, rows: list[dict]) -> dict:
    """The 'mean' row of one tracker over its per-sequence rows (None-valued cells skipped)."""
    mean = {"sequence": "mean", "tracker": name}
    for key in TABLE_COLUMNS:
        values = [r[key] for r in rows if r[key] is not None]
        mean[key] = sum(values) / len(values) if values else None
    return mean


def markdown_table(rows: list[dict]) -> str:
    """Rows of (sequence, tracker, TABLE_COLUMNS...) as a Markdown table."""
    header = ("sequence", "tracker") + TABLE_COLUMNS
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [row["sequence"], row["tracker"]] + [
            fmt(row[key], 0 if key == "frames" else (1 if key in PIXEL_COLUMNS else 3)) for key in TABLE_COLUMNS
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
