"""The reports of tracking folders: one tracked sequence (``brainprog track``; a taught model is
one plus its program) and a bench of trackers on sequences (``brainprog bench-trackers``)."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import cv2
import pandas as pd

from brainprog.errors import BrainprogError, DataError
from brainprog.programs.committee import committee_from_dict, committee_text
from brainprog.programs.files import load_program_file
from brainprog.programs.json_form import one_line
from brainprog.programs.text_form import program_text
from brainprog.records import check_complete_csv
from brainprog.reports.pages import Page, key_value_rows
from brainprog.safety import read_text
from brainprog.tracking.outputs import (
    MAX_TABLE_BYTES,
    REFERENCES_JSON,
    read_frames_csv,
    read_references,
    read_summary,
)
from brainprog.tracking.plots import precision_figure, save_figure, success_figure
from brainprog.tracking.runner import PLOTS, draw_track_plots
from brainprog.tracking.tables import (
    BENCH_RUNS,
    COLUMN_LABELS,
    HEADLINE_COLUMNS,
    PIXEL_COLUMNS,
    TABLE_COLUMNS,
    fmt,
    looks_at_frames,
)

__all__ = [
    "CODEC_NAMES",
    "DIGITS",
    "STATISTICS_HEADER",
    "TAUGHT_PROGRAMS",
    "track_page",
    "bench_page",
    "MORE_COLUMNS",
    "OFFSET_COLUMN",
    "MODEL_SETTINGS_WIDTH",
]

CODEC_NAMES = {"avc1": "H.264", "h264": "H.264", "vp80": "VP8", "vp90": "VP9", "mp4v": "MPEG-4 Part 2"}


def _copy(source: Path, out: Path) -> str:
    """Copy ``source`` into ``out`` (unless it is already there); return its name for the page."""
    target = out / source.name
    if source.resolve() != target.resolve():
        shutil.copyfile(source, target)
    return source.name


def _codec(path: Path) -> str:
    capture = cv2.VideoCapture(str(path))
    code = int(capture.get(cv2.CAP_PROP_FOURCC))
    capture.release()
    fourcc = "".join(chr((code >> 8 * i) & 0xFF) for i in range(4)).strip("\0 ").lower()
    return CODEC_NAMES.get(fourcc, fourcc or "unknown codec")


DIGITS = {"frames": 0, "lost_frames": 0} | dict.fromkeys(PIXEL_COLUMNS, 1)
MORE_COLUMNS = tuple(c for c in TABLE_COLUMNS if c not in HEADLINE_COLUMNS)
"""The measures of a track's second table: those a comparison does not print."""
OFFSET_COLUMN = "inside_rate_offset"
MODEL_SETTINGS_WIDTH = 160
"""Characters of a model setting shown on the page (model.json holds it whole)."""


def _row(summary: dict, columns) -> list[str]:
    shown = summary if looks_at_frames(summary) else {**summary, "fps": None}
    return [fmt(shown.get(key), DIGITS.get(key, 3)) for key in columns]


def _cells(row, columns) -> list[str]:
    """The cells of a trackers.csv row (read as text and checked by :func:`_bench_table`), formatted like ``_row``."""
    return [fmt(float(row[c]), DIGITS.get(c, 3)) if row[c] != "" else "–" for c in columns]


def _bench_table(path: Path) -> pd.DataFrame:
    """A bench's trackers.csv as text cells, refused in one line unless whole: every row complete and
    a number (or nothing) in every measure's column."""
    text = read_text(path, what="bench table", error=DataError, limit=MAX_TABLE_BYTES)
    check_complete_csv(text, path, what="bench table", error=DataError)
    table = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False)
    if "tracker" not in table or "sequence" not in table:
        raise DataError(f"{path}: not a bench table (no tracker or sequence column)")
    for column in (c for c in TABLE_COLUMNS if c in table):
        for line, cell in enumerate(table[column], start=2):
            try:
                float(cell or 0)
            except ValueError:
                raise DataError(f"{path}: line {line}, column {column!r}: {cell!r} is not a number") from None
    return table


