"""Which kind of results folder a path is, and its report written into an output folder.

The report writes only ``report.html``, ``report.md``, ``figures/*.png`` and copies of the
track's strip and video inside its output folder, and deletes nothing.
"""

from __future__ import annotations

from pathlib import Path

from brainprog.errors import DataError
from brainprog.safety import output_folder, refuse_links

__all__ = ["KINDS", "folder_kind", "write_report"]

KINDS = ("evolution", "model", "track", "bench")


def folder_kind(root: Path) -> str:
    """``evolution`` (experiment.json), ``model`` (model.json with a track's files), ``track``
    (summary.json and frames.csv) or ``bench`` (trackers.csv); a DataError naming ``root`` otherwise."""
    if not root.is_dir():
        raise DataError(f"{root}: no such folder")
    if (root / "experiment.json").is_file():
        return "evolution"
    if (root / "summary.json").is_file() and (root / "frames.csv").is_file():
        return "model" if (root / "model.json").is_file() else "track"
    if (root / "trackers.csv").is_file():
        return "bench"
    raise DataError(
        f"{root}: not a results folder (no experiment.json, no summary.json with frames.csv, no trackers.csv)"
    )


def write_report(root: str | Path, out: str | Path) -> tuple[str, Path, Path]:
    """Write the report of ``root`` into ``out``; return (kind, HTML page, Markdown twin)."""
    from brainprog.reports.evolution import evolution_page
    from brainprog.reports.tracks import bench_page, track_page

    root = Path(root)
    kind = folder_kind(root)
    out = output_folder(out)
    (out / "figures").mkdir(exist_ok=True)
    builders = {"evolution": evolution_page, "model": track_page, "track": track_page, "bench": bench_page}
    page = builders[kind](root, out)
    refuse_links(out)  # nothing planted while the page was built is written through
    return (kind, *page.write(out))
