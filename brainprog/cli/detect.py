"""``brainprog detect`` and ``brainprog score``: run a program (or Itti-Koch) on images."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from brainprog.cli.options import parse_resolution
from brainprog.datasets.images import ImageSet
from brainprog.datasets.readers import IMAGE_SUFFIXES, read_rgb
from brainprog.errors import DataError
from brainprog.metrics import f_measure
from brainprog.tracking.detectors import PROGRAM_RESOLUTION, resolve_detector


def register(subparsers) -> None:
    detect = subparsers.add_parser("detect", help="write saliency, conspicuity and proto-object PNGs")
    detect.add_argument("--program", default="itti", help="'itti' or a program file (.json, or the .txt text form)")
    detect.add_argument("inputs", nargs="+", metavar="IMAGE|DIR")
    detect.add_argument("--out", required=True, type=Path)
    detect.add_argument(
        "--resolution",
        type=parse_resolution,
        default=None,
        metavar="WxH",
        help="evaluation resolution (default: the program's, or each image's own size)",
    )
    detect.set_defaults(func=run_detect)

    score = subparsers.add_parser("score", help="F, precision and recall of a program on an image set")
    score.add_argument("--program", default="itti", help="'itti' or a program file (.json, or the .txt text form)")
    score.add_argument("--images", required=True, type=Path, help="folder with images/ and masks/")
    score.add_argument("--json", type=Path, default=None, help="write the scores as JSON here")
    score.add_argument(
        "--resolution",
        type=parse_resolution,
        default=None,
        metavar="WxH",
        help="evaluation resolution (default: the program's, or each image's own size)",
    )
    score.add_argument("--skip-bad", action="store_true", help="skip unreadable items (counted) instead of stopping")
    score.set_defaults(func=run_score)


def _image_paths(inputs: list[str]) -> list[Path]:
    paths = []
    for item in map(Path, inputs):
        if item.is_dir():
            found = sorted(p for p in item.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            if not found:
                raise DataError(f"{item}: no images in this folder")
            paths += found
        elif item.exists():
            paths.append(item)
        else:
            raise DataError(f"{item}: no such file or folder")
    return paths


def to_png(image: np.ndarray) -> np.ndarray:
    """A float map scaled to 0-255 uint8 (constant maps give black)."""
    low, high = float(image.min()), float(image.max())
    scaled = (image - low) / (high - low) if high > low else np.zeros_like(image)
    return (scaled * 255).astype(np.uint8)


def overlay(rgb: np.ndarray, mask: np.ndarray, peak) -> np.ndarray:
    """The image with the proto-object tinted, outlined, and its peak marked (BGR for cv2)."""
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    tinted = bgr.copy()
    tinted[mask] = (0.5 * tinted[mask] + 0.5 * np.array([0, 0, 255])).astype(np.uint8)
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(tinted, contours, -1, (0, 255, 255), 1)
    cv2.drawMarker(tinted, tuple(int(v) for v in peak), (255, 255, 0), cv2.MARKER_CROSS, 9, 2)
    return tinted


def run_detect(args) -> int:
    detector = resolve_detector(args.program, resolution=args.resolution or PROGRAM_RESOLUTION, all_maps=True)
    args.out.mkdir(parents=True, exist_ok=True)
    for path in _image_paths(args.inputs):
        rgb = read_rgb(path)
        found = detector.detect(rgb)
        size = (rgb.shape[1], rgb.shape[0])
        cv2.imwrite(
            str(args.out / f"{path.stem}_saliency.png"),
            cv2.resize(to_png(np.abs(found.saliency)), size, interpolation=cv2.INTER_LINEAR),
        )
        for name, cmap in found.conspicuity.items():
            cv2.imwrite(
                str(args.out / f"{path.stem}_{name}.png"),
                cv2.resize(to_png(cmap), size, interpolation=cv2.INTER_LINEAR),
            )
        cv2.imwrite(str(args.out / f"{path.stem}_proto.png"), found.proto_object.astype(np.uint8) * 255)
        cv2.imwrite(str(args.out / f"{path.stem}_overlay.png"), overlay(rgb, found.proto_object, found.peak))
        print(
            f"{path.name}: peak at {found.peak}, proto-object {int(found.proto_object.sum())} px"
            + (" (degenerate saliency map)" if found.degenerate else "")
        )
    print(f"wrote PNGs to {args.out}")
    return 0


def score_image_set(detector, image_set: ImageSet) -> dict:
    """Per-image and mean F, precision and recall of a detector (at each image's own size)."""
    rows = []
    for index, item in enumerate(image_set):
        rgb, truth = image_set.load(index)
        f, p, r = f_measure(detector.detect(rgb).proto_object, truth)
        rows.append({"image": item.stem, "f": f, "precision": p, "recall": r})
    n = len(rows)
    return {
        "program": detector.name,
        "n": n,
        "mean_f": sum(r["f"] for r in rows) / n,
        "mean_precision": sum(r["precision"] for r in rows) / n,
        "mean_recall": sum(r["recall"] for r in rows) / n,
        "skipped": len(image_set.skipped),
        "images": rows,
    }


def run_score(args) -> int:
    detector = resolve_detector(args.program, resolution=args.resolution or PROGRAM_RESOLUTION)
    image_set = ImageSet.open(args.images, on_error="skip" if args.skip_bad else "raise")
    if args.skip_bad:
        image_set.validate()
    result = score_image_set(detector, image_set)
    print(f"{'image':<24} {'F':>6} {'P':>6} {'R':>6}")
    for row in result["images"]:
        print(f"{row['image']:<24} {row['f']:6.3f} {row['precision']:6.3f} {row['recall']:6.3f}")
    print(
        f"{'mean (n=' + str(result['n']) + ')':<24} {result['mean_f']:6.3f} "
        f"{result['mean_precision']:6.3f} {result['mean_recall']:6.3f}"
    )
    if result["skipped"]:
        print(f"skipped {result['skipped']} bad item(s)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0
