"""``brainprog pick``: the most accurate Pareto-front program of an evolution that meets a frame budget here."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import (
    add_json,
    add_resolution,
    check_json_destination,
    human_output,
    parse_positive,
    write_json_output,
)

__all__ = ["RANKED_BY", "register", "run"]

RANKED_BY = {"test_f": "test F", "train_f": "training F"}
"""How the accuracy a member is ranked by reads."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "pick",
        help="the most accurate Pareto-front program of a two-objective evolution that meets --fps on this machine",
        description="Measure the Pareto-front members of RESULTS_DIR (an evolution with gp.objectives = "
        '["f", "ms"]) on this machine, most accurate first, and name the first that reaches --fps at '
        "--resolution. Exit 1 when none does.",
    )
    parser.add_argument("results", type=Path, metavar="RESULTS_DIR", help="the results folder of the evolution")
    parser.add_argument("--fps", type=parse_positive, required=True, help="frames per second the program must reach")
    add_resolution(parser)
    parser.add_argument(
        "--images", type=Path, default=None, help="image set to time on (default: the experiment's data)"
    )
    add_json(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    import sys

    from brainprog.protocol.picking import pick

    check_json_destination(args.json)
    out = human_output(args)
    record = pick(args.results, fps=args.fps, resolution=args.resolution, images=args.images)
    width, height = record["resolution"]
    print(
        f"budget {record['budget_ms']:.2f} ms per frame ({args.fps:g} fps) at {width}x{height}, "
        f"members by {RANKED_BY[record['ranked_by']]}, timed on {record['images']} images:",
        file=out,
    )
    predicted = "predicted ms at {}x{}".format(*record["evolution_resolution"])
    print(f"{'program':<40} {'F':>6} {predicted:>24} {'measured ms':>12} {'fps':>8}", file=out)
    for row in record["measured"]:
        print(
            f"{row['program']:<40} {row[record['ranked_by']]:6.3f} {row['predicted_ms']:24.3f} "
            f"{row['measured_ms']:12.3f} {row['fps']:8.1f}",
            file=out,
        )
    write_json_output(args.json, record)
    picked = record["picked"]
    if picked is None:
        fastest = min(record["measured"], key=lambda row: row["measured_ms"])
        print(
            f"brainprog: no front member reaches {args.fps:g} fps at {width}x{height} here; the fastest took "
            f"{fastest['measured_ms']:.2f} ms ({fastest['fps']:.1f} fps): {fastest['program']}",
            file=sys.stderr,
        )
        return 1
    path = args.results / picked["program"]
    others = [str(path.with_suffix(s)) for s in (".txt", ".py") if path.with_suffix(s).is_file()]
    print(
        f"picked {path} ({RANKED_BY[record['ranked_by']]} {picked[record['ranked_by']]:.3f}, "
        f"{picked['measured_ms']:.2f} ms = {picked['fps']:.1f} fps)"
        + (f"; its other forms: {', '.join(others)}" if others else "; `brainprog export` gives its other forms"),
        file=out,
    )
    return 0
