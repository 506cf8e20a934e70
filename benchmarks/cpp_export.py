"""ms per 854x480 frame: the Python engine, the standalone Python export and the C++ export, side by side.

    python benchmarks/cpp_export.py [--repeat N] [--frames DIR] [--out FILE.json]

The same programs (table7, run at the frame's size, the handed-on horse program
results/horse_5fold_prior/best.json, run at its 160x120, and the committee of the five per-fold best runs
of results/horse_5fold_prior, rule mean, at 160x120) on the same frames (default: the sample's 25
DAVIS blackswan frames, 854x480), one OpenCV thread each (``cv2.setNumThreads(1)``,
``OPENCV_FOR_THREADS_NUM=1``). A pass times the detection of every frame, decoded beforehand;
the three are measured in turn within each pass, and each gets its fastest pass, by wall time and, apart,
by CPU time (steadier beside other jobs). The C++ program is built with its CMakeLists.txt (Release,
``NATIVE`` on: ``-march=native``) and times itself (``--frames``: detection only). The C++
proto-objects are checked against the engine's on the same frames (IoU, peak distance).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import machine  # noqa: E402
from brainprog import paths  # noqa: E402
from brainprog.datasets.readers import read_rgb  # noqa: E402
from brainprog.programs.committee import Committee  # noqa: E402
from brainprog.programs.export import export_loaded  # noqa: E402
from brainprog.programs.files import load_program_file, save_committee_file  # noqa: E402
from brainprog.protocol.results import ResultsFolder  # noqa: E402
from brainprog.tracking.detectors import load_program_source, resolve_detector  # noqa: E402

HORSE = ROOT / "results" / "horse_5fold_prior"
PROGRAMS = {"table7": "table7", "horse_5fold best": str(HORSE / "best.json")}
COMMITTEE = "horse_5fold committee of 5"
"""The committee row: written into the scratch folder from the per-fold best runs of ``HORSE``."""


def write_committee(path: Path) -> Path:
    """The committee of the per-fold best runs of ``HORSE`` (by training F), rule mean, at 160x120."""
    members = [load_program_file(run.program) for run in ResultsFolder(HORSE).best_per_fold().values()]
    return save_committee_file(path, Committee(members, meta={"resolution": [160, 120]}))


def build_cpp(loaded, folder: Path) -> Path:
    """Export (a program or a committee) as C++ into ``folder`` and build it with its CMakeLists.txt; the
    executable."""
    export_loaded(loaded, "cpp", folder / "best.cpp")
    for step in (
        ["cmake", "-S", str(folder), "-B", str(folder / "build")],
        ["cmake", "--build", str(folder / "build")],
    ):
        subprocess.run(step, check=True, capture_output=True)
    return folder / "build" / "best"


def standalone_module(loaded, folder: Path):
    """The standalone Python export, imported from its file (the benchmark runs exported code)."""
    path = export_loaded(loaded, "python", folder / "best.py")
    spec = importlib.util.spec_from_file_location(f"exported_{folder.name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def python_pass(detect, frames) -> tuple[float, float]:
    """ms per frame of ``detect`` over every frame: wall and CPU."""
    started, cpu = time.perf_counter(), time.process_time()
    for rgb in frames:
        detect(rgb)
    return 1e3 * (time.perf_counter() - started) / len(frames), 1e3 * (time.process_time() - cpu) / len(frames)


def cpp_pass(executable: Path, folder: Path, out: Path | None = None) -> tuple[float, float]:
    """ms per frame the C++ program reports for ``--frames folder`` (detection only): wall and CPU."""
    argv = [str(executable), "--frames", str(folder), *([str(out)] if out else [])]
    done = subprocess.run(
        argv, check=True, capture_output=True, text=True, env={**os.environ, "OPENCV_FOR_THREADS_NUM": "1"}
    )
    found = re.search(r"([\d.]+) ms per frame \(detection\), ([\d.]+) ms of CPU", done.stderr)
    return float(found.group(1)), float(found.group(2))


def agreement(detector, names, frames, out: Path) -> dict:
    """The C++ proto-objects (written to ``out``) against the engine's: worst IoU and peak distance."""
    ious, distances = [], []
    for name, rgb in zip(names, frames):
        expected = detector.detect(rgb)
        mask = cv2.imread(str(out / f"{Path(name).stem}.png"), cv2.IMREAD_UNCHANGED) == 255
        fields = (out / f"{Path(name).stem}.txt").read_text().split()
        ious.append(np.count_nonzero(mask & expected.proto_object) / np.count_nonzero(mask | expected.proto_object))
        distances.append(max(abs(int(fields[1]) - expected.peak[0]), abs(int(fields[2]) - expected.peak[1])))
    return {"min_iou": float(min(ious)), "max_peak_distance": int(max(distances))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="passes over the frames (default 5)")
    parser.add_argument("--frames", type=Path, default=paths.sample_dir() / "davis2016-blackswan" / "frames")
    parser.add_argument("--out", type=Path, help="also write the numbers as JSON")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    names = sorted(p.name for p in args.frames.iterdir() if p.suffix.lower() in (".jpg", ".png"))
    frames = [read_rgb(args.frames / name) for name in names]
    sizes = {f"{f.shape[1]}x{f.shape[0]}" for f in frames}
    load_before = os.getloadavg()
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        sources = {**PROGRAMS, COMMITTEE: str(write_committee(Path(tmp) / "committee.json"))}
        for label, source in sources.items():
            loaded = load_program_source(source)
            folder = Path(tmp) / label.replace(" ", "_")
            folder.mkdir()
            executable, module = build_cpp(loaded, folder), standalone_module(loaded, folder)
            detector = resolve_detector(source)
            times = {"engine": [], "standalone": [], "cpp": []}
            for _ in range(args.repeat):
                times["engine"].append(python_pass(detector.detect, frames))
                times["standalone"].append(python_pass(module.proto_object_as_evolved, frames))
                times["cpp"].append(cpp_pass(executable, args.frames))
            (folder / "out").mkdir()
            cpp_pass(executable, args.frames, folder / "out")
            best = {kind: min(wall for wall, _ in values) for kind, values in times.items()}
            cpu = {kind: min(used for _, used in values) for kind, values in times.items()}
            results[label] = {
                "resolution": loaded.meta.get("resolution") if loaded.meta else None,
                "ms": best,
                "cpu_ms": cpu,
                "passes": times,
                "cpp_vs_standalone": best["standalone"] / best["cpp"],
                "cpp_vs_engine": best["engine"] / best["cpp"],
                "cpu_cpp_vs_standalone": cpu["standalone"] / cpu["cpp"],
                **agreement(detector, names, frames, folder / "out"),
            }
    load_after = os.getloadavg()
    print(f"{machine()}; {len(frames)} frames ({', '.join(sorted(sizes))}); OpenCV {cv2.__version__} (Python)")
    print(f"load average {load_before[0]:.1f} before, {load_after[0]:.1f} after; fastest of {args.repeat} passes")
    print()
    print(
        "| program | runs at | engine (ms/frame) | standalone Python (ms/frame) | C++ (ms/frame) "
        "| C++ faster than standalone / engine | CPU ms/frame: standalone, C++ (ratio) "
        "| C++ vs engine: min IoU, max peak distance |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, r in results.items():
        at = "x".join(map(str, r["resolution"])) if r["resolution"] else "frame size"
        print(
            f"| {label} | {at} | {r['ms']['engine']:.2f} | {r['ms']['standalone']:.2f} | {r['ms']['cpp']:.2f} | "
            f"{r['cpp_vs_standalone']:.2f}x / {r['cpp_vs_engine']:.2f}x | "
            f"{r['cpu_ms']['standalone']:.2f}, {r['cpu_ms']['cpp']:.2f} ({r['cpu_cpp_vs_standalone']:.2f}x) | "
            f"{r['min_iou']:.4f}, {r['max_peak_distance']} px |"
        )
    if args.out:
        args.out.write_text(json.dumps({"machine": machine(), "load": [load_before, load_after], **results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
