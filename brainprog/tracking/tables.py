"""Tracking tables: a readable summary of one run, and the per-sequence table of a bench."""

from __future__ import annotations

import csv
from pathlib import Path

TABLE_COLUMNS = (
    "precision_20px",
    "inside_rate",
    "success_rate",
    "success_auc",
    "mean_center_error_px",
    "mean_f",
    "davis_j",
    "lost_rate",
    "fps",
    "frames",
)
"""Summary keys reported by ``bench-trackers``, in table order."""
BENCH_RUNS = "runs"
"""The folder of a bench's per-sequence summaries: ``runs/<sequence>/<tracker>/summary.json``."""


def fmt(value, digits: int = 3) -> str:
    if value is None:
        return "–"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}f}"


def format_summary(summary: dict) -> str:
    """A short, readable summary of one tracking run."""
    who = summary["tracker"] + (f" (program {summary['program']})" if summary.get("program") else "")
    head = (
        f"{summary['sequence']} · {who}: {summary['frames']} frames "
        f"({summary['scored_frames']} scored, {summary['skipped']} skipped), "
        f"{fmt(summary['fps'], 1)} fps"
    )
    body = (
        f"  precision@20px {fmt(summary['precision_20px'])}  "
        f"inside {fmt(summary['inside_rate'])}  "
        f"success {fmt(summary['success_rate'])} (AUC {fmt(summary['success_auc'])})  "
        f"mean error {fmt(summary['mean_center_error_px'], 1)} px  "
        f"mean F {fmt(summary['mean_f'])}  J {fmt(summary['davis_j'])}  "
        f"lost {summary['lost_frames']}"
    )
    return head + "\n" + body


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
            fmt(row[key], 0 if key == "frames" else (1 if key in ("fps", "mean_center_error_px") else 3))
            for key in TABLE_COLUMNS
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
