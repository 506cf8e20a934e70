"""A warm start for teach: a class program against nothing, at the same number of generations.

    python benchmarks/warm_start.py --chain results/car_chain --out DIR
                                    [--generations 3 10 30] [--seeds 2027 2028] [--teach 1]

For every generation count and seed, ``benchmarks/teach_track.py`` teaches each of the chain's
sequences from its truth box on frames 0..T-1 (``--teach T --from-boxes``) twice: from nothing and
warm-started from the program of the chain's fold that left the sequence out (``--from CHAIN``),
then tracks from frame T with the default taught tracker. Runs go to DIR/g<G>_s<S>_<start>/ and a
finished one is reused. Writes DIR/warm_start.csv (every sequence, run) and DIR/warm_start.md: per
generation count the means over the sequences and seeds, from nothing and warm, and per sequence.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
import teach_track  # noqa: E402
from _common import machine  # noqa: E402

STARTS = ("scratch", "warm")
"""The two starts: from nothing, and from the chain's program that left the sequence out."""
MEASURES = ("inside_rate", "centroid_precision_20px", "otb_precision_20px", "otb_success_auc", "davis_j")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chain", type=Path, required=True, help="a chain's results folder (brainprog chain)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--generations", type=int, nargs="+", default=[3, 10, 30])
    parser.add_argument("--seeds", type=int, nargs="+", default=[2027, 2028])
    parser.add_argument("--teach", type=int, default=1, help="teach on frames 0..T-1 (their truth boxes)")
    parser.add_argument("--videos", type=Path, default=Path("/work/shared/data/videos"))
    args = parser.parse_args(argv)
    sequences = json.loads((args.chain / "chain.json").read_text())["config"]["data"]["sequences"]
    rows = []
    for generations in args.generations:
        for seed in args.seeds:
            for start in STARTS:
                folder = args.out / f"g{generations}_s{seed}_{start}"
                if not (folder / "per_sequence.csv").exists():
                    teach_track.main(
                        [
                            *("--videos", str(args.videos), "--teach", str(args.teach), "--from-boxes"),
                            *("--generations", str(generations), "--seed", str(seed), "--no-references"),
                            *("--out", str(folder), "--only", *sequences),
                            *(("--from", str(args.chain)) if start == "warm" else ()),
                        ]
                    )
                table = pd.read_csv(folder / "per_sequence.csv")
                for record in table[table.tracker == "taught"].itertuples():
                    rows.append(
                        {"generations": generations, "seed": seed, "start": start, "sequence": record.sequence}
                        | {key: getattr(record, key) for key in MEASURES}
                    )
    frame = pd.DataFrame(rows)
    frame.to_csv(args.out / "warm_start.csv", index=False)
    (args.out / "warm_start.md").write_text(warm_start_markdown(frame, args))
    print((args.out / "warm_start.md").read_text())
    return 0


def warm_start_markdown(frame: pd.DataFrame, args) -> str:
    """Per generation count and start: the means over sequences and seeds, then each sequence's inside / P@20."""
    sequences = list(dict.fromkeys(frame.sequence))
    lines = [
        f"machine: {machine()}; taught from the truth box of frames 0..{args.teach - 1}, tracked from frame "
        f"{args.teach}; seeds {' '.join(map(str, args.seeds))}; warm: from {args.chain}'s program that left the "
        "sequence out; means over the sequences and seeds.",
        "",
        "| generations | start | "
        + " | ".join(MEASURES)
        + " | "
        + " | ".join(f"{s.removeprefix('davis2016-')} inside / P@20" for s in sequences)
        + " |",
        "|" + "---|" * (2 + len(MEASURES) + len(sequences)),
    ]
    for (generations, start), rows in frame.groupby(["generations", "start"], sort=True):
        cells = [f"{rows[key].mean():.3f}" for key in MEASURES]
        for sequence in sequences:
            one = rows[rows.sequence == sequence]
            cells.append(f"{one.inside_rate.mean():.2f} / {one.centroid_precision_20px.mean():.2f}")
        lines.append(f"| {generations} | {start} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
