"""Frames per second of the taught tracker and OpenCV's trackers, side by side on the same frames.

For each sequence (854x480 DAVIS frames, decoded once and not timed): teach a model on frames 0-9
(10 s of evolution, seed 2027), start every tracker at frame 9's truth box, then give each frame
to each tracker in turn, timing each call's wall and CPU time (OpenCV on one thread). On a shared
machine the ratios (taught / CSRT) are the measure to compare; the absolute fps move with the load.
The taught tracker's frame is also split: the CPU ms of its full-frame resize to the model's resolution
and of its maps (back-projection and both programs, ``Attention.maps``), each timed apart on the same
frames, and the rest (locating, sizing, the appearance update, the mask at frame size).

    python benchmarks/tracker_fps.py
    python benchmarks/tracker_fps.py --sequences blackswan cows
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from brainprog.datasets.videos import open_video  # noqa: E402
from brainprog.protocol.teaching import read_teaching_frames, teach  # noqa: E402
from brainprog.tracking.attention import Attention  # noqa: E402
from brainprog.tracking.trackers import make_tracker  # noqa: E402

OPENCV = ("csrt", "kcf", "mil", "mosse")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--videos", type=Path, default=Path(__file__).resolve().parents[2] / "shared/data/videos")
    parser.add_argument("--sequences", nargs="+", default=["blackswan", "car-shadow", "cows"])
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    print(f"Machine: {machine()}; load {os.getloadavg()[0]:.1f} at the start\n")
    totals: dict[str, list[float]] = {}
    stages: dict[str, float] = {}
    for name in args.sequences:
        source = open_video(args.videos / f"davis2016-{name}")
        frames = list(source)
        model = teach(read_teaching_frames(source, tuple(range(10))), budget_seconds=10.0, seed=2027, jobs=1)
        trackers = {"taught": make_tracker("open", attention=Attention(model))}
        trackers |= {label: make_tracker(label) for label in OPENCV}
        start = frames[9]
        for tracker in trackers.values():
            tracker.init(start.rgb, start.truth.box)
        wall = dict.fromkeys(trackers, 0.0)
        cpu = dict.fromkeys(trackers, 0.0)
        for frame in frames[10:]:
            for label, tracker in trackers.items():
                began, began_cpu = time.perf_counter(), time.thread_time()
                tracker.update(frame.rgb)
                wall[label] += time.perf_counter() - began
                cpu[label] += time.thread_time() - began_cpu
        count = len(frames) - 10
        attention = Attention(model)
        resolution = tuple(model.resolution)
        began = time.thread_time()
        smalls = [cv2.resize(frame.rgb, resolution, interpolation=cv2.INTER_AREA) for frame in frames[10:]]
        stages["resize"] = stages.get("resize", 0.0) + time.thread_time() - began
        began = time.thread_time()
        for small in smalls:
            attention.maps(small)
        stages["maps"] = stages.get("maps", 0.0) + time.thread_time() - began
        line = f"{name:20s} {count} frames:"
        for label in trackers:
            totals.setdefault(label, [0.0, 0.0, 0])
            totals[label][0] += wall[label]
            totals[label][1] += cpu[label]
            totals[label][2] += count
            line += f"  {label} {count / wall[label]:.1f} fps ({count / cpu[label]:.1f} per CPU s)"
        print(line, flush=True)
    print("\n| tracker | fps (wall) | fps (per CPU second) | CPU ms per frame | CPU per frame ÷ taught's |")
    print("|---|---|---|---|---|")
    taught_cpu = totals["taught"][1] / totals["taught"][2]
    for label, (seconds, cpu_seconds, count) in totals.items():
        per = cpu_seconds / count
        print(
            f"| {label} | {count / seconds:.1f} | {count / cpu_seconds:.1f} | {1000 * per:.2f} | "
            f"{per / taught_cpu:.2f}x |"
        )
    resize, maps = (1000 * stages[name] / totals["taught"][2] for name in ("resize", "maps"))
    print(
        f"\ntaught tracker per frame: {1000 * taught_cpu:.2f} CPU ms = full-frame resize {resize:.2f} + maps "
        f"{maps:.2f} + the rest {1000 * taught_cpu - resize - maps:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
