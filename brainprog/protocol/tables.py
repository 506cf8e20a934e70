"""The tables of an experiment: papers/001 Tables 5-6, Fig. 9 usage counts, per-generation statistics."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pandas as pd
from deap import gp

from brainprog.evolution.engine import STAT_COLUMNS
from brainprog.programs.trees import KIND_NAMES, is_constant
from brainprog.protocol.config import PIXEL_CLASSIFIER_PROGRAMS
from brainprog.protocol.results import FINAL
from brainprog.safety import write_atomic

__all__ = [
    "usage_table",
    "FOLD_HEADER",
    "fold_rows",
    "results_markdown",
    "write_generations",
    "metrics_markdown",
    "baselines_markdown",
    "committees_markdown",
]


def usage_table(programs: list) -> pd.DataFrame:
    """papers/001 Fig. 9: how often each function and terminal appears in the best programs.

    A visual-map tree is counted only where the EFI reads its conspicuity map. ``programs`` is
    the share of best programs using the name at least once in that tree kind.
    """
    counts: dict = {}
    for program in programs:
        used = set(program.used_kinds()) | {"EFI"}
        for kind, tree in zip(KIND_NAMES, program.trees):
            if kind not in used:
                continue
            seen = set()
            for node in tree:
                if is_constant(node):
                    continue
                role = "terminal" if isinstance(node, gp.Terminal) else "function"
                entry = counts.setdefault((kind, role, node.name), [0, 0])
                entry[0] += 1
                if node.name not in seen:
                    entry[1] += 1
                    seen.add(node.name)
    rows = [
        {"kind": k, "role": r, "name": n, "count": c, "programs": u / max(1, len(programs))}
        for (k, r, n), (c, u) in counts.items()
    ]
    columns = ["kind", "role", "name", "count", "programs"]
    return pd.DataFrame(rows, columns=columns).sort_values(["kind", "role", "count"], ascending=[True, True, False])


FOLD_HEADER = [
    "fold",
    "runs",
    "train F (mean ± σ)",
    "test F (mean ± σ)",
    "best run test F",
    "Itti-Koch test F",
    "central ellipse test F",
]
"""Columns of :func:`fold_rows`."""


def fold_rows(table: pd.DataFrame, baselines: pd.DataFrame) -> list[list[str]]:
    """papers/001 Tables 5-6 per fold (and 'all'): train and test F mean ± σ, the best run's test F
    (best by training F), and the baselines on the same test fold; cells formatted."""
    rows = []
    for fold, group in table.groupby("fold"):
        base = baselines[baselines["fold"] == fold]
        itti = f"{base['itti_test_f'].iloc[0]:.3f}" if len(base) else "–"
        ellipse = f"{base['ellipse_test_f'].iloc[0]:.3f}" if len(base) else "–"
        rows.append(
            [
                str(fold),
                str(len(group)),
                f"{group.train_f.mean():.3f} ± {group.train_f.std(ddof=0):.3f}",
                f"{group.test_f.mean():.3f} ± {group.test_f.std(ddof=0):.3f}",
                f"{group.loc[group.train_f.idxmax(), 'test_f']:.3f}",
                itti,
                ellipse,
            ]
        )
    rows.append(
        [
            "all",
            str(len(table)),
            f"{table.train_f.mean():.3f} ± {table.train_f.std(ddof=0):.3f}",
            f"{table.test_f.mean():.3f} ± {table.test_f.std(ddof=0):.3f}",
            "",
            f"{baselines.itti_test_f.mean():.3f}" if len(baselines) else "–",
            f"{baselines.ellipse_test_f.mean():.3f}" if len(baselines) else "–",
        ]
    )
    return rows


def results_markdown(table: pd.DataFrame, baselines: pd.DataFrame) -> str:
    """papers/001 Tables 5-6: per fold and run, train and test F; mean and sigma per fold."""
    lines = ["| " + " | ".join(FOLD_HEADER) + " |", "|" + "---|" * len(FOLD_HEADER)]
    lines += ["| " + " | ".join(row) + " |" for row in fold_rows(table, baselines)]
    lines += ["", "Per run:", "", "| fold | run | train F | test F | nodes |", "|---|---|---|---|---|"]
    lines += [f"| {r.fold} | {r.run} | {r.train_f:.3f} | {r.test_f:.3f} | {r.nodes} |" for r in table.itertuples()]
    return "\n".join(lines) + "\n"


def write_generations(path: Path, stats: list) -> None:
    """A run's generations.csv, one row per generation, written atomically."""
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=STAT_COLUMNS)
    writer.writeheader()
    for row in stats:
        writer.writerow({k: row[k] for k in STAT_COLUMNS})
    write_atomic(path, text.getvalue())


