"""One tracking run written to a folder: per-frame CSV, summary JSON, plots, annotated video and strip."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from brainprog.datasets.videos import VideoSource
from brainprog.errors import ConfigError
from brainprog.geometry import Box
from brainprog.records import write_json
from brainprog.safety import process_alive, process_start_time, write_atomic
from brainprog.tracking.outputs import read_frames_csv, write_frames_csv
from brainprog.tracking.plots import errors_figure, precision_figure, save_figure, success_figure, trajectory_figure
from brainprog.tracking.rendering import AnnotatedVideo, browser_codec
from brainprog.tracking.scoring import FrameScore, evaluate
from brainprog.tracking.trackers import Tracker

STAGING_OWNER = ".owner"
"""The file in a staging folder ``OUT/.partial-PID`` naming the run that made it (its PID and start time)."""

PLOTS = ("trajectory.png", "errors.png", "precision.png", "success.png")
"""The figures :func:`track_to_folder` draws."""


def output_files(*, video: bool = True) -> tuple[str, ...]:
    """What :func:`track_to_folder` writes into its folder (the video's suffix is its codec's)."""
    written = ("frames.csv", "summary.json", *PLOTS)
    return (*written, "annotated" + browser_codec()[1], "strip.png") if video else written


def check_start_frame(source: VideoSource, start_frame: int, *, option: str = "start_frame") -> None:
    """ConfigError naming the video unless ``start_frame`` is one of its frames (a later one tracks nothing)."""
    if start_frame >= len(source):
        raise ConfigError(
            f"{source.path}: {option} {start_frame} is beyond its {len(source)} frames (0 to {len(source) - 1}); "
            "nothing would be tracked"
        )


def draw_track_plots(frames, summary: dict, out: Path, *, size: tuple[int, int] | None) -> list[Path]:
    """The :data:`PLOTS` of one tracked sequence (``frames``: its frames.csv table) into ``out``."""
    title = f"{summary['sequence']} · {summary['tracker']}"
    figures = (
        trajectory_figure(frames, title=title, size=size),
        errors_figure(frames, title=title),
        precision_figure({summary["tracker"]: [summary]}, title=summary["sequence"]),
        success_figure({summary["tracker"]: [summary]}, title=summary["sequence"]),
    )
    return [save_figure(figure, out / name) for figure, name in zip(figures, PLOTS)]


def track_to_folder(
    tracker: Tracker,
    source: VideoSource,
    out: str | Path,
    *,
    settings: dict,
    start_frame: int = 0,
    start_box: Box | None = None,
    gaze_offset: tuple[float, float] | None = None,
    video: bool = True,
) -> tuple[list[FrameScore], dict]:
    """Track ``source`` from ``start_frame``, score every frame, and write :func:`output_files` into ``out``
    (without the annotated video and strip when ``video`` is False: writing them is most of the time).

    ``settings`` (tracker name, program, options) head the summary; ``start_box`` is a drawn box
    on frame ``start_frame`` − 1 (see :func:`~brainprog.tracking.trackers.track`); ``gaze_offset`` adds the
    offset gaze measures (see :func:`~brainprog.tracking.scoring.evaluate`). Returns the per-frame
    scores and the summary as written to ``summary.json``. Everything is written into a
    staging folder first and moved into ``out`` only when the run succeeded, so a failed rerun
    never leaves old and new outputs mixed.
    """
    check_start_frame(source, start_frame)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    staging = _staging(out)
    try:
        frames = max(1, len(source) - start_frame)
        annotated = (
            AnnotatedVideo(staging / "annotated", staging / "strip.png", size=source.size, frames=frames)
            if video
            else None
        )
        try:
            scores, summary = evaluate(
                tracker, source, video=annotated, start_frame=start_frame, start_box=start_box, gaze_offset=gaze_offset
            )
        finally:
            if annotated is not None:
                annotated.close()
        summary = {"sequence": source.name, "video": str(source.path), "size": list(source.size), **settings, **summary}
        summary.setdefault("tracker", tracker.name)
        write_frames_csv(scores, staging / "frames.csv")
        write_json(staging / "summary.json", summary)
        draw_track_plots(read_frames_csv(staging / "frames.csv"), summary, staging, size=source.size)
        for written in staging.iterdir():
            if written.name != STAGING_OWNER:
                os.replace(written, out / written.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)  # only what this run wrote
    return scores, summary


def _staging(out: Path) -> Path:
    """A new staging folder in ``out``, after removing those a killed run left there.

    A ``.partial-*`` folder is removed only when its owner file proves it a run's that no longer runs.
    """
    for stale in out.glob(".partial-*"):
        try:
            fields = (stale / STAGING_OWNER).read_text().split()
            owner = int(fields[0]), (fields[1] if len(fields) > 1 else None)
        except (OSError, ValueError, IndexError):
            continue  # not provably a staging folder of brainprog's: left alone
        if not process_alive(*owner):
            shutil.rmtree(stale, ignore_errors=True)
    staging = out / f".partial-{os.getpid()}"
    staging.mkdir()
    write_atomic(staging / STAGING_OWNER, f"{os.getpid()} {process_start_time(os.getpid()) or ''}".strip())
    return staging
