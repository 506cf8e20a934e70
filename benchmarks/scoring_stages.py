"""Where the scoring time of one evolution run goes, stage by stage (one process, wall seconds).

    python benchmarks/scoring_stages.py                   # fold 0, run 0 of horse_5fold, --jobs 1
    python benchmarks/scoring_stages.py --config experiments/horse_5fold.toml --repeats 2

The run is ``brainprog evolve`` in this process, with a timer around each stage of
``brainprog.evolution.fitness``: the visual-map trees and their conspicuity maps (CMs), the colour
terminals stacked for them, the EFI terminals, the EFIs, the proto-objects and their metrics. The
timers cost a few microseconds per call. To compare two commits, run this script with ``PYTHONPATH``
set to an extracted tree of the other one, alternately.
"""

from __future__ import annotations

import argparse
import collections
import os
import tempfile
import time
from pathlib import Path

from _common import machine
from protocol_speed import protocol_config

from brainprog.ads import saliency, skeleton
from brainprog.cli.main import main as brainprog_main
from brainprog.evolution import fitness
from brainprog.paths import checkout_root

STAGES = {
    "score": "scoring, in all",
    "visual_maps": "visual-map trees and their CMs",
    "conspicuity": "  of which the centre-surround (CMs)",
    "colour_stacks": "  of which the colour terminals, stacked",
    "efi_terminals": "EFI terminals (CM stacks and derivatives)",
    "efi": "EFIs",
    "proto_objects": "proto-objects",
    "metrics": "F, peak and centroid of each proto-object",
}


def timed(seconds: collections.Counter, key: str, function):
    """``function`` with its wall seconds added to ``seconds[key]`` at every call."""

    def wrapper(*args, **kwargs):
        started = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            seconds[key] += time.perf_counter() - started

    return wrapper


def instrument(seconds: collections.Counter) -> None:
    """Put a timer around each stage of :data:`STAGES` (for the rest of this process)."""
    fitness._score_shard = timed(seconds, "score", fitness._score_shard)
    fitness._visual_map_cms = timed(seconds, "visual_maps", fitness._visual_map_cms)
    saliency.StreamParams.conspicuity = timed(seconds, "conspicuity", saliency.StreamParams.conspicuity)
    fitness._StackedTerminals.__getitem__ = timed(seconds, "colour_stacks", fitness._StackedTerminals.__getitem__)
    fitness._terminal_stack = timed(seconds, "efi_terminals", fitness._terminal_stack)
    fitness._stacked_saliency = timed(seconds, "efi", fitness._stacked_saliency)
    skeleton.proto_regions = timed(seconds, "proto_objects", skeleton.proto_regions)
    fitness._stack_metrics = timed(seconds, "metrics", fitness._stack_metrics)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=checkout_root() / "experiments" / "horse_5fold.toml")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.1f}")
    runs = []
    seconds = collections.Counter()
    instrument(seconds)
    with tempfile.TemporaryDirectory(prefix="brainprog-stages-") as scratch:
        config = protocol_config(
            args.config, full=False, out=Path(scratch), name="stages.toml", extra="pixel_classifier = false"
        )
        for repeat in range(args.repeats):
            seconds.clear()
            out = Path(scratch) / f"run{repeat}"
            code = brainprog_main(["evolve", str(config), "--out", str(out), "--jobs", "1", "--quiet"])
            if code:
                raise SystemExit(code)
            runs.append(dict(seconds))
    print(f"config: {args.config.name} (fold 0, run 0), jobs 1\n")
    print("| stage | " + " | ".join(f"s (repeat {i})" for i in range(len(runs))) + " |")
    print("|---|" + "---|" * len(runs))
    for key, label in STAGES.items():
        print(f"| {label} | " + " | ".join(f"{run.get(key, 0.0):.2f}" for run in runs) + " |")
    print(f"\nload average at end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
