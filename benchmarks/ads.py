"""Cost of the primitives and of the whole ADS, one core.

    python benchmarks/ads.py [--repeat N]

Per primitive at 640x480: the registered primitive (kernel + protection) next to the raw
NumPy/OpenCV kernel it wraps; OpenCV morphology next to scikit-image's; full ADS time per image
(Itti-Koch and random evolved-style programs) at 640x480 and at the horse set's median size.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from _common import best_time, machine  # noqa: E402
from skimage import morphology  # noqa: E402

from brainprog.ads.itti import itti_detect  # noqa: E402
from brainprog.ads.saliency import ImageTerminals  # noqa: E402
from brainprog.evolution.variation import random_program  # noqa: E402
from brainprog.primitives import CONSTANT, PRIMITIVES  # noqa: E402
from brainprog.programs.run import detect  # noqa: E402

SIZES = {"640x480": (480, 640), "horse median 251x197": (197, 251)}


def primitive_table(repeat: int) -> list[str]:
    rng = np.random.default_rng(0)
    image = rng.random((480, 640), dtype=np.float32)
    lines = ["| primitive | registered (ms) | raw kernel (ms) | overhead |", "|---|---|---|---|"]
    for name in sorted(PRIMITIVES):
        prim = PRIMITIVES[name]
        args = [0.39 if t == CONSTANT else image for t in prim.arg_types]
        wrapped = best_time(lambda: prim(*args), repeat=repeat)
        raw = best_time(lambda: prim.function(*args, *prim.params), repeat=repeat)
        lines.append(f"| {name} | {wrapped * 1e3:.3f} | {raw * 1e3:.3f} | {wrapped / raw:.2f}x |")
    return lines


def morphology_table(repeat: int) -> list[str]:
    rng = np.random.default_rng(1)
    image = rng.random((480, 640), dtype=np.float32)
    binary = image > 0.5
    disk = morphology.disk(2)
    kernel = disk.astype(np.uint8)
    rows = [
        ("grayscale erosion, disk r=2", lambda: cv2.erode(image, kernel), lambda: morphology.erosion(image, disk)),
        (
            "grayscale opening, disk r=2",
            lambda: cv2.morphologyEx(image, cv2.MORPH_OPEN, kernel),
            lambda: morphology.opening(image, disk),
        ),
        (
            "skeleton (brainprog's bounded Lantuejoul vs skimage.skeletonize)",
            lambda: PRIMITIVES["skeleton"](image),
            lambda: morphology.skeletonize(binary),
        ),
    ]
    lines = ["| operation at 640x480 | OpenCV / brainprog (ms) | scikit-image (ms) | ratio |", "|---|---|---|---|"]
    for label, ours, theirs in rows:
        a, b = best_time(ours, repeat=repeat), best_time(theirs, repeat=repeat)
        lines.append(f"| {label} | {a * 1e3:.2f} | {b * 1e3:.2f} | {b / a:.1f}x |")
    return lines


def ads_table(repeat: int) -> list[str]:
    rng = np.random.default_rng(2)
    programs = [random_program(np.random.default_rng(i), 2, 5) for i in range(20)]
    lines = [
        "| image size | Itti-Koch (ms/image) | evolved-style programs, mean of 20 (ms/image) | "
        "colour terminals only (ms) |",
        "|---|---|---|---|",
    ]
    for label, shape in SIZES.items():
        rgb = rng.integers(0, 256, (*shape, 3), dtype=np.uint8)
        itti = best_time(lambda: itti_detect(rgb), repeat=repeat)
        evolved = np.mean([best_time(lambda p=p: detect(p, rgb), repeat=max(1, repeat // 2)) for p in programs])
        terminals = best_time(lambda: ImageTerminals(rgb), repeat=repeat)
        lines.append(f"| {label} | {itti * 1e3:.1f} | {evolved * 1e3:.1f} | {terminals * 1e3:.2f} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    print(f"machine: {machine()}\n")
    for table in (ads_table(args.repeat), morphology_table(args.repeat), primitive_table(args.repeat)):
        print("\n".join(table) + "\n")


if __name__ == "__main__":
    main()
