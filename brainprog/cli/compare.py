"""``brainprog compare``: every attention method on the same folds and sequences, in one table."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import add_json, default_out, human_output, parse_out, write_json_output

__all__ = ["PARTS", "register", "run"]

PARTS = ("images", "trackers")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="score the evolved programs, Itti-Koch, top-down Itti-Koch, the pixel classifier and the trackers "
        "on the same folds and sequences; one table",
        description="Run the methods a comparison config lists over the same image folds (an evolution's "
        "folds.csv and its per-fold best programs) and the same sequences and teaching frames, and write one "
        "table (compare.md) saying what each method was given.",
    )
    parser.add_argument("config", type=Path, help="comparison config (.toml or .yaml), e.g. experiments/compare.toml")
    parser.add_argument(
        "--out", type=parse_out, help="output folder (default: results/<name> in the working directory)"
    )
    parser.add_argument("--only", choices=PARTS, help="run only the image or only the tracker part")
    parser.add_argument(
        "--quick", action="store_true", help="trackers on the config's first trackers.quick_sequences sequences only"
    )
    add_json(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    from brainprog.protocol.comparison import compare_to_folder, load_compare_config, markdown_table
    from brainprog.safety import output_folder

    report = human_output(args)
    parts = PARTS if args.only is None else (args.only,)
    config = load_compare_config(args.config, parts)
    out = output_folder(args.out or default_out(config.name))

    def log(text: str) -> None:
        print(text, file=report, flush=True)

    record = compare_to_folder(config, out, config_file=args.config, parts=parts, quick=args.quick, log=log)
    print(markdown_table(record["rows"]), file=report)
    log(f"wrote {out}/ (compare.md, compare.json" + "".join(f", {p}.csv" for p in parts) + ")")
    write_json_output(args.json, record)
    return 0
