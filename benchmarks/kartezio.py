"""Kartezio (a peer Cartesian-GP toolkit, PyPI ``kartezio``) against brainprog on the horse folds.

Kartezio runs as an external benchmark only, in a virtual environment of its own that this
script creates outside the repository (default ``~/.cache/brainprog/kartezio-venv``, or
``--venv``; it needs numpy < 2.4 and opencv-python < 5, brainprog's venv has neither). Its
licence is non-commercial: nothing of it is vendored or copied; ``_kartezio_worker.py`` drives
its Python API with arrays (its ``readers.py`` is broken in the release, so it is not used).

Both systems get, per fold of the 5 horse folds of ``horse_5fold`` (``fold_seed`` 0, 160x120),
the same wall-clock budget of evolution on one core (``--budget`` seconds each, one after the
other, fold by fold, so both see the same load); each is scored on the test fold by brainprog's own F-measure
(:func:`brainprog.metrics.f_measure`: Kartezio's predicted masks, brainprog's proto-objects).
Image evaluations per second are each system's own count over its evolution time.

    python benchmarks/kartezio.py --budget 60 --out results/kartezio
    python benchmarks/kartezio.py --evals-per-second --resolution 320x240   # last line: kartezio_evals_per_s=...

When the environment cannot be built (no network, pip fails) the script prints one line
saying why and exits 0 without measuring.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from brainprog.datasets.folds import folds_for, train_test  # noqa: E402
from brainprog.datasets.images import ImageSet  # noqa: E402
from brainprog.metrics import f_measure  # noqa: E402

REQUIREMENTS = ("kartezio==1.0.2", "numpy<2.4", "opencv-python<5")
"""What Kartezio's environment gets (the release measured; its own pins)."""
WORKER = Path(__file__).resolve().parent / "_kartezio_worker.py"
HORSES = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "images" / "weizmann_horse"


def default_venv() -> Path:
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "brainprog" / "kartezio-venv"


def kartezio_python(venv: Path) -> tuple[Path | None, str]:
    """The venv's interpreter with Kartezio importable, creating the venv if needed; (None, why) on failure."""
    python = venv / "bin" / "python"
    probe = [str(python), "-P", "-c", "import kartezio, numpy, cv2; print(numpy.__version__, cv2.__version__)"]
    if python.is_file() and subprocess.run(probe, capture_output=True).returncode == 0:
        return python, ""
    print(f"creating Kartezio's environment in {venv} ({', '.join(REQUIREMENTS)}) ...", flush=True)
    steps = ([sys.executable, "-m", "venv", str(venv)], [str(python), "-m", "pip", "install", "-q", *REQUIREMENTS])
    for step in steps:
        done = subprocess.run(step, capture_output=True, text=True)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["no message"])[-1]
            return None, f"{' '.join(step[:4])} ... failed: {last}"
    checked = subprocess.run(probe, capture_output=True, text=True)
    if checked.returncode != 0:
        return None, f"kartezio does not import: {(checked.stderr.strip().splitlines() or ['?'])[-1]}"
    return python, ""


