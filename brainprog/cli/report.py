"""``brainprog report``: an HTML page and its Markdown twin for a results folder."""

from __future__ import annotations

from pathlib import Path

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "report",
        help="write an HTML report (and a Markdown twin) of an evolution, track, bench or taught-model folder",
        description="Write report.html (figures beside it in figures/) and report.md for a results folder: "
        "an evolution (papers/001 Fig. 8-9, Tables 5-7, detection examples), a track or taught model "
        "(trajectory, error, precision and success plots, Tables 8-10, annotated video) or a bench of "
        "trackers (every tracker on one precision and one success chart, comparison tables).",
    )
    parser.add_argument("results", type=Path, metavar="RESULTS_DIR", help="the results folder to report on")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: RESULTS_DIR/report)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from brainprog.reports.build import write_report

    kind, page, twin = write_report(args.results, args.out or args.results / "report")
    print(f"{kind} report: {page} (Markdown: {twin})")
    return 0