def _vector(values) -> str:
    return "–" if values is None else "[" + ", ".join(f"{v:.1f}" for v in values) + "]"


def _covariance(matrix) -> str:
    return "–" if matrix is None else "[" + "; ".join(", ".join(f"{v:.1f}" for v in row) for row in matrix) + "]"


def _fit(fit: dict) -> str:
    if not fit or fit.get("n", 0) == 0:
        return "–"
    if fit.get("slope") is None:
        return f"vertical, rms {fit['rms_residual']:.1f} px"
    return f"y = {fit['slope']:.3f} x + {fit['intercept']:.1f}, rms {fit['rms_residual']:.1f} px"


STATISTICS_HEADER = [
    "sequence",
    "tracker",
    "path",
    "frames",
    "mean (px)",
    "min (px)",
    "max (px)",
    "covariance (px²)",
    "line fit",
]


def _statistics_rows(summary: dict) -> list[list[str]]:
    """papers/001 Tables 8-10: mean, min, max and covariance of the estimated and the true path."""
    rows = []
    for what, stats, fit in (
        ("estimate", summary.get("trajectory") or {}, summary.get("line_fit") or {}),
        ("ground truth", summary.get("truth_trajectory") or {}, summary.get("truth_line_fit") or {}),
    ):
        rows.append(
            [
                summary.get("sequence", "–"),
                summary.get("tracker", "–"),
                what,
                str(stats.get("n", 0)),
                _vector(stats.get("mean")),
                _vector(stats.get("min")),
                _vector(stats.get("max")),
                _covariance(stats.get("cov")),
                _fit(fit),
            ]
        )
    return rows


TAUGHT_PROGRAMS = (("bottom_up.json", "the bottom-up program"), ("evolved.json", "the program reading Iap"))
"""The program files ``brainprog teach`` writes next to ``model.json``."""


