"""The object's mask estimated from its box, against the true mask (benchmarks/RESULTS.md, "Teach from one box").

For every shared DAVIS sequence and every frame asked (``--frames``, default frame 0), the truth
mask's bounding box stands for the box a user draws; each method of
:data:`brainprog.tracking.box_masks.MASK_METHODS` estimates the object's mask inside it, scored by
IoU (DAVIS J) against the true mask, with the milliseconds it took.

    python benchmarks/box_masks.py
    python benchmarks/box_masks.py --frames 0 5 9
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from brainprog.datasets.videos import open_video  # noqa: E402
from brainprog.metrics import region_scores  # noqa: E402
from brainprog.tracking.box_masks import MASK_METHODS, estimate_mask  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--videos", type=Path, default=Path(__file__).resolve().parents[2] / "shared/data/videos")
    parser.add_argument("--frames", type=int, nargs="+", default=[0])
    args = parser.parse_args(argv)
    sequences = sorted(p for p in args.videos.iterdir() if p.name.startswith("davis2016-"))
    print(f"Machine: {machine()}; frames {args.frames}\n")
    print("| sequence | " + " | ".join(MASK_METHODS) + " |")
    print("|---" * (len(MASK_METHODS) + 1) + "|")
    table = {method: [] for method in MASK_METHODS}
    seconds = {method: [] for method in MASK_METHODS}
    for path in sequences:
        wanted = set(args.frames)
        cells = {method: [] for method in MASK_METHODS}
        for frame in open_video(path):
            if frame.index not in wanted:
                continue
            for method in MASK_METHODS:
                began = time.perf_counter()
                mask = estimate_mask(frame.rgb, frame.truth.box, method=method)
                seconds[method].append(time.perf_counter() - began)
                cells[method].append(region_scores(mask, frame.truth.mask)["iou"])
        for method in MASK_METHODS:
            table[method] += cells[method]
        name = path.name.removeprefix("davis2016-")
        print(f"| {name} | " + " | ".join(f"{np.mean(cells[m]):.3f}" for m in MASK_METHODS) + " |")
    print("| **mean** | " + " | ".join(f"**{np.mean(table[m]):.3f}**" for m in MASK_METHODS) + " |")
    print("| ms per box | " + " | ".join(f"{1000 * np.median(seconds[m]):.1f}" for m in MASK_METHODS) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
