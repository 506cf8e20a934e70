"""``brainprog fit-baseline``: fit the top-down weighted Itti-Koch (papers/003 §4.2) on an image set."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import (
    add_json,
    add_skip_bad,
    human_output,
    on_error,
    parse_resolution,
    parse_seed,
    write_json_output,
)

__all__ = ["METHODS", "register", "run"]

METHODS = ("itti-topdown", "itti-topdown-context")
"""The fitted baselines (:data:`brainprog.ads.topdown.METHODS`)."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "fit-baseline",
        help="fit top-down Itti-Koch weights (papers/003 §4.2) on an image set; --program itti-topdown:FILE runs them",
        description="Fit the per-map weights of the Itti-Koch stream to each image's object mask "
        "(Levenberg-Marquardt on papers/003's e_ROI), then average them (itti-topdown) or train a "
        "small network from each image's map energies to its weights (itti-topdown-context). "
        "Writes a versioned JSON weights file.",
    )
    parser.add_argument("--method", required=True, choices=METHODS, help="averaged weights, or the context network")
    parser.add_argument("--images", required=True, type=Path, help="image set: a folder with images/ and masks/")
    parser.add_argument("--out", required=True, type=Path, help="the weights file to write (.json)")
    parser.add_argument(
        "--resolution",
        type=parse_resolution,
        default=None,
        metavar="WxH",
        help="fit (and later run) at this resolution (default: each image's own size)",
    )
    parser.add_argument("--seed", type=parse_seed, default=0, help="seed of the context network (default 0)")
    add_skip_bad(parser)
    add_json(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    import time

    from brainprog.ads.topdown import fit_images, fit_topdown, save_weights
    from brainprog.datasets.images import ImageSet
    from brainprog.safety import output_file

    report = human_output(args)
    output_file(args.out, option="--out")
    image_set = ImageSet.open(args.images, on_error=on_error(args))
    images, masks = image_set.load_all(resolution=args.resolution)
    began = time.perf_counter()
    fits = fit_images(images, masks)
    weights = fit_topdown(fits, method=args.method, seed=args.seed, resolution=args.resolution)
    weights.fit |= {"source": str(image_set.root), "seconds": round(time.perf_counter() - began, 2)}
    save_weights(args.out, weights)
    fit = weights.fit
    print(
        f"{args.method} fitted on {fit['images']} images in {fit['seconds']:.1f} s: mean e_ROI "
        f"{fit['mean_e_roi_bottom_up']:.3f} bottom-up, {fit['mean_e_roi_fitted']:.3f} with each image's own weights",
        file=report,
    )
    if weights.weights is not None:
        print("  weights: " + "  ".join(f"{k} {v:.3f}" for k, v in weights.weights.items()), file=report)
    print(f"  wrote {args.out} (run it with --program itti-topdown:{args.out})", file=report)
    write_json_output(args.json, weights.to_dict())
    return 0
