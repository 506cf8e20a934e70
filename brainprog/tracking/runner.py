"""One tracking run written to a folder: per-frame CSV, summary JSON, plots, annotated video and strip."""

from __future__ import annotations

from pathlib import Path

from brainprog.datasets.videos import VideoSource
from brainprog.records import write_json
from brainprog.tracking.outputs import write_frames_csv
from brainprog.tracking.plots import plot_errors, plot_precision, plot_trajectory
from brainprog.tracking.rendering import AnnotatedVideo
from brainprog.tracking.scoring import FrameScore, evaluate
from brainprog.tracking.trackers import Tracker

OUTPUT_FILES = (
    "frames.csv",
    "summary.json",
    "trajectory.png",
    "errors.png",
    "precision.png",
    "annotated.mp4",
    "strip.png",
)
"""What :func:`track_to_folder` writes into its folder."""


def track_to_folder(
    tracker: Tracker, source: VideoSource, out: str | Path, *, settings: dict
) -> tuple[list[FrameScore], dict]:
    """Track ``source``, score every frame, and write :data:`OUTPUT_FILES` into ``out``.

    ``settings`` (tracker name, program, options) head the summary. Returns the per-frame
    scores and the summary as written to ``summary.json``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    video = AnnotatedVideo(out / "annotated.mp4", out / "strip.png", size=source.size, frames=len(source))
    try:
        scores, summary = evaluate(tracker, source, video=video)
    finally:
        video.close()
    summary = {"sequence": source.name, "video": str(source.path), **settings, **summary}
    write_frames_csv(scores, out / "frames.csv")
    write_json(out / "summary.json", summary)
    title = f"{source.name} · {settings.get('tracker', tracker.name)}"
    plot_trajectory(scores, out / "trajectory.png", title=title, size=source.size)
    plot_errors(scores, out / "errors.png", title=title)
    plot_precision(summary, out / "precision.png", title=title)
    return scores, summary
