"""Baselines on a whole image set (default: the 245 shared Weizmann horses, native size).

    python benchmarks/baselines.py [--images DIR]

Mean F / precision / recall of the Itti-Koch baseline for several proto-object thresholds
(the ADS default was chosen from this sweep) and of the central-ellipse floor.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from _common import machine

from brainprog.ads import skeleton
from brainprog.ads.itti import itti_saliency
from brainprog.ads.saliency import ImageTerminals, StreamParams
from brainprog.datasets.images import ImageSet
from brainprog.metrics import f_measure
from brainprog.paths import shared_data_dir
from brainprog.protocol.baselines import central_ellipse

THRESHOLDS = (0.2, 0.3, 0.4, 0.5, 0.6)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    shared = shared_data_dir()
    parser.add_argument("--images", type=Path, default=shared / "images" / "weizmann_horse" if shared else None)
    args = parser.parse_args()
    if args.images is None:
        sys.exit("no --images given and ../shared/data is not available")
    image_set = ImageSet.open(args.images)
    params = StreamParams()
    scores = {t: [] for t in THRESHOLDS}
    ellipse = []
    for index in range(len(image_set)):
        rgb, truth = image_set.load(index)
        sm, _ = itti_saliency(ImageTerminals(rgb), params)
        for threshold in THRESHOLDS:
            mask, _ = skeleton.proto_object(sm, truth.shape, threshold)
            scores[threshold].append(f_measure(mask, truth))
        ellipse.append(f_measure(central_ellipse(truth.shape), truth))
    print(f"machine: {machine()}; images: {args.images} (n={len(image_set)}, native size)\n")
    print("| detector | proto_threshold | mean F | mean precision | mean recall |\n|---|---|---|---|---|")
    for threshold, rows in scores.items():
        f, p, r = np.mean(rows, axis=0)
        mark = " (default)" if threshold == params.proto_threshold else ""
        print(f"| Itti-Koch | {threshold}{mark} | {f:.3f} | {p:.3f} | {r:.3f} |")
    f, p, r = np.mean(ellipse, axis=0)
    print(f"| central ellipse (half width, half height) | – | {f:.3f} | {p:.3f} | {r:.3f} |")


if __name__ == "__main__":
    main()
