"""What a small evolve waits for beside evolving: the job's wall time against its evolution time.

    python benchmarks/baselines_wait.py [--images DIR] [--repeats N]

The job: 2 test folds x 1 run, population 30, 15 generations, 160x120, ``--jobs 1`` (default data: the
245 shared Weizmann horses), run by the real CLI with ``protocol.pixel_classifier`` unset (the default: not
trained on a job this small) and ``= true`` (trained on each test fold). Per setting and repeat: the wall
seconds of ``brainprog evolve``, the evolution seconds of its runs (summary.json) and their ratio.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine

from brainprog.paths import shared_data_dir

CONFIG = """name = "small"
seed = 2026
[data]
kind = "images"
path = "{images}"
resolution = [160, 120]
folds = 5
fold_seed = 0
[protocol]
runs_per_fold = 1
test_folds = [0, 1]
{pixel_classifier}
[gp]
population = 30
generations = 15
"""


def run_job(images: Path, folder: Path, pixel_classifier: str) -> tuple[float, float]:
    """Wall and evolution seconds of one ``brainprog evolve`` of the job in ``folder``."""
    config = folder / "job.toml"
    config.write_text(CONFIG.format(images=images, pixel_classifier=pixel_classifier))
    out = folder / "out"
    started = time.perf_counter()
    argv = [sys.executable, "-m", "brainprog", "evolve", str(config), "--out", str(out), "--jobs", "1", "--quiet"]
    subprocess.run(argv, check=True, capture_output=True)
    wall = time.perf_counter() - started
    evolution = sum(json.loads(p.read_text())["evolution_seconds"] for p in out.glob("fold*/run*/summary.json"))
    return wall, evolution


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    shared = shared_data_dir()
    parser.add_argument("--images", type=Path, default=shared / "images" / "weizmann_horse" if shared else None)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    if args.images is None:
        sys.exit("no --images given and ../shared/data is not available")
    print(f"machine: {machine()}; images: {args.images}\n")
    print("| protocol.pixel_classifier | repeat | wall s | evolution s | wall / evolution |\n|---|---|---|---|---|")
    for label, line in (("unset (default)", ""), ("true", "pixel_classifier = true")):
        for repeat in range(args.repeats):
            with tempfile.TemporaryDirectory() as scratch:
                wall, evolution = run_job(args.images, Path(scratch), line)
            print(f"| {label} | {repeat} | {wall:.1f} | {evolution:.1f} | {wall / evolution:.2f} |", flush=True)


if __name__ == "__main__":
    main()
