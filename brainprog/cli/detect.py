"""``brainprog detect``: saliency map, conspicuity maps and proto-object of images, as PNGs."""

from __future__ import annotations

from brainprog.cli.options import (
    add_json,
    add_program,
    add_resolution,
    check_json_destination,
    human_output,
    parse_out,
    write_json_output,
)

__all__ = ["register", "run"]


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


def run(args) -> int:
    from brainprog.protocol.detect_images import detect_to_folder, image_paths
    from brainprog.safety import output_folder
    from brainprog.tracking.detectors import PROGRAM_RESOLUTION, resolve_detector

    report = human_output(args)
    detector = resolve_detector(args.program, resolution=args.resolution or PROGRAM_RESOLUTION, all_maps=True)
    output_folder(args.out)
    check_json_destination(args.json)
    rows = detect_to_folder(image_paths(args.inputs), detector, args.out, report=report)
    print(f"wrote PNGs to {args.out}", file=report)
    write_json_output(args.json, {"program": detector.name, "images": rows})
    return 0
