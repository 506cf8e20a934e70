"""Sweeps: one independent experiment per departure listed in a config's ``sweep`` table, one comparison table.

Layout::

    OUT/default/               the config as given (the sweep removed)
    OUT/<key>_<value>/         one results folder per listed value (e.g. ads.cm_level_3 for the point
                               ads.cm_level=3: its label as a plain name, :func:`~brainprog.safety.plain_name`)
    OUT/sweep.csv, sweep.md    per point: test F mean and sigma over all runs, peak/centroid inside, wall time
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from brainprog.protocol.config import RunConfig, sweep_points
from brainprog.protocol.experiment import Experiment
from brainprog.protocol.results import ResultsFolder
from brainprog.records import read_json
from brainprog.safety import plain_name, write_atomic

__all__ = ["run_sweep", "sweep_row", "sweep_markdown"]


def run_sweep(
    config: RunConfig, out: Path, *, jobs: int = 1, quiet: bool = False, resume: bool = False
) -> pd.DataFrame:
    """Run the default point and every sweep point (same seed for all); write and return the comparison."""
    if config.seed is None:
        config = dataclasses.replace(config, seed=int(np.random.SeedSequence().entropy % 2**32))
    points = [("default", dataclasses.replace(config, sweep={}))] + sweep_points(config)
    rows = []
    for label, variant in points:
        folder = Path(out) / plain_name(label)
        Experiment(variant, folder, jobs=jobs, quiet=quiet).run(resume=resume and (folder / "experiment.json").exists())
        rows.append(sweep_row(label, folder))
    table = pd.DataFrame(rows)
    write_atomic(Path(out) / "sweep.csv", table.to_csv(index=False))
    write_atomic(Path(out) / "sweep.md", sweep_markdown(table))
    return table


def sweep_row(label: str, folder: Path) -> dict:
    """One point's line of the comparison, from its results folder."""
    files = ResultsFolder(folder)
    results = pd.read_csv(files.results_csv)
    baselines = pd.read_csv(files.baselines_csv)
    record = read_json(files.experiment_json, what="experiment record")
    return {
        "point": label,
        "runs": len(results),
        "train_f": results.train_f.mean(),
        "test_f": results.test_f.mean(),
        "test_f_sd": results.test_f.std(ddof=0),
        "test_peak_inside": results.test_peak_inside.mean(),
        "test_centroid_inside": results.test_centroid_inside.mean(),
        "itti_test_f": baselines.itti_test_f.mean(),
        "ellipse_test_f": baselines.ellipse_test_f.mean(),
        "wall_seconds": record["wall_seconds"],
    }


def sweep_markdown(table: pd.DataFrame) -> str:
    """The comparison table, with each point's change of mean test F from the default."""
    default = table.test_f.iloc[0]
    lines = [
        "| point | runs | train F | test F (mean ± σ) | Δ test F | test peak in | test centroid in | "
        "Itti-Koch | ellipse | wall s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples():
        lines.append(
            f"| {r.point} | {r.runs} | {r.train_f:.3f} | {r.test_f:.3f} ± {r.test_f_sd:.3f} | "
            f"{r.test_f - default:+.3f} | {r.test_peak_inside:.3f} | {r.test_centroid_inside:.3f} | "
            f"{r.itti_test_f:.3f} | {r.ellipse_test_f:.3f} | {r.wall_seconds:.0f} |"
        )
    return "\n".join(lines) + "\n"
