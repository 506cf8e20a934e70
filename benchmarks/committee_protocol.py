"""A protocol's committees (``protocol.committee``) per fold against its single best runs and the baselines,
with each one's CPU ms per image.

Reads a results folder written with ``protocol.committee`` set (default
``results/horse_5fold_committee``): per test fold, the committee of that fold's runs (chosen on its
training images, ``OUT/fold{f}/committee/``) and the fold's best single run by training F, their test
F as recorded, the baselines of ``baselines.csv`` on the same fold (pixel classifier, central ellipse,
Itti-Koch), and the CPU ms per image of ``detect`` for the committee and the single run at the
protocol's resolution (best of TIMING_REPEATS passes over the fold's test images, both in this run,
one after the other); then the final runs' committee (``OUT/all/committee/``) and whether it is
handed on. Prints markdown.

    python benchmarks/committee_protocol.py [--results DIR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpu_ms_per_item, machine  # noqa: E402

from brainprog.datasets.folds import read_folds_csv, train_test  # noqa: E402
from brainprog.paths import checkout_root  # noqa: E402
from brainprog.programs.files import load_program_file  # noqa: E402
from brainprog.protocol.config import config_from_dict  # noqa: E402
from brainprog.protocol.experiment import open_dataset  # noqa: E402
from brainprog.protocol.results import FINAL, ResultsFolder  # noqa: E402
from brainprog.records import read_json  # noqa: E402
from brainprog.tracking.detectors import ADSDetector  # noqa: E402

TIMING_REPEATS = 3


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=checkout_root() / "results" / "horse_5fold_committee")
    args = parser.parse_args(argv)
    folder = ResultsFolder(args.results)
    config = config_from_dict(read_json(folder.experiment_json, what="experiment record")["config"])
    mapping, _ = read_folds_csv(folder.folds_csv)
    dataset = open_dataset(config)
    resolution = tuple(config.data.resolution)
    baselines = pd.read_csv(folder.baselines_csv).set_index("fold")
    print(f"Machine: {machine()}; {args.results}\n")
    print(
        "| fold | committee (run × weight; threshold) | committee test F | best single run test F | pixel classifier "
        "| central ellipse | Itti-Koch | committee ms/image | single ms/image | pixel classifier ms/image |"
    )
    print("|---" * 10 + "|")
    rows = []
    for fold in sorted({r.group for r in folder.runs()}):
        summary = read_json(folder.committee_folder(fold).summary_json, what="committee summary")
        committee = load_program_file(folder.committee_folder(fold).best.with_suffix(".json"))
        single = load_program_file(folder.ranked_runs(fold)[0].program)
        stems = train_test(mapping, fold)[1]
        images = [dataset.subset(stems).load(i, resolution=resolution)[0] for i in range(len(stems))]
        committee_detector = ADSDetector("committee", committee=committee)
        committee_ms = cpu_ms_per_item(committee_detector.detect, images, repeat=TIMING_REPEATS)
        single_ms = cpu_ms_per_item(
            ADSDetector("single", program=single.program, params=single.params).detect, images, repeat=TIMING_REPEATS
        )
        base = baselines.loc[fold]
        members = ", ".join(f"{r} × {w}" for r, w in zip(summary["members"], summary["weights"]))
        row = [
            summary["test_f"],
            summary["single_test_f"],
            base.get("pixel_classifier_test_f", np.nan),
            base.ellipse_test_f,
            base.itti_test_f,
            committee_ms,
            single_ms,
            base.get("pixel_classifier_ms_per_image", np.nan),
        ]
        rows.append(row)
        cells = [f"{v:.3f}" for v in row[:5]] + [f"{v:.1f}" for v in row[5:]]
        print(f"| {fold} | {members}; {committee.proto_threshold:g} | " + " | ".join(cells) + " |")
    means = np.mean(rows, axis=0)
    cells = [f"**{means[0]:.3f}**"] + [f"{v:.3f}" for v in means[1:5]] + [f"{v:.1f}" for v in means[5:]]
    print("| **mean** | | " + " | ".join(cells) + " |")
    final = read_json(folder.committee_folder(FINAL).summary_json, what="committee summary")
    members = ", ".join(f"{r} × {w}" for r, w in zip(final["members"], final["weights"]))
    print(
        f"\nFinal runs' committee ({members}): F {final['train_f']:.4f} on every item, the best final run "
        f"{final['single_train_f']:.4f}; handed on: {final['handed_on']}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
