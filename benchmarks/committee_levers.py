"""What helps a committee: its proto-object threshold, weighting, each |SM|'s normalisation, more runs.

For each fold of a checked-in protocol result (default ``results/horse_5fold_prior``), the fold's runs
are the candidates (best training F first) and a committee is chosen on the fold's training images
only, by :func:`brainprog.protocol.committees.select_committee`'s greedy forward selection ("auto"
additions), then scored on the fold's test images. Each lever departs from that base in one way:

* ``threshold after``: the base committee's proto-object threshold chosen afterwards on the training
  images from the protocol's THRESHOLDS;
* ``threshold joint``: the protocol's selection, a greedy selection at every threshold of THRESHOLDS
  (and the runs'), keeping the (threshold, additions) with the highest training F, and the same on
  FINE_THRESHOLDS; for comparison, the single best run with its threshold chosen on the training
  images. The protocol's committee and the single best run are timed (CPU ms per image of ``detect``
  on the fold's test images, best of TIMING_REPEATS passes);
* ``no replacement``: each run added at most once (equal weights);
* ``normalised by the mean`` / ``by the 99th percentile``: each member's |SM| divided by its mean, or
  by its 99th percentile and clipped at 1, instead of by its maximum;
* ``runs``: ``--runs N`` keeps only the fold's runs 0..N-1 as candidates (to compare 6 with 8 runs
  of one experiment whose first six runs are another's).

Prints the test F per fold and lever with the mean over folds, the choices, and the timings.

    python benchmarks/committee_levers.py [--results DIR] [--runs N] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpu_ms_per_item, machine  # noqa: E402

from brainprog.datasets.folds import read_folds_csv, train_test  # noqa: E402
from brainprog.paths import checkout_root  # noqa: E402
from brainprog.programs.files import load_single_program  # noqa: E402
from brainprog.protocol.committees import (  # noqa: E402
    THRESHOLDS,
    candidate_maps,
    combined_maps,
    committee_f,
    mean_f,
    select_committee,
)
from brainprog.protocol.config import config_from_dict  # noqa: E402
from brainprog.protocol.experiment import open_dataset  # noqa: E402
from brainprog.protocol.results import ResultsFolder  # noqa: E402
from brainprog.records import read_json  # noqa: E402
from brainprog.tracking.detectors import ADSDetector  # noqa: E402

TIMING_REPEATS = 3

FINE_THRESHOLDS = tuple(round(0.2 + 0.025 * i, 3) for i in range(13))
"""A finer grid, 0.2 to 0.5 by 0.025."""


def _greedy_no_replacement(maps, images, truths, threshold) -> tuple[tuple[int, ...], float]:
    """Forward selection without replacement; the first member set with the highest training F."""
    counts, best_counts, best_f = [0] * len(maps), None, -1.0
    for _ in range(len(maps)):
        trials = [
            (mean_f(combined_maps(maps, counts[:c] + [1] + counts[c + 1 :]), images, truths, threshold), -c)
            for c in range(len(maps))
            if not counts[c]
        ]
        score, minus = max(trials)
        counts[-minus] = 1
        if score > best_f:
            best_counts, best_f = tuple(counts), score
    return best_counts, best_f


def _renormalised(maps: np.ndarray, how: str) -> np.ndarray:
    """Max-normalised member maps (candidates, images, h, w) divided instead by their mean or 99th percentile."""
    flat = maps.reshape(*maps.shape[:2], -1)
    if how == "mean":
        scale = flat.mean(axis=2)
        out = maps / np.where(scale > 0, scale, 1.0)[..., None, None]
    else:
        scale = np.percentile(flat, 99, axis=2)
        out = np.minimum(maps / np.where(scale > 0, scale, 1.0)[..., None, None], 1.0)
    return out.astype(np.float32)


def fold_levers(folder: ResultsFolder, runs: int | None) -> dict:
    config = config_from_dict(read_json(folder.experiment_json, what="experiment record")["config"])
    mapping, _ = read_folds_csv(folder.folds_csv)
    dataset = open_dataset(config)
    resolution = tuple(config.data.resolution)
    out = {}
    for fold in sorted({r.group for r in folder.runs()}):
        records = [r for r in folder.runs() if r.group == fold and (runs is None or r.run < runs)]
        ranked = sorted(records, key=lambda r: -r.train_f)
        candidates = [load_single_program(r.program, use="as a committee member") for r in ranked]
        threshold = candidates[0].params.proto_threshold
        parts = {}
        for name, stems in zip(("train", "test"), train_test(mapping, fold)):
            loaded = [dataset.subset(stems).load(i, resolution=resolution) for i in range(len(stems))]
            images, truths = [rgb for rgb, _ in loaded], [mask for _, mask in loaded]
            parts[name] = (images, truths, candidate_maps(candidates, images))
        train, test = parts["train"], parts["test"]

        def scored(counts, at, part=test, maps=None):
            return mean_f(combined_maps(part[2] if maps is None else maps, counts), part[0], part[1], at)

        base = select_committee(candidates, train[0], train[1], size="auto", maps=train[2])
        row = {
            "runs": len(candidates),
            "single": scored(base.path[0][0], threshold),
            "base": scored(base.counts, threshold),
            "base_train": base.train_f,
            "base_counts": base.counts,
        }
        after = max(THRESHOLDS, key=lambda t: (scored(base.counts, t, part=train), -abs(t - threshold)))
        row["threshold_after"] = scored(base.counts, after)
        row["threshold_after_value"] = after
        joint = select_committee(candidates, train[0], train[1], size="auto", thresholds=THRESHOLDS, maps=train[2])
        row["threshold_joint"] = committee_f(joint.committee, test[0], test[1])
        row["threshold_joint_value"] = joint.committee.proto_threshold
        row["threshold_joint_counts"] = joint.counts
        joint_detector = ADSDetector("committee", committee=joint.committee)
        row["ms_joint"] = cpu_ms_per_item(joint_detector.detect, test[0], repeat=TIMING_REPEATS)
        single = ADSDetector("single", program=candidates[0].program, params=candidates[0].params)
        row["ms_single"] = cpu_ms_per_item(single.detect, test[0], repeat=TIMING_REPEATS)
        fine = select_committee(candidates, train[0], train[1], size="auto", thresholds=FINE_THRESHOLDS, maps=train[2])
        row["threshold_fine"] = committee_f(fine.committee, test[0], test[1])
        row["threshold_fine_value"] = fine.committee.proto_threshold
        single_t = max(FINE_THRESHOLDS, key=lambda t: (scored(base.path[0][0], t, part=train), -abs(t - threshold)))
        row["single_threshold"] = scored(base.path[0][0], single_t)
        counts, _ = _greedy_no_replacement(train[2], train[0], train[1], threshold)
        row["no_replacement"] = scored(counts, threshold)
        for how in ("mean", "p99"):
            moved_train, moved_test = _renormalised(train[2], how), _renormalised(test[2], how)
            pick = select_committee(candidates, train[0], train[1], size="auto", maps=moved_train)
            row[f"normalised_{how}"] = scored(pick.counts, threshold, maps=moved_test)
        out[fold] = row
        print(f"fold {fold} done", file=sys.stderr, flush=True)
    return out


LEVERS = (
    ("single", "single best run (training F)"),
    ("base", "greedy committee, auto additions, threshold of the runs"),
    ("threshold_after", "+ committee threshold chosen afterwards on the training images"),
    ("threshold_joint", "+ threshold and additions chosen together on the training images (the protocol's)"),
    ("threshold_fine", "+ the same on a finer grid (0.2 to 0.5 by 0.025)"),
    ("single_threshold", "single best run, its threshold chosen on the training images (finer grid)"),
    ("no_replacement", "greedy without replacement (equal weights)"),
    ("normalised_mean", "each \\|SM\\| divided by its mean"),
    ("normalised_p99", "each \\|SM\\| divided by its 99th percentile, clipped at 1"),
)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=checkout_root() / "results" / "horse_5fold_prior")
    parser.add_argument("--runs", type=int, default=None, help="candidates: each fold's runs 0..N-1 only")
    parser.add_argument("--json", type=Path, default=None, help="also write every number as JSON")
    args = parser.parse_args(argv)
    print(f"Machine: {machine()}; {args.results}; runs per fold: {args.runs or 'all'}")
    rows = fold_levers(ResultsFolder(args.results), args.runs)
    folds = list(rows)
    print("\n| test F | " + " | ".join(f"fold {f}" for f in folds) + " | mean |")
    print("|---" * (len(folds) + 2) + "|")
    for key, title in LEVERS:
        values = [rows[f][key] for f in folds]
        print(f"| {title} | " + " | ".join(f"{v:.3f}" for v in values) + f" | **{np.mean(values):.3f}** |")
    for key in ("threshold_after_value", "threshold_joint_value", "threshold_joint_counts", "threshold_fine_value"):
        print(f"{key}: " + ", ".join(str(rows[f][key]) for f in folds))
    for key in ("base_counts", "base_train", "ms_joint", "ms_single"):
        print(f"{key}: " + ", ".join(str(rows[f][key]) for f in folds))
    for key in ("ms_joint", "ms_single"):
        print(f"{key} mean: {np.mean([rows[f][key] for f in folds]):.2f}")
    if args.json:
        args.json.write_text(json.dumps({str(k): v for k, v in rows.items()}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