def run_worker(python: Path, fold_file: Path, out_file: Path, *extra: str) -> dict:
    """Run the worker in Kartezio's venv; its outputs as a dict of arrays."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1"}
    done = subprocess.run(
        [str(python), "-P", str(WORKER), str(fold_file), str(out_file), *extra], capture_output=True, text=True, env=env
    )
    if done.returncode != 0:
        raise RuntimeError(f"Kartezio's worker failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}")
    with np.load(out_file) as data:
        return {key: data[key] for key in data.files}


def load(image_set: ImageSet, stems, resolution) -> tuple[np.ndarray, np.ndarray]:
    index = {stem: i for i, stem in enumerate(image_set.stems)}
    pairs = [image_set.load(index[stem], resolution=resolution) for stem in stems]
    return np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])


def evals_per_second(python: Path, image_set: ImageSet, resolution, *, images: int, pipelines: int) -> float:
    """Kartezio's uncached image evaluations per second: random pipelines decoded on ``images`` images
    (the arrays cross to its environment through a temporary folder)."""
    x, y = load(image_set, image_set.stems[:images], resolution)
    with tempfile.TemporaryDirectory(prefix="brainprog-kartezio-") as scratch:
        fold_file = Path(scratch) / "evals.npz"
        np.savez(fold_file, train_x=x, train_y=y.astype(np.uint8), test_x=x[:1])
        result = run_worker(python, fold_file, Path(scratch) / "evals_out.npz", "--evals-only", str(pipelines))
    return float(result["image_evaluations"]) / float(result["seconds"])


def brainprog_fold(data: Path, resolution, budget: float, seed: int, fold: int, out: Path) -> dict:
    """brainprog's horse_5fold_better settings, one run on test fold ``fold``, ``budget`` seconds of
    evolution on one core; the run's summary."""
    import brainprog

    config = {
        "name": f"kartezio_peer_fold{fold}",
        "seed": seed,
        "data": {"path": str(data), "resolution": list(resolution), "folds": 5, "fold_seed": 0},
        "protocol": {"runs_per_fold": 1, "test_folds": [fold]},
        "gp": {
            "population": 30,
            "generations": 100000,
            "selection": "downsampled_lexicase",
            "lexicase_sample": 0.2,
            "budget_seconds": budget,
        },
    }
    folder = brainprog.evolve(config, out=out / f"brainprog_fold{fold}", jobs=1)
    return json.loads((folder.root / f"fold{fold}" / "run0" / "summary.json").read_text())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=HORSES)
    parser.add_argument("--venv", type=Path, default=None, help="Kartezio's environment (default ~/.cache/brainprog/)")
    parser.add_argument("--budget", type=float, default=60.0, help="seconds of evolution per fold, each system")
    parser.add_argument("--resolution", default="160x120", help="WxH of the images (default 160x120)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--folds", type=int, nargs="*", default=list(range(5)))
    parser.add_argument("--evals-per-second", action="store_true", help="only time Kartezio's uncached evaluations")
    parser.add_argument("--out", type=Path, default=Path("results/kartezio"))
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    resolution = (width, height)
    python, why = kartezio_python(args.venv or default_venv())
    if python is None:
        print(f"kartezio benchmark skipped: {why}")
        return 0
    image_set = ImageSet.open(args.data)
    if args.evals_per_second:
        rate = evals_per_second(python, image_set, resolution, images=20, pipelines=50)
        print(f"machine: {machine()}; 50 random Kartezio pipelines (30 nodes) on 20 horses at {width}x{height}")
        print(f"kartezio_evals_per_s={rate:.1f}")
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    folds = folds_for(image_set, k=5, seed=0, path=args.out / "folds.csv")
    rows = []
    for fold in args.folds:
        train, test = train_test(folds, fold)
        train_x, train_y = load(image_set, train, resolution)
        test_x, test_y = load(image_set, test, resolution)
        fold_file = args.out / f"fold{fold}.npz"
        np.savez(fold_file, train_x=train_x, train_y=train_y.astype(np.uint8), test_x=test_x)
        began = time.perf_counter()
        result = run_worker(
            python,
            fold_file,
            args.out / f"fold{fold}_kartezio.npz",
            "--budget",
            str(args.budget),
            "--seed",
            str(args.seed + fold),
        )
        wall = time.perf_counter() - began
        fold_file.unlink()
        scores = [f_measure(mask.astype(bool), truth)[0] for mask, truth in zip(result["test_masks"], test_y)]
        rows.append(
            {
                "fold": fold,
                "kartezio_test_f": float(np.mean(scores)),
                "kartezio_train_iou": float(result["train_iou"]),
                "kartezio_seconds": float(result["seconds"]),
                "kartezio_generations": int(result["generations"]),
                "kartezio_evals_per_s": float(result["image_evaluations"]) / float(result["seconds"]),
                "kartezio_wall_seconds": round(wall, 1),
            }
        )
        summary = brainprog_fold(args.data, resolution, args.budget, args.seed, fold, args.out)
        rows[-1].update(
            {
                "brainprog_test_f": summary["test_f"],
                "brainprog_train_f": summary["train_f"],
                "brainprog_seconds": summary["evolution_seconds"],
                "brainprog_generations": summary["generations_run"],
                "brainprog_evals_per_s": summary["image_evaluations"] / summary["evolution_seconds"],
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    (args.out / "kartezio.json").write_text(json.dumps(rows, indent=1) + "\n")
    keys = ("test_f", "seconds", "generations", "evals_per_s")
    lines = [
        f"Machine: {machine()}; {len(rows)} horse folds at {width}x{height}, {args.budget:g} s of evolution "
        f"per fold and system, one core each, seed {args.seed}",
        "",
        "| system | test F (mean ± σ over folds) | evolution s/fold | generations/fold | image evaluations/s |",
        "|---|---|---|---|---|",
    ]
    for system in ("brainprog", "kartezio"):
        values = {key: [row[f"{system}_{key}"] for row in rows] for key in keys}
        spread = statistics.stdev(values["test_f"]) if len(rows) > 1 else 0.0
        lines.append(
            f"| {system} | {statistics.mean(values['test_f']):.3f} ± {spread:.3f} | "
            f"{statistics.mean(values['seconds']):.1f} | {statistics.mean(values['generations']):.0f} | "
            f"{statistics.mean(values['evals_per_s']):.0f} |"
        )
    (args.out / "kartezio.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
