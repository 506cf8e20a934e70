"""``brainprog compare``: every attention method on the same folds and sequences, in one table."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import add_json, default_out, human_output, parse_out, write_json_output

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
    import time

    from brainprog.protocol.comparison import (
        compare_images,
        compare_trackers,
        load_compare_config,
        markdown_table,
        summary_rows,
        write_csv,
    )
    from brainprog.protocol.config import read_config_data
    from brainprog.provenance import source_commit, versions
    from brainprog.records import write_json
    from brainprog.safety import output_folder, write_atomic

    report = human_output(args)
    parts = PARTS if args.only is None else (args.only,)
    config = load_compare_config(args.config, parts)
    out = output_folder(args.out or default_out(config.name))

    def log(text: str) -> None:
        print(text, file=report, flush=True)

    began = time.perf_counter()
    timings, image_rows, tracker_rows = {}, [], []
    if "images" in parts:
        log(f"images: {config.images.path}, on the folds of {config.images.results}")
        started = time.perf_counter()
        image_rows = compare_images(config.images, seed=config.seed, log=log)
        timings["images_seconds"] = round(time.perf_counter() - started, 1)
        write_csv(out / "images.csv", image_rows)
    if "trackers" in parts:
        log(f"trackers: {config.trackers.videos}, teaching frames {config.trackers.teaching_frames}")
        started = time.perf_counter()
        tracker_rows = compare_trackers(config.trackers, seed=config.seed, quick=args.quick, log=log)
        timings["trackers_seconds"] = round(time.perf_counter() - started, 1)
        write_csv(out / "trackers.csv", tracker_rows)
    timings["seconds"] = round(time.perf_counter() - began, 1)
    rows = summary_rows(image_rows, tracker_rows)
    table = markdown_table(rows)
    write_atomic(out / "compare.md", table)
    record = {
        "config_file": str(args.config),
        "config": read_config_data(args.config),
        "ran": {
            "parts": list(parts),
            "quick": args.quick,
            "sequences": sorted({r["sequence"] for r in tracker_rows}),
            "folds": sorted({r["fold"] for r in image_rows}),
        },
        "rows": rows,
        "timings": timings,
        "versions": versions(),
        "source_commit": source_commit(),
    }
    write_json(out / "compare.json", record)
    print(table, file=report)
    log(f"wrote {out}/ (compare.md, compare.json" + "".join(f", {p}.csv" for p in parts) + ")")
    write_json_output(args.json, record)
    return 0
