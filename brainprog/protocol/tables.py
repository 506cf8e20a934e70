"""The tables of an experiment: papers/001 Tables 5-6, Fig. 9 usage counts, per-generation statistics."""

from __future__ import annotations

import csv
from pathlib import Path

import pandas as pd
from deap import gp

from brainprog.evolution.engine import STAT_COLUMNS
from brainprog.programs.trees import KIND_NAMES, is_constant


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


def results_markdown(table: pd.DataFrame, baselines: pd.DataFrame) -> str:
    """papers/001 Tables 5-6: per fold and run, train and test F; mean and sigma per fold."""
    lines = [
        "| fold | runs | train F (mean ± σ) | test F (mean ± σ) | best run test F | Itti-Koch test F | "
        "central ellipse test F |",
        "|---|---|---|---|---|---|---|",
    ]
    for fold, group in table.groupby("fold"):
        base = baselines[baselines["fold"] == fold]
        itti = f"{base['itti_test_f'].iloc[0]:.3f}" if len(base) else "–"
        ellipse = f"{base['ellipse_test_f'].iloc[0]:.3f}" if len(base) else "–"
        lines.append(
            f"| {fold} | {len(group)} | {group.train_f.mean():.3f} ± {group.train_f.std(ddof=0):.3f} | "
            f"{group.test_f.mean():.3f} ± {group.test_f.std(ddof=0):.3f} | "
            f"{group.loc[group.train_f.idxmax(), 'test_f']:.3f} | {itti} | {ellipse} |"
        )
    lines.append(
        f"| all | {len(table)} | {table.train_f.mean():.3f} ± {table.train_f.std(ddof=0):.3f} | "
        f"{table.test_f.mean():.3f} ± {table.test_f.std(ddof=0):.3f} | | "
        + (
            f"{baselines.itti_test_f.mean():.3f} | {baselines.ellipse_test_f.mean():.3f} |"
            if len(baselines)
            else "– | – |"
        )
    )
    lines += ["", "Per run:", "", "| fold | run | train F | test F | nodes |", "|---|---|---|---|---|"]
    lines += [f"| {r.fold} | {r.run} | {r.train_f:.3f} | {r.test_f:.3f} | {r.nodes} |" for r in table.itertuples()]
    return "\n".join(lines) + "\n"


def write_generations(path: Path, stats: list) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=STAT_COLUMNS)
        writer.writeheader()
        for row in stats:
            writer.writerow({k: row[k] for k in STAT_COLUMNS})
