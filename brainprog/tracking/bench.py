"""Every tracker on every sequence of a folder, in one table: what ``brainprog bench-trackers`` writes.

Layout::

    OUT/trackers.csv                       one row per sequence and tracker
    OUT/trackers_summary.csv               each tracker's means over the sequences
    OUT/trackers.md                        both tables, with the settings
    OUT/runs/SEQUENCE/TRACKER/summary.json each run's summary (its curves, for ``brainprog report``)
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

from brainprog.datasets.videos import VideoSource
from brainprog.records import write_json
from brainprog.safety import plain_name, write_atomic
from brainprog.tracking.detectors import Detector
from brainprog.tracking.field import FieldParams
from brainprog.tracking.references import reference_trackers
from brainprog.tracking.scoring import evaluate
from brainprog.tracking.tables import (
    BENCH_RUNS,
    TABLE_COLUMNS,
    looks_at_frames,
    markdown_table,
    mean_row,
    reference_line,
    write_table_csv,
)
from brainprog.tracking.trackers import tracker_for

__all__ = ["bench_to_folder"]


def bench_to_folder(
    sequences: list[VideoSource],
    trackers: list[str],
    out: Path,
    *,
    title: str,
    program: str,
    detectors: tuple[Detector, Detector | None] | None,
    kgain: float,
    reacquire: bool,
    neural_field: FieldParams | None,
    resolution: tuple[int, int] | None,
    start_frame: int = 0,
    references: bool = True,
    report: TextIO = sys.stdout,
) -> tuple[list[dict], list[dict]]:
    """Run ``trackers`` (and, with ``references``, the floors and oracles) on every sequence, scored from
    ``start_frame``, and write the tables into ``out`` (see the module docstring).

    Parameters
    ----------
    sequences : list of VideoSource
        The opened sequences.
    trackers : list of str
        Tracker names (:data:`~brainprog.tracking.registry.TRACKERS`).
    out : Path
        An existing folder.
    title : str
        What the Markdown table is headed with (the videos' folder).
    program, detectors, kgain, reacquire, neural_field, resolution
        The BP trackers' program (its name, and its loaded detectors: None when no BP tracker runs), the
        closed loop's kGain, re-acquisition, the neural field and the detectors' resolution.
    report : text stream
        One line per sequence and tracker, then the means.

    Returns
    -------
    rows, means : list of dict
        One row per sequence and tracker; each tracker's means.
    """
    rows, names = [], []
    for source in sequences:
        print(source.name, file=report)
        runs = [
            (
                name,
                tracker_for(name, detectors, source.size, kgain=kgain, reacquire=reacquire, neural_field=neural_field),
            )
            for name in trackers
        ]
        if references:
            runs += reference_trackers(source, start_frame, opencv=())
        for name, tracker in runs:
            _, summary = evaluate(tracker, source, start_frame=start_frame)
            summary = {"sequence": source.name, "tracker": name, "size": list(source.size), **summary}
            write_json(out / BENCH_RUNS / source.name / plain_name(name) / "summary.json", summary)
            row = {"sequence": source.name, "tracker": name, **{key: summary[key] for key in TABLE_COLUMNS}}
            rows.append(row if looks_at_frames(summary) else {**row, "fps": None})
            names += [name] if name not in names else []
            print(reference_line(name, summary, width=24), file=report)
    means = [mean_row(name, [r for r in rows if r["tracker"] == name]) for name in names]
    write_table_csv(out / "trackers.csv", rows)
    write_table_csv(out / "trackers_summary.csv", means)
    settings = (
        f"program `{program}`, kGain {kgain}, reacquire {reacquire}, field {neural_field}, "
        f"resolution {'x'.join(map(str, resolution)) if resolution else 'default'}, "
        f"scored from frame {start_frame}"
    )
    write_atomic(
        out / "trackers.md",
        f"# Trackers on {title}\n\n{settings}.\n\n## Means over {len(sequences)} "
        f"sequences\n\n{markdown_table(means)}\n## Per sequence\n\n{markdown_table(rows)}",
    )
    print(file=report)
    print(markdown_table(means), end="", file=report)
    print(f"wrote {out / 'trackers.csv'} (per sequence), trackers_summary.csv (means) and trackers.md", file=report)
    return rows, means
