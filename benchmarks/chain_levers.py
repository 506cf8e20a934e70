"""The levers of the class chain, each a departure from one chain config, over several seeds.

    python benchmarks/chain_levers.py --config experiments/car_chain.toml --out DIR
                                      [--seeds 2032 2033 2034] [--levers NAME ...] [--jobs 2]

Evolution-side levers (fitness, augmentation, centre prior, proto-object threshold, the choice
of each fold's program on held-out sequences) each run the whole chain (``brainprog chain`` with
that departure) into DIR/<lever>/seed<S>/; tracker-side levers (the prediction prior, the gate by
the prediction, the centre prior on the start, re-acquisition, the Kalman filter, the gaze at the
proto-object's peak, a committee of the held-out runs) re-track the left-out sequences with the
runs of an evolution-side lever (``base`` unless named ``EVOLVED+TRACKER``) into
DIR/<lever>/seed<S>/. A finished folder is reused. Writes DIR/levers.csv and DIR/levers.md: per
lever the means over the left-out sequences and seeds of the evolved tracker's gaze inside rate
and centroid precision@20px (and their per-sequence means), beside Itti-Koch and the frame centre,
then per lever what picking each fold's program by training F among k of the seeds would track
(as ``protocol.runs_per_fold = k``).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
from pathlib import Path

import pandas as pd
from _common import machine

from brainprog.protocol.chain import ChainTracking, load_chain_config, run_chain, track_left_out
from brainprog.protocol.config import build_strict, config_from_dict

EVOLUTION = {
    "base": {},
    "centroid": {"fitness": {"centroid_weight": 0.5}},
    "peak": {"fitness": {"peak_weight": 0.5}},
    "centre_prior": {"gp": {"centre_prior": True}},
    "augment": {"augment": {"copies": 2}},
    "threshold05": {"ads": {"proto_threshold": 0.5}},
    "evolve_threshold": {"gp": {"evolve_threshold": True}},
    "runs3": {"protocol": {"runs_per_fold": 3}},
    "threshold05_runs3": {"ads": {"proto_threshold": 0.5}, "protocol": {"runs_per_fold": 3}},
    "centroid+augment": {"fitness": {"centroid_weight": 0.5}, "augment": {"copies": 2}},
    "held_out": {"chain": {"select": "held_out"}},
    "held_out_runs3": {"protocol": {"runs_per_fold": 3}, "chain": {"select": "held_out"}},
}
"""Evolution-side levers: departures from the config, by section (``chain``: its [chain] table)."""
TRACKING = {
    "prior": {"prior_sigma": 1 / 6},
    "window": {"window": 0.25},
    "centrestart": {"centre_start": True},
    "committee": {"select": "committee"},
    "reacquire": {"reacquire": True},
    "kalman": {"tracker": "kalman"},
    "peakgaze": {"gaze": "peak"},
}
"""Tracker-side levers: departures from the config's [chain] table."""


def departed(config, changes: dict):
    """``config`` with ``changes`` ({section: {key: value}}) applied, checked as a config file's would be."""
    data = config.as_dict()
    for section, values in changes.items():
        data[section] = data[section] | values
    return config_from_dict(data)


def run_lever(name: str, config, tracking: ChainTracking, out: Path, seed: int, jobs: int) -> Path:
    """One lever at one seed; returns its folder (with chain.csv)."""
    evolved, _, tracker = name.rpartition("+") if name.split("+")[-1] in TRACKING else (name, "", "")
    folder = out / name / f"seed{seed}"
    if (folder / "chain.csv").exists():
        return folder
    changes = dict(EVOLUTION[evolved])
    chain = dataclasses.asdict(tracking) | changes.pop("chain", {}) | (TRACKING[tracker] if tracker else {})
    variant = dataclasses.replace(departed(config, changes), seed=seed)
    changed = build_strict(ChainTracking, chain, "chain")
    if not tracker:
        started = (folder / "experiment.json").exists() or (folder / "held_out").exists()
        run_chain(variant, changed, folder, jobs=jobs, quiet=True, resume=started)
        return folder
    source = run_lever(evolved, config, tracking, out, seed, jobs)
    track_left_out(variant, changed, source, folder, quiet=True)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[2032, 2033, 2034])
    default = [*EVOLUTION, *(f"base+{t}" for t in TRACKING)]
    parser.add_argument("--levers", nargs="+", default=default, help=f"default: {' '.join(default)}")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    config, tracking = load_chain_config(args.config)
    rows = []
    for name in args.levers:
        for seed in args.seeds:
            folder = run_lever(name, config, tracking, args.out, seed, args.jobs)
            table = pd.read_csv(folder / "chain.csv")
            chosen = {s["sequence"]: s for s in json.loads((folder / "chain.json").read_text())["sequences"]}
            for record in table.itertuples():
                scores = chosen.get(record.sequence, {})
                rows.append(
                    {"lever": name, "seed": seed, **record._asdict()}
                    | {key: scores.get(key) for key in ("train_f", "held_out_f", "test_f")}
                )
            print(name, seed, flush=True)
    frame = pd.DataFrame(rows).drop(columns="Index")
    frame.to_csv(args.out / "levers.csv", index=False)
    (args.out / "levers.md").write_text(levers_markdown(frame, args.seeds) + "\n" + selection_markdown(frame))
    print((args.out / "levers.md").read_text())