def track_page(root: Path, out: Path) -> Page:
    """The report page of the track folder ``root`` (a taught-model folder: also its model and program)."""
    summary = read_summary(root / "summary.json")
    frames = read_frames_csv(root / "frames.csv")
    if isinstance(summary.get("frames"), int) and summary["frames"] != len(frames):
        raise DataError(
            f"{root / 'frames.csv'}: {len(frames)} rows, but summary.json counts {summary['frames']} frames "
            "(a truncated or damaged per-frame table)"
        )
    model_path = root / "model.json"
    kind = "Taught model" if model_path.is_file() else "Tracking"
    page = Page(f"{kind} report: {summary.get('sequence', root.name)} · {summary.get('tracker', '?')}")
    settings = [f"{key} {summary[key]}" for key in ("program", "kgain", "reacquire") if summary.get(key) is not None]
    page.text(
        f"Track folder {root}: video {summary.get('video', '–')}, {summary.get('frames')} frames "
        f"({summary.get('scored_frames')} scored against ground truth), first estimate on frame "
        f"{summary.get('first_estimate_frame')}" + (f"; {', '.join(settings)}." if settings else ".")
    )
    taught = model_path.is_file()
    model_settings = _model_section(page, root, model_path) if taught else {}
    if summary.get("committee") is not None:
        _committee_section(page, summary["committee"])
    page.heading("Scores")
    references = read_references(root / REFERENCES_JSON) if (root / REFERENCES_JSON).is_file() else {}
    label = "taught" if taught else summary.get("tracker", "?")
    trackers = {label: summary} | references
    headline = [c for c in HEADLINE_COLUMNS if any(s.get(c) is not None for s in trackers.values())]
    page.table(
        ["tracker", *(COLUMN_LABELS[c] for c in headline)],
        [[name, *_row(s, headline)] for name, s in trackers.items()],
        caption="Each convention's headline number"
        + (", as brainprog teach prints them" if taught else "")
        + ": OTB precision at 20 px and success AUC of the box against the truth box, DAVIS J and F of the "
        "tracker's region (its mask, else its box), the gaze point inside the mask and within 20 px of its centroid"
        + (" (+offset: every gaze point moved by the teaching masks' offset)" if OFFSET_COLUMN in headline else "")
        + ", lost frames, fps"
        + (
            "; the references on the same frames, box trackers given the start box (the floors and oracles do not "
            "look at the frame: no fps)."
            if references
            else "."
        ),
    )
    page.table(
        ["tracker", *(COLUMN_LABELS[c] for c in MORE_COLUMNS)],
        [[name, *_row(s, MORE_COLUMNS)] for name, s in trackers.items()],
        caption="The other measures: OTB success rate at IoU 0.5 and mean centre error, the gaze point's mean "
        "distance to the mask centroid, papers/001's F, lost share, frames.",
    )
    page.heading("Trajectory and error over time")
    size = summary.get("size")
    figures = draw_track_plots(frames, summary, out / "figures", size=tuple(size) if size else None)
    captions = dict(
        zip(
            PLOTS,
            (
                "Estimated centre (red) against the ground-truth centre (green), image coordinates.",
                "OTB box-centre error, the gaze point's distance to the mask centroid and box IoU per frame; the "
                "dotted line is the 20 px precision threshold.",
                "OTB precision plot: share of scored frames whose box-centre error is within the threshold.",
                "OTB success plot: share of scored frames whose box IoU exceeds the threshold; AUC in the legend.",
            ),
        )
    )
    if references:
        curves = {name: [s] for name, s in trackers.items()}
        title = summary.get("sequence", root.name)
        figures[2] = save_figure(precision_figure(curves, title=title), out / "figures" / PLOTS[2])
        figures[3] = save_figure(success_figure(curves, title=title), out / "figures" / PLOTS[3])
    for path in figures:
        if path.name == PLOTS[2]:
            page.heading(
                "Precision and success (OTB)" + (", with the references (oracles dashed)" if references else "")
            )
        page.figure(f"figures/{path.name}", captions[path.name])
    page.heading("Trajectory statistics (papers/001 Tables 8-10)")
    page.table(
        STATISTICS_HEADER[2:],  # one sequence, one tracker: the page's title names them
        [row[2:] for row in _statistics_rows(summary)],
        caption="In image pixels; line fit y = a x + b.",
    )
    page.heading("Annotated frames")
    if (root / "strip.png").is_file():
        page.figure(_copy(root / "strip.png", out), "Evenly spaced annotated frames (legend under them).")
    videos = sorted(root.glob("annotated.*"))
    if videos:
        codec = _codec(videos[0])
        page.video(_copy(videos[0], out), f"The annotated video ({codec}, {videos[0].suffix})")
        if codec not in ("H.264", "VP8", "VP9"):
            page.note(f"{videos[0].name} is {codec}, which browsers do not play; track again to get H.264 or VP8.")
    else:
        page.note(f"{root} holds no annotated video.")
    if model_settings:
        _model_settings(page, model_settings)
    return page


def _model_section(page: Page, root: Path, model_path: Path) -> dict:
    """The taught model's programs; return its settings (empty if model.json is not a JSON object)."""
    page.heading("Taught model")
    try:
        model = json.loads(model_path.read_text(encoding="utf-8"))
    except ValueError:
        page.note(f"{model_path}: not valid JSON.")
        return {}
    found = [(root / name, what) for name, what in TAUGHT_PROGRAMS if (root / name).is_file()]
    if not found:
        page.note(f"No program file ({', '.join(name for name, _ in TAUGHT_PROGRAMS)}) next to {model_path.name}.")
    for program, what in found:
        try:
            loaded = load_program_file(program)
            page.text(f"{program.name}, {what}:")
            page.code(program_text(loaded.program, params=loaded.params, meta=loaded.meta).rstrip())
        except BrainprogError as exc:
            page.note(str(exc))
    if not isinstance(model, dict):
        return {}
    return {key: value for key, value in model.items() if key not in ("programs", "appearance")}


