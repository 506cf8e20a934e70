"""Can OpenCV's steps of the ADS run on a batch of images at once, with the same result?

    python benchmarks/batching.py [--images 64] [--resolution 160x120]

A batch is the images stacked as the channels of one array (OpenCV's only batch form). For the
centre-surround steps (pyrDown, bilinear resize, 3x3 dilation) the script checks whether the batch
gives, channel by channel, exactly what one call per image gives, and times both (CPU ms per batch,
best of 3, one core).
"""

from __future__ import annotations

import argparse
import time
import timeit

import cv2
import numpy as np
from _common import machine

STEPS = {
    "pyrDown": lambda a: cv2.pyrDown(a, dstsize=((a.shape[1] + 1) // 2, (a.shape[0] + 1) // 2)),
    "resize x2 (bilinear)": lambda a: cv2.resize(a, (2 * a.shape[1], 2 * a.shape[0]), interpolation=cv2.INTER_LINEAR),
    "dilate 3x3": lambda a: cv2.dilate(a, np.ones((3, 3), np.uint8)),
}


def cpu_ms(fn) -> float:
    return 1000.0 * min(timeit.Timer(fn, timer=time.process_time).repeat(number=20, repeat=3)) / 20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=64)
    parser.add_argument("--resolution", default="160x120", help="WxH")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    rng = np.random.default_rng(0)
    images = [
        cv2.GaussianBlur(rng.random((height, width)).astype(np.float32) * 3 - 1, (0, 0), 2) for _ in range(args.images)
    ]
    batch = np.ascontiguousarray(np.stack(images, axis=-1))
    print(f"machine: {machine()}; {args.images} images of {width}x{height}, float32\n")
    print("| step | batch equals per-image calls | per-image ms | batch ms |\n|---|---|---|---|")
    for name, step in STEPS.items():
        batched = step(batch)
        exact = all(np.array_equal(batched[..., i], step(image)) for i, image in enumerate(images))
        per_image = cpu_ms(lambda: [step(image) for image in images])
        print(f"| {name} | {'yes' if exact else 'no'} | {per_image:.2f} | {cpu_ms(lambda: step(batch)):.2f} |")


if __name__ == "__main__":
    main()
