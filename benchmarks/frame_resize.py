"""CPU ms of the ways to bring an 854x480 frame to a taught model's 214x120, and whether each gives
the exact image of the one the taught tracker uses (INTER_AREA).

    python benchmarks/frame_resize.py
    python benchmarks/frame_resize.py --sequence davis2016-cows --repeats 5

On the sequence's frames (decoded once, not timed), one OpenCV thread, the best of ``repeats``:
INTER_AREA (the tracker's), INTER_AREA into an output array kept from frame to frame, INTER_LINEAR,
and an exact 2x area step (427x240) followed by INTER_AREA; for each, the share of pixels that differ
from INTER_AREA's and the largest difference.
"""

from __future__ import annotations

import argparse
import os
import time

import cv2
import numpy as np
from _common import machine

from brainprog.datasets.videos import open_video
from brainprog.paths import shared_data_dir

SIZE = (214, 120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sequence", default="davis2016-cows")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    frames = [frame.rgb for frame in open_video(shared_data_dir() / "videos" / args.sequence)]
    kept = np.empty((SIZE[1], SIZE[0], 3), np.uint8)
    half = (round(frames[0].shape[1] / 2), round(frames[0].shape[0] / 2))
    ways = {
        "INTER_AREA": lambda rgb: cv2.resize(rgb, SIZE, interpolation=cv2.INTER_AREA),
        "INTER_AREA into a kept array": lambda rgb: cv2.resize(rgb, SIZE, dst=kept, interpolation=cv2.INTER_AREA),
        "INTER_LINEAR": lambda rgb: cv2.resize(rgb, SIZE, interpolation=cv2.INTER_LINEAR),
        "2x area, then INTER_AREA": lambda rgb: cv2.resize(
            cv2.resize(rgb, half, interpolation=cv2.INTER_AREA), SIZE, interpolation=cv2.INTER_AREA
        ),
    }
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f}; {len(frames)} frames of {args.sequence}\n")
    print("| way | CPU ms a frame | pixels differing from INTER_AREA's | largest difference |\n|---|---|---|---|")
    exact = [ways["INTER_AREA"](rgb).copy() for rgb in frames]
    for name, way in ways.items():
        best = np.inf
        for _ in range(args.repeats):
            started = time.thread_time()
            for rgb in frames:
                way(rgb)
            best = min(best, (time.thread_time() - started) / len(frames) * 1000)
        differences = [np.abs(way(rgb).astype(int) - reference) for rgb, reference in zip(frames, exact)]
        share = np.mean([np.count_nonzero(d) / d.size for d in differences])
        print(f"| {name} | {best:.2f} | {share:.1%} | {max(int(d.max()) for d in differences)} |")


if __name__ == "__main__":
    main()