def _committee_section(page: Page, committee) -> None:
    """The committee a BP tracker ran (``summary.json``'s ``committee``): its rule and its members' Table 7 lines."""
    page.heading("Committee")
    try:
        loaded = committee_from_dict(committee)  # read against the whitelist, as a committee file is
    except ValueError as exc:
        page.note(f"summary.json: its committee cannot be read ({one_line(exc)}).")
        return
    page.text(
        f"The detector was {loaded.summary()}: each member runs in its own stream, their saliency maps are "
        "combined and the proto-object is taken from the combined map."
    )
    page.code(committee_text(loaded).rstrip())


def _model_settings(page: Page, settings: dict) -> None:
    """A taught model's settings as a table, three levels deep."""
    page.heading("Model settings")
    page.table(
        ["setting", "value"],
        key_value_rows(settings, depth=3, width=MODEL_SETTINGS_WIDTH),
        caption=f"model.json without its programs (above) and appearance histograms; a value longer than "
        f"{MODEL_SETTINGS_WIDTH} characters is cut here.",
    )


def bench_page(root: Path, out: Path) -> Page:
    """The report page of the bench folder ``root`` (``trackers.csv``, per-sequence summaries)."""
    table = _bench_table(root / "trackers.csv")
    summaries = [read_summary(path) for path in sorted(root.glob(f"{BENCH_RUNS}/*/*/summary.json"))]
    listed = set(zip(table["sequence"], table["tracker"]))
    unlisted = [s for s in summaries if (s.get("sequence"), s.get("tracker")) not in listed]
    if unlisted:
        raise DataError(
            f"{root / 'trackers.csv'}: no row for {unlisted[0].get('tracker')!r} on {unlisted[0].get('sequence')!r}, "
            f"which {BENCH_RUNS}/ holds (a truncated or damaged bench table)"
        )
    trackers = list(dict.fromkeys(table["tracker"]))
    sequences = [s for s in dict.fromkeys(table["sequence"]) if s != "mean"]
    page = Page(f"Tracker bench: {len(trackers)} trackers on {len(sequences)} sequence(s)")
    page.text(f"Bench folder {root}. Trackers: {', '.join(trackers)}. Sequences: {', '.join(sequences)}.")
    page.heading("Precision and success (OTB), mean over sequences")
    if summaries:
        curves = {name: [s for s in summaries if s.get("tracker") == name] for name in trackers}
        title = f"{len(sequences)} sequence(s)"
        for name, figure, caption in (
            ("precision", precision_figure(curves, title=title), "Mean precision curve of each tracker."),
            ("success", success_figure(curves, title=title), "Mean success curve of each tracker; AUC in the legend."),
        ):
            save_figure(figure, out / "figures" / f"{name}.png")
            page.figure(f"figures/{name}.png", caption)
    else:
        page.note(f"{root} has no {BENCH_RUNS}/ of per-sequence summaries (an older bench): no curves.")
    means = table[table["sequence"] == "mean"]
    columns = [c for c in TABLE_COLUMNS if c in table]
    page.heading("Comparison")
    page.table(
        ["tracker", *(COLUMN_LABELS[c] for c in columns)],
        [[r["tracker"], *_cells(r, columns)] for _, r in means.iterrows()],
        caption="Means over sequences.",
    )
    rows = table[table["sequence"] != "mean"]
    page.table(
        ["sequence", "tracker", *(COLUMN_LABELS[c] for c in columns)],
        [[r["sequence"], r["tracker"], *_cells(r, columns)] for _, r in rows.iterrows()],
        caption="Per sequence.",
    )
    if summaries:
        page.heading("Trajectory statistics (papers/001 Tables 8-10)")
        page.table(
            STATISTICS_HEADER,
            [row for summary in summaries for row in _statistics_rows(summary)],
            caption="In image pixels; line fit y = a x + b.",
        )
    return page
