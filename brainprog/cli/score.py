"""``brainprog score``: F, precision and recall of a program on an image set, as the protocol scores a fold."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import (
    add_json,
    add_program,
    add_resolution,
    add_skip_bad,
    human_output,
    on_error,
    write_json_output,
)

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser("score", help="F, precision and recall of a program on an image set")
    add_program(parser)
    parser.add_argument("--images", required=True, type=Path, help="image set: a folder with images/ and masks/")
    parser.add_argument("--folds", type=Path, default=None, help="a folds.csv (item,group,fold) to take --fold from")
    parser.add_argument("--fold", type=int, default=None, help="score only the items of this fold of --folds")
    add_resolution(parser)
    add_skip_bad(parser)
    add_json(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    out = human_output(args)
    from brainprog.datasets.folds import read_folds_csv
    from brainprog.datasets.images import ImageSet
    from brainprog.errors import ConfigError
    from brainprog.protocol.scoring import score_image_set
    from brainprog.tracking.detectors import PROGRAM_RESOLUTION, resolve_detector

    if (args.folds is None) != (args.fold is None):
        raise ConfigError("--folds and --fold go together")
    detector = resolve_detector(args.program, resolution=args.resolution or PROGRAM_RESOLUTION)
    image_set = ImageSet.open(args.images, on_error=on_error(args))
    if args.folds is not None:
        mapping, _ = read_folds_csv(args.folds)
        if args.fold not in set(mapping.values()):
            raise ConfigError(f"{args.folds}: no fold {args.fold} (folds {sorted(set(mapping.values()))})")
        image_set = image_set.subset([stem for stem, fold in mapping.items() if fold == args.fold])
    if args.skip_bad:
        image_set.validate()
    result = score_image_set(detector, image_set)
    print(f"{'image':<24} {'F':>6} {'P':>6} {'R':>6}", file=out)
    for row in result["images"]:
        print(f"{row['image']:<24} {row['f']:6.3f} {row['precision']:6.3f} {row['recall']:6.3f}", file=out)
    print(
        f"{'mean (n=' + str(result['n']) + ')':<24} {result['mean_f']:6.3f} "
        f"{result['mean_precision']:6.3f} {result['mean_recall']:6.3f}",
        file=out,
    )
    if result["skipped"]:
        print(f"skipped {result['skipped']} bad item(s)", file=out)
    write_json_output(args.json, result)
    return 0
