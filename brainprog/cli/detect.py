"""``brainprog detect``: saliency map, conspicuity maps and proto-object of images, as PNGs."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import (
    add_json,
    add_program,
    add_resolution,
    check_json_destination,
    human_output,
    parse_out,
    write_json_output,
)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "detect",
        help="write saliency, conspicuity and proto-object PNGs of images",
        description="Write saliency, conspicuity and proto-object PNGs and an overlay of each image. An image "
        "with a mask of the same stem in a masks/ folder beside its images/ folder (an image set) gets the "
        "ground truth drawn in its overlay and its F printed.",
    )
    add_program(parser)
    parser.add_argument(
        "inputs",
        nargs="+",
        metavar="IMAGE|DIR",
        help="image files, image folders, or image sets (images/ + masks/)",
    )
    parser.add_argument("--out", required=True, type=parse_out, help="folder for the PNGs")
    add_resolution(parser)
    add_json(parser)
    parser.set_defaults(func=run)


def _image_paths(inputs: list[str]) -> list[Path]:
    from brainprog.datasets.readers import list_images
    from brainprog.errors import DataError

    paths = []
    for item in map(Path, inputs):
        if item.is_dir() and (item / "images").is_dir() and not list_images(item):
            item = item / "images"
        if item.is_dir():
            found = list_images(item)
            if not found:
                raise DataError(f"{item}: no images in this folder")
            paths += found
        elif item.exists():
            paths.append(item)
        else:
            raise DataError(f"{item}: no such file or folder")
    return paths


def _mask_of(image: Path) -> Path | None:
    """The mask of an image in an image set (``../masks/<stem>.*`` beside ``images/``), or None."""
    from brainprog.datasets.readers import list_images

    masks = image.parent.parent / "masks"
    if image.parent.name != "images" or not masks.is_dir():
        return None
    return next((path for path in list_images(masks) if path.stem == image.stem), None)


def _write_png(path: Path, image) -> None:
    """Write a PNG; a file that could not be written is a one-line error, never a silent success."""
    from brainprog.datasets.readers import write_png
    from brainprog.errors import RunDirError

    try:
        write_png(path, image)
    except OSError as exc:
        raise RunDirError(f"{path}: could not be written ({exc.strerror or exc})") from None


def run(args) -> int:
    out = human_output(args)
    import cv2
    import numpy as np

    from brainprog.datasets.readers import read_mask, read_rgb
    from brainprog.protocol.scoring import detection_scores
    from brainprog.safety import output_folder
    from brainprog.tracking.detectors import PROGRAM_RESOLUTION, resolve_detector
    from brainprog.tracking.rendering import overlay, to_png

    detector = resolve_detector(args.program, resolution=args.resolution or PROGRAM_RESOLUTION, all_maps=True)
    output_folder(args.out)
    check_json_destination(args.json)
    rows = []
    for path in _image_paths(args.inputs):
        rgb = read_rgb(path)
        found = detector.detect(rgb)
        size = (rgb.shape[1], rgb.shape[0])
        _write_png(
            args.out / f"{path.stem}_saliency.png",
            cv2.resize(to_png(np.abs(found.saliency)), size, interpolation=cv2.INTER_LINEAR),
        )
        for name, cmap in found.conspicuity.items():
            _write_png(
                args.out / f"{path.stem}_{name}.png",
                cv2.resize(to_png(cmap), size, interpolation=cv2.INTER_LINEAR),
            )
        _write_png(args.out / f"{path.stem}_proto.png", found.proto_object.astype(np.uint8) * 255)
        mask_path = _mask_of(path)
        truth = None if mask_path is None else read_mask(mask_path, shape=rgb.shape)
        f = None if truth is None else detection_scores(found, truth)[0]
        _write_png(
            args.out / f"{path.stem}_overlay.png", overlay(rgb, found.proto_object, found.peak, truth=truth, f=f)
        )
        pixels = int(found.proto_object.sum())
        rows.append(
            {
                "image": str(path),
                "peak": list(found.peak),
                "proto_pixels": pixels,
                "degenerate": found.degenerate,
                "mask": None if mask_path is None else str(mask_path),
                "f": f,
            }
        )
        print(
            f"{path.name}: peak at {found.peak}, proto-object {pixels} px"
            + ("" if f is None else f", F {f:.3f} against {mask_path.name}")
            + (" (degenerate saliency map)" if found.degenerate else ""),
            file=out,
        )
    print(f"wrote PNGs to {args.out}", file=out)
    write_json_output(args.json, {"program": detector.name, "images": rows})
    return 0
