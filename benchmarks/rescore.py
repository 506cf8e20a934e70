"""Re-score the checked-in programs that read an above-mean kernel (thresh, perim, skeleton) with ``brainprog score``.

The kernels compare each pixel with the image mean; that mean is taken in float64 since the
float32 one could round below a constant image's value and put every pixel above it. Only programs
with one of these kernels in a tree their EFI reads can score differently: this finds them among the
cross-validation runs of every checked-in image protocol result (``results/*/fold*/run*/best.json``),
re-scores each on its run's test fold with ``brainprog score`` (this checkout's kernels) and prints the
difference to the test F the run recorded (the float32 mean). Every other program's score is unchanged
by construction (no kernel it runs changed).

    python benchmarks/rescore.py
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from brainprog.paths import checkout_root  # noqa: E402
from brainprog.programs.files import load_single_program  # noqa: E402
from brainprog.programs.trees import CM_OF_KIND, used_maps  # noqa: E402

KERNELS = {"thresh", "perim", "skeleton"}


def reads_an_above_mean_kernel(path: Path) -> list[str]:
    """The above-mean kernels in the trees the program's EFI reads."""
    program = load_single_program(path, use="to re-score").program
    used = used_maps(program.tree("EFI"))
    kinds = ["EFI", *(kind for kind, cm in CM_OF_KIND.items() if cm in used)]
    return sorted({node.name for kind in kinds for node in program.tree(kind) if node.name in KERNELS})


def main() -> int:
    root = checkout_root()
    shared = root.parent / "shared" / "data"
    print(f"Machine: {machine()}\n")
    print("| run | kernels | recorded test F | re-scored | difference |\n|---|---|---|---|---|")
    checked = 0
    for path in sorted((root / "results").glob("*/fold*/run*/best.json")):
        experiment = json.loads((path.parents[2] / "experiment.json").read_text())["config"]
        if experiment["data"].get("kind", "images") != "images":
            continue
        checked += 1
        kernels = reads_an_above_mean_kernel(path)
        if not kernels:
            continue
        summary = json.loads((path.parent / "summary.json").read_text())
        images = experiment["data"]["path"].replace("{shared}", str(shared))
        command = [sys.executable, "-m", "brainprog", "score", "--program", str(path), "--images", images]
        command += ["--folds", str(path.parents[2] / "folds.csv"), "--fold", str(summary["fold"]), "--json", "-"]
        scored = json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)
        name = path.relative_to(root / "results").parent
        difference = scored["mean_f"] - summary["test_f"]
        print(
            f"| {name} | {', '.join(kernels)} | {summary['test_f']:.4f} | {scored['mean_f']:.4f} | {difference:+.1e} |"
        )
    print(f"\n{checked} cross-validation runs of image protocols checked.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