def levers_markdown(frame: pd.DataFrame, seeds) -> str:
    """Per lever: the evolved tracker's means (over sequences and seeds), per sequence, and the references'."""
    per_sequence = frame[frame.sequence != "mean"]
    sequences = sorted(per_sequence.sequence.unique())
    head = "| lever | gaze inside | gaze P@20px | OTB P@20px | DAVIS J | " + " | ".join(
        f"{s.removeprefix('davis2016-')} inside / P@20" for s in sequences
    )
    lines = [
        f"machine: {machine()}; seeds {' '.join(map(str, seeds))}; means over the left-out sequences and the seeds.",
        "",
        head + " |",
        "|" + "---|" * (5 + len(sequences)),
    ]
    for lever in dict.fromkeys(frame.lever):
        for tracker in ("evolved", "itti-koch", "frame centre"):
            rows = per_sequence[(per_sequence.lever == lever) & (per_sequence.tracker == tracker)]
            if rows.empty or (tracker != "evolved" and lever != frame.lever.iloc[0]):
                continue
            label = lever if tracker == "evolved" else f"({tracker}, {lever})"
            cells = [
                f"{rows.inside_rate.mean():.3f}",
                f"{rows.centroid_precision_20px.mean():.3f}",
                f"{rows.otb_precision_20px.mean():.3f}",
                f"{rows.davis_j.mean():.3f}",
            ]
            for sequence in sequences:
                one = rows[rows.sequence == sequence]
                cells.append(f"{one.inside_rate.mean():.2f} / {one.centroid_precision_20px.mean():.2f}")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def selection_markdown(frame: pd.DataFrame) -> str:
    """Per lever, what picking each fold's program by training F among k runs would track: for every k the
    mean over all k-subsets of the seeds of the picked run's gaze inside rate and P@20px (k = 1: the plain
    mean; ``protocol.runs_per_fold = k`` picks the same way), and how well the training F and the test F (on
    the left-out sequence's frames) of the (seed, sequence) runs foretell the tracked inside rate (Pearson r), and
    the held-out F where the lever chooses on held-out sequences."""
    evolved = frame[(frame.tracker == "evolved") & (frame.sequence != "mean")]
    seeds = sorted(evolved.seed.unique())
    lines = [
        "Picking each fold's program by training F among k runs (seeds), means over every k of the seeds:",
        "",
        "| lever | "
        + " | ".join(f"k = {k} inside / P@20" for k in range(1, len(seeds) + 1))
        + " | r(train F, inside) | r(test F, inside) | r(held-out F, inside) |",
        "|" + "---|" * (4 + len(seeds)),
    ]
    for lever in dict.fromkeys(evolved.lever):
        rows = evolved[evolved.lever == lever]
        cells = []
        for k in range(1, len(seeds) + 1):
            picked = []
            for subset in itertools.combinations(seeds, k):
                chosen = rows[rows.seed.isin(subset)]
                picked.append(chosen.loc[chosen.groupby("sequence").train_f.idxmax()])
            inside = [p.inside_rate.mean() for p in picked]
            precision = [p.centroid_precision_20px.mean() for p in picked]
            cells.append(f"{sum(inside) / len(inside):.3f} / {sum(precision) / len(precision):.3f}")
        for column in ("train_f", "test_f", "held_out_f"):
            known = rows[rows[column].notna()] if column in rows else rows.iloc[:0]
            cells.append(f"{known[column].astype(float).corr(known.inside_rate):.2f}" if len(known) > 1 else "–")
        lines.append(f"| {lever} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