def metrics_markdown(table: pd.DataFrame, baselines: pd.DataFrame) -> str:
    """Per fold (mean over runs): F, peak-inside and centroid-inside shares, train and test; baselines' too."""
    lines = [
        "",
        "Peak and centroid inside the object (share of images; mean over the runs of a fold):",
        "",
        "| fold | train F | train peak in | train centroid in | test F | test peak in | test centroid in | "
        "Itti-Koch peak in | ellipse centroid in |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    columns = ("train_f", "train_peak_inside", "train_centroid_inside", "test_f", "test_peak_inside")
    columns += ("test_centroid_inside",)
    base_columns = ("itti_peak_inside", "ellipse_centroid_inside")

    def cell(frame, column):
        values = frame[column].dropna() if column in frame else []
        return f"{values.mean():.3f}" if len(values) else "–"

    for fold, group in list(table.groupby("fold")) + [("all", table)]:
        base = baselines if fold == "all" else baselines[baselines["fold"] == fold]
        cells = [cell(group, c) for c in columns] + [cell(base, c) for c in base_columns]
        lines.append(f"| {fold} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def baselines_markdown(baselines: pd.DataFrame) -> str:
    """Per test fold: the three baselines' test F (the pixel classifier's as a plain mask F) and its ms/image."""
    if "pixel_classifier_test_f" not in baselines:
        return (
            "\nThe pixel classifier was not trained (protocol.pixel_classifier = false, or unset on a job scoring "
            f"fewer than {PIXEL_CLASSIFIER_PROGRAMS} programs per test fold); protocol.pixel_classifier = true "
            "trains it.\n"
        )
    lines = [
        "",
        "Baselines on the test folds (pixel classifier: scikit-image multiscale features + random forest trained "
        "on the training folds, its mask scored as a plain mask F):",
        "",
        "| fold | Itti-Koch F | central ellipse F | pixel classifier F | pixel classifier ms/image | training s |",
        "|---|---|---|---|---|---|",
    ]
    for r in baselines.itertuples():
        lines.append(
            f"| {r.fold} | {r.itti_test_f:.3f} | {r.ellipse_test_f:.3f} | {r.pixel_classifier_test_f:.3f} | "
            f"{r.pixel_classifier_ms_per_image:.1f} | {r.pixel_classifier_training_seconds:.1f} |"
        )
    means = baselines.mean(numeric_only=True)
    lines.append(
        f"| all | {means.itti_test_f:.3f} | {means.ellipse_test_f:.3f} | {means.pixel_classifier_test_f:.3f} | "
        f"{means.pixel_classifier_ms_per_image:.1f} | {means.pixel_classifier_training_seconds:.1f} |"
    )
    return "\n".join(lines) + "\n"


def committees_markdown(committees: dict, baselines: pd.DataFrame) -> str:
    """Per test fold: the committee of its own runs (chosen on its training images, scored on its test images)
    beside its best single run and the baselines; then the final runs' committee and whether it is handed on."""
    pixel = "pixel_classifier_test_f" in baselines
    lines = [
        "",
        "Committees (protocol.committee): each fold's of its own runs, chosen on its training images by greedy "
        "forward selection with replacement, scored on its test images:",
        "",
        "| fold | members (run × weight) | committee train F | committee test F | best run train F | best run test F "
        "| pixel classifier F | central ellipse F | Itti-Koch F |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    folds = [c for c in committees.values() if c["fold"] is not None]
    for c in folds:
        base = baselines[baselines["fold"] == c["fold"]].iloc[0]
        cells = [
            str(c["fold"]),
            _members(c),
            *(f"{c[key]:.3f}" for key in ("train_f", "test_f", "single_train_f", "single_test_f")),
            f"{base['pixel_classifier_test_f']:.3f}" if pixel else "–",
            f"{base['ellipse_test_f']:.3f}",
            f"{base['itti_test_f']:.3f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    keys = ("train_f", "test_f", "single_train_f", "single_test_f")
    means = [f"{np.mean([c[key] for c in folds]):.3f}" for key in keys]
    bases = [baselines[column].mean() for column in ("ellipse_test_f", "itti_test_f")]
    pixel_mean = f"{baselines['pixel_classifier_test_f'].mean():.3f}" if pixel else "–"
    lines.append(f"| all |  | {' | '.join(means)} | {pixel_mean} | " + " | ".join(f"{b:.3f}" for b in bases) + " |")
    final = committees.get(FINAL)
    if final is None:
        lines += ["", "No committee is handed on: its members would be the final runs, and there are fewer than 2."]
    else:
        verdict = (
            "handed on as best.* (the best final run is best_single.*)"
            if final["handed_on"]
            else "not handed on: it does not beat the best final run, which is best.*"
        )
        lines += [
            "",
            f"The final runs' committee ({_members(final)}): F {final['train_f']:.3f} on every item against the best "
            f"final run's {final['single_train_f']:.3f}; {verdict}.",
        ]
    return "\n".join(lines) + "\n"


def _members(committee: dict) -> str:
    return ", ".join(f"{run} × {weight}" for run, weight in zip(committee["members"], committee["weights"]))
