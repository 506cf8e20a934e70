"""A committee of one fold's evolved programs, scored honestly on that fold's test images.

For each fold of ``results/horse_5fold_prior`` (its ``folds.csv``), the fold's runs (they share its
training images; none saw its test images) are ranked by training F; the committee of the k best
averages their max-normalised |SM| per test image (at the maps' own size: the runs share the
stream's settings), then takes the proto-object as the stream does,
scored by F against the masks at the protocol's 160x120. k = 1 is the fold's single best program
(its recorded test F). Prints the test F per fold and k, and the mean over folds per k.

    python benchmarks/committee.py
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from brainprog.ads import skeleton  # noqa: E402
from brainprog.ads.saliency import ImageTerminals  # noqa: E402
from brainprog.datasets.readers import read_mask, read_rgb  # noqa: E402
from brainprog.metrics import f_measure  # noqa: E402
from brainprog.paths import checkout_root  # noqa: E402
from brainprog.programs.files import load_program_file  # noqa: E402
from brainprog.programs.run import saliency  # noqa: E402

SIZE = (160, 120)


def _image(data: Path, item: str) -> tuple[np.ndarray, np.ndarray]:
    rgb = read_rgb(next((data / "images").glob(item + ".*")))
    mask = read_mask(next((data / "masks").glob(item + ".*"))).view(np.uint8)
    small = cv2.resize(rgb, SIZE, interpolation=cv2.INTER_AREA)
    return small, cv2.resize(mask, SIZE, interpolation=cv2.INTER_NEAREST).view(bool)


def _normalised_maps(program, params, images) -> np.ndarray:
    """Each image's |SM| at the map's own size, divided by its maximum (all zeros when it is 0)."""
    maps = []
    for rgb, _ in images:
        sm, _ = saliency(program, ImageTerminals(rgb), params, False)
        magnitude = np.abs(np.nan_to_num(sm)).astype(np.float32)
        peak = float(magnitude.max())
        maps.append(magnitude / peak if peak > 0 else magnitude)
    return np.stack(maps)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=checkout_root() / "results" / "horse_5fold_prior")
    parser.add_argument("--images", type=Path, default=checkout_root().parent / "shared/data/images/weizmann_horse")
    args = parser.parse_args(argv)
    folds = {row["item"]: int(row["fold"]) for row in csv.DictReader((args.results / "folds.csv").open())}
    print(f"Machine: {machine()}; {args.results}\n")
    table = {}
    for fold in sorted(set(folds.values())):
        runs = sorted((args.results / f"fold{fold}").glob("run*/best.json"))
        train_f = [json.loads((run.parent / "summary.json").read_text())["train_f"] for run in runs]
        ranked = [runs[i] for i in np.argsort(train_f)[::-1]]
        test = [_image(args.images, item) for item, f in sorted(folds.items()) if f == fold]
        loaded = [load_program_file(run) for run in ranked]
        maps = np.stack([_normalised_maps(p.program, p.params, test) for p in loaded])
        threshold = loaded[0].params.proto_threshold
        table[fold] = []
        for k in range(1, len(ranked) + 1):
            mean = maps[:k].mean(axis=0)
            scores = [
                f_measure(skeleton.proto_object(m, SIZE[::-1], threshold)[0], t)[0] for m, (_, t) in zip(mean, test)
            ]
            table[fold].append(float(np.mean(scores)))
    ks = len(next(iter(table.values())))
    print("| fold | " + " | ".join(f"k={k}" for k in range(1, ks + 1)) + " |\n" + "|---" * (ks + 1) + "|")
    for fold, row in table.items():
        print(f"| {fold} | " + " | ".join(f"{v:.3f}" for v in row) + " |")
    means = np.mean(list(table.values()), axis=0)
    print("| **mean** | " + " | ".join(f"**{v:.3f}**" for v in means) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
