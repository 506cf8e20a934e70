"""CPU ms of the DAVIS boundary measure (``brainprog.metrics.boundary_f``) per 854x480 frame, this
checkout against an earlier commit, side by side, with the same values.

    python benchmarks/boundary_speed.py
    python benchmarks/boundary_speed.py --reference 2e754c1 --sequence davis2016-cows --repeats 5

For each tree in turn (alternating, ``repeats`` times; each in a subprocess run from the scratch
folder with that tree on PYTHONPATH), every truth mask of the sequence is scored against itself
moved 7 px right and against the next frame's mask, on one OpenCV thread; the best repeat is kept.
The last line is ``speedup=<reference ms / current ms>``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from _common import extract, machine

from brainprog.paths import checkout_root, shared_data_dir

DEFAULT_REFERENCE = "2e754c1"

CHILD = """
import json, sys, time
import cv2
import numpy as np
from brainprog.datasets.videos import open_video
from brainprog.metrics import boundary_f

cv2.setNumThreads(1)
truths = [frame.truth.mask for frame in open_video(sys.argv[1])]
pairs = [(np.roll(m, 7, axis=1), m) for m in truths] + list(zip(truths[1:], truths))
started = time.thread_time()
values = [boundary_f(predicted, truth) for predicted, truth in pairs]
print(json.dumps({"ms": (time.thread_time() - started) / len(pairs) * 1000, "values": values}))
"""


def measure(source: Path, sequence: Path, scratch: Path) -> dict:
    """ms per pair and the values, from the tree at ``source``."""
    env = dict(os.environ, PYTHONPATH=str(source))
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(sequence)], env=env, cwd=scratch, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", default=DEFAULT_REFERENCE, help="commit to compare with")
    parser.add_argument("--sequence", default="davis2016-cows")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    sequence = shared_data_dir() / "videos" / args.sequence
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="brainprog-boundary-") as scratch:
        scratch = Path(scratch)
        sources = {args.reference: extract(args.reference, scratch), "current": checkout_root()}
        found = {name: [] for name in sources}
        for _ in range(args.repeats):
            for name, source in sources.items():
                found[name].append(measure(source, sequence, scratch))
        best = {name: min(run["ms"] for run in runs) for name, runs in found.items()}
        same = found[args.reference][0]["values"] == found["current"][0]["values"]
        pairs = len(found["current"][0]["values"])
        for name in sources:
            print(f"{name}: {best[name]:.2f} CPU ms per boundary F ({pairs} mask pairs of {args.sequence})")
        print(f"the same values from both: {'yes' if same else 'NO'}")
        print(f"load average at end {os.getloadavg()[0]:.1f}")
        print(f"speedup={best[args.reference] / best['current']:.2f}")


if __name__ == "__main__":
    main()
