"""Tables of benchmarks/teach_track.py runs: the means of every tracker, the taught tracker over seeds,
and the per-sequence comparison with CSRT (benchmarks/RESULTS.md, "Tracking in the field's conventions").

    python benchmarks/teach_track_tables.py results/teach_track/otb_davis_teach10_seed2027 \\
        --seeds results/teach_track/otb_davis_teach10_seed2028

The first folder holds the references (they do not depend on the seed); ``--seeds`` folders add
the taught tracker of other seeds (their runs used ``--no-references``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from brainprog.protocol.comparison import TRACKER_KEYS

COLUMNS = tuple(key for key in TRACKER_KEYS if key != "lost_rate")
PER_SEQUENCE = ("otb_precision_20px", "otb_success_auc", "inside_rate")


def _cell(value, key: str) -> str:
    if pd.isna(value):
        return "–"
    return f"{value:.1f}" if key == "fps" else f"{value:.3f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a teach_track.py output folder with the references")
    parser.add_argument("--seeds", type=Path, nargs="*", default=[], help="folders of the same run, other seeds")
    args = parser.parse_args(argv)
    first = pd.read_csv(args.folder / "per_sequence.csv")
    means = first.groupby("tracker", sort=False)[list(COLUMNS)].mean()
    print(f"Means over {first['sequence'].nunique()} sequences ({args.folder}):\n")
    print("| tracker | " + " | ".join(COLUMNS) + " |\n|---" * 1 + "|---" * len(COLUMNS) + "|")
    for tracker, row in means.iterrows():
        print(f"| {tracker} | " + " | ".join(_cell(row[k], k) for k in COLUMNS) + " |")
    taught = [first[first["tracker"] == "taught"].assign(seed=args.folder.name)]
    for folder in args.seeds:
        table = pd.read_csv(folder / "per_sequence.csv")
        taught.append(table[table["tracker"] == "taught"].assign(seed=folder.name))
    if len(taught) > 1:
        per_seed = pd.concat(taught).groupby("seed", sort=False)[list(COLUMNS)].mean()
        print(f"\nThe taught tracker, {len(taught)} seeds (means over sequences; then mean and range):\n")
        print("| run | " + " | ".join(COLUMNS) + " |\n" + "|---" * (len(COLUMNS) + 1) + "|")
        for seed, row in per_seed.iterrows():
            print(f"| {seed} | " + " | ".join(_cell(row[k], k) for k in COLUMNS) + " |")
        cells = [
            f"{_cell(per_seed[k].mean(), k)} ({_cell(per_seed[k].min(), k)}–{_cell(per_seed[k].max(), k)})"
            for k in COLUMNS
        ]
        print("| **mean (range)** | " + " | ".join(cells) + " |")
    print("\nPer sequence, taught (first folder) against CSRT, " + " / ".join(PER_SEQUENCE) + ":\n")
    print("| sequence | taught | CSRT | taught ahead on |\n|---|---|---|---|")
    for sequence, rows in first.groupby("sequence", sort=False):
        values = {t: rows[rows["tracker"] == t].iloc[0] for t in ("taught", "csrt")}
        ahead = [k.removeprefix("otb_") for k in PER_SEQUENCE if values["taught"][k] >= values["csrt"][k]]
        cells = [" / ".join(_cell(values[t][k], k) for k in PER_SEQUENCE) for t in ("taught", "csrt")]
        print(f"| {sequence.removeprefix('davis2016-')} | {cells[0]} | {cells[1]} | {', '.join(ahead) or '–'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
