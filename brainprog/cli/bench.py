"""``brainprog bench-trackers``: every tracker on every sequence of a folder, in one table."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import (
    check_json_destination,
    default_out,
    human_output,
    on_error,
    parse_out,
    write_json_output,
)
from brainprog.cli.track import add_tracking_options, field_params
from brainprog.tracking.registry import TRACKERS


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench-trackers",
        help="run every tracker on every sequence of a folder",
        description="Run trackers on every sequence of a folder; write one table (CSV and "
        "Markdown) with per-tracker means, and each run's summary as runs/SEQUENCE/TRACKER/summary.json "
        "(with its precision and success curves, for brainprog report).",
    )
    add_tracking_options(parser)
    parser.add_argument(
        "--videos", required=True, type=Path, help="folder of sequences (DAVIS/OTB folders or video files)"
    )
    parser.add_argument(
        "--trackers", nargs="+", choices=tuple(TRACKERS), default=list(TRACKERS), help="trackers to run (default: all)"
    )
    parser.add_argument(
        "--out",
        type=parse_out,
        default=None,
        help="output folder (default: results/bench_trackers in the working directory)",
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    from brainprog.datasets.readers import find_sequences
    from brainprog.datasets.videos import open_video
    from brainprog.records import write_json
    from brainprog.safety import output_folder
    from brainprog.tracking.detectors import load_detectors
    from brainprog.tracking.registry import BP_TRACKERS
    from brainprog.tracking.scoring import evaluate
    from brainprog.tracking.tables import BENCH_RUNS, TABLE_COLUMNS, fmt, markdown_table, mean_row, write_table_csv
    from brainprog.tracking.trackers import tracker_for

    report = human_output(args)
    out = output_folder(args.out or default_out("bench_trackers"))
    check_json_destination(args.json)
    sequences = [open_video(p, on_error=on_error(args)) for p in find_sequences(args.videos)]
    needs_detector = any(name in BP_TRACKERS for name in args.trackers)
    detectors = load_detectors(args.program, args.resolution) if needs_detector else None
    neural_field = field_params(args)
    rows = []
    for source in sequences:
        for name in args.trackers:
            tracker = tracker_for(
                name, detectors, source.size, kgain=args.kgain, reacquire=args.reacquire, neural_field=neural_field
            )
            _, summary = evaluate(tracker, source, start_frame=args.start_frame)
            summary = {"sequence": source.name, "tracker": name, "size": list(source.size), **summary}
            write_json(out / BENCH_RUNS / source.name / name / "summary.json", summary)
            rows.append({"sequence": source.name, "tracker": name, **{key: summary[key] for key in TABLE_COLUMNS}})
            print(
                f"{source.name:28s} {name:7s} precision@20px {fmt(summary['precision_20px'])}"
                f"  success {fmt(summary['success_rate'])}  fps {fmt(summary['fps'], 1)}",
                file=report,
            )
    means = [mean_row(name, [r for r in rows if r["tracker"] == name]) for name in args.trackers]
    write_table_csv(out / "trackers.csv", rows)
    write_table_csv(out / "trackers_summary.csv", means)
    settings = (
        f"program `{args.program}`, kGain {args.kgain}, reacquire {args.reacquire}, field {neural_field}, "
        f"resolution {'x'.join(map(str, args.resolution)) if args.resolution else 'default'}, "
        f"scored from frame {args.start_frame}"
    )
    (out / "trackers.md").write_text(
        f"# Trackers on {args.videos}\n\n{settings}.\n\n## Means over {len(sequences)} "
        f"sequences\n\n{markdown_table(means)}\n## Per sequence\n\n{markdown_table(rows)}"
    )
    print(file=report)
    print(markdown_table(means), end="", file=report)
    print(f"wrote {out / 'trackers.csv'} (per sequence), trackers_summary.csv (means) and trackers.md", file=report)
    write_json_output(args.json, {"sequences": rows, "means": means})
    return 0
