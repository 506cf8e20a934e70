"""Appearance colour space and bins of taught models, on the shared DAVIS sequences (benchmarks/RESULTS.md).

For every sequence: teach a model on frames 0..T-1 (as ``brainprog teach`` does), then refit its
appearance model in c1c2c3 (papers/000) and HSV with 8, 16 and 32 bins a channel, relearn the
centroid offsets, and score ``td`` (the back-projection alone) and ``fixed`` (with the taught
bottom-up program) from frame T.

    python benchmarks/appearance_spaces.py --teach 10
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from teach_track import Decoded  # noqa: E402

from brainprog.protocol.teaching import read_teaching_frames, teach  # noqa: E402
from brainprog.tracking.appearance import AppearanceModel  # noqa: E402
from brainprog.tracking.attention import Attention, box_offset  # noqa: E402
from brainprog.tracking.scoring import evaluate  # noqa: E402
from brainprog.tracking.trackers import make_tracker  # noqa: E402

CONFIGS = (("hsv", 8), ("hsv", 16), ("hsv", 32), ("c1c2c3", 8), ("c1c2c3", 16), ("c1c2c3", 32))
MODES = ("td", "fixed")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--videos", type=Path, default=Path("/work/shared/data/videos"))
    parser.add_argument("--teach", type=int, default=10)
    parser.add_argument("--budget", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=2027)
    args = parser.parse_args(argv)
    results: dict = {}
    for path in sorted(p for p in args.videos.iterdir() if p.name.startswith("davis2016-")):
        source = Decoded(path)
        frames = read_teaching_frames(source, tuple(range(args.teach)))
        model = teach(frames, budget_seconds=args.budget, seed=args.seed, jobs=1)
        line = f"{source.name:30s}"
        for space, bins in CONFIGS:
            refit = replace(
                model,
                appearance=AppearanceModel.fit(frames.images, frames.masks, space=space, bins=bins),
                offsets=dict(model.offsets),
            )
            for mode in MODES:
                combination = replace(refit.combination, mode=mode)
                attention = Attention(refit, combination=combination)
                combined = [attention.combine(attention.maps(image)) for image in frames.images]
                refit.box_offsets[mode] = box_offset(
                    combined, frames.scaled_boxes, gate=refit.gate, localisation=refit.localisation
                )
                tracker = make_tracker("open", attention=Attention(refit, combination=combination))
                _, summary = evaluate(tracker, source, start_frame=args.teach)
                results.setdefault((space, bins, mode), []).append(
                    (summary["inside_rate"], summary["centroid_precision_20px"])
                )
                line += f" {summary['inside_rate']:.2f}/{summary['centroid_precision_20px']:.2f}"
        print(line, flush=True)
    print("\n| space | bins | combination | inside_rate | centroid_precision_20px |\n|---|---|---|---|---|")
    for (space, bins, mode), values in results.items():
        mean = np.asarray(values).mean(axis=0)
        print(f"| {space} | {bins} | {mode} | {mean[0]:.3f} | {mean[1]:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
