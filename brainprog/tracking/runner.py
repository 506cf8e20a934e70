"""One tracking run written to a folder (per-frame CSV, summary JSON, annotated video and strip, plots if asked),
and one scanpath of fixations (:func:`fixations_to_folder`)."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np

from brainprog.datasets.readers import write_png
from brainprog.datasets.videos import VideoSource
from brainprog.errors import ConfigError
from brainprog.geometry import Box
from brainprog.provenance import versions
from brainprog.records import write_json
from brainprog.safety import process_alive, process_start_time, write_atomic
from brainprog.tracking.detectors import Detector
from brainprog.tracking.fixations import IORParams, scanpath
from brainprog.tracking.outputs import read_frames_csv, write_fixations_csv, write_frames_csv
from brainprog.tracking.rendering import (
    FIXATION_LEGEND,
    AnnotatedVideo,
    OverlayVideo,
    browser_codec,
    draw_fixations,
    with_legend,
)
from brainprog.tracking.scoring import FrameScore, evaluate, inside
from brainprog.tracking.trackers import Tracker

__all__ = [
    "STAGING_OWNER",
    "PLOTS",
    "output_files",
    "check_start_frame",
    "draw_track_plots",
    "track_to_folder",
    "fixations_to_folder",
]

STAGING_OWNER = ".owner"
"""The file in a staging folder ``OUT/.partial-PID`` naming the run that made it (its PID and start time)."""

PLOTS = ("trajectory.png", "errors.png", "precision.png", "success.png")
"""The figures :func:`track_to_folder` draws when asked (``brainprog report`` draws them from the folder)."""


def output_files(*, video: bool = True, plots: bool = False) -> tuple[str, ...]:
    """What :func:`track_to_folder` writes into its folder (the video's suffix is its codec's)."""
    written = ("frames.csv", "summary.json", *(PLOTS if plots else ()))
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
    from brainprog.tracking.plots import errors_figure, precision_figure, save_figure, success_figure, trajectory_figure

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
    plots: bool = False,
) -> tuple[list[FrameScore], dict]:
    """Track ``source`` from ``start_frame``, score every frame, and write :func:`output_files` into ``out``
    (without the annotated video and strip when ``video`` is False: writing them is most of the time;
    with the :data:`PLOTS` when ``plots`` is True, drawn while the video's last frames are encoded).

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
            summary = {
                "sequence": source.name,
                "video": str(source.path),
                "size": list(source.size),
                **settings,
                **summary,
            }
            summary.setdefault("tracker", tracker.name)
            write_frames_csv(scores, staging / "frames.csv")
            write_json(staging / "summary.json", summary)
            if plots:  # while the encoder thread finishes the video
                draw_track_plots(read_frames_csv(staging / "frames.csv"), summary, staging, size=source.size)
        finally:
            if annotated is not None:
                annotated.close()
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


def fixations_to_folder(
    source: VideoSource,
    detector: Detector,
    out: Path,
    *,
    params: IORParams,
    per_frame: int = 1,
    seed: int | None = None,
    program: str,
) -> tuple[dict, tuple[str, ...]]:
    """The saccadic scanpath of ``detector`` over ``source`` (papers/002 Eq. 1 and 7) written into ``out``.

    Parameters
    ----------
    source : VideoSource
        The video; a frame with ground truth scores whether each fixation lies inside the object.
    detector : Detector
        Its saliency map drives the saccades.
    out : Path
        An existing folder: ``fixations.csv``, ``summary.json``, ``scanpath.png`` (the path over
        the last frame) and an overlay video go there.
    params : IORParams
        Inhibition of return.
    per_frame : int
        Fixations per frame.
    seed : int, optional
        Draw each fixation from P_fix with this seed instead of taking its mode.
    program : str
        The program's name, as the summary records it.

    Returns
    -------
    summary : dict
        What ``summary.json`` holds: counts, inside rate, mean saccade, detector time, versions.
    files : tuple of str
        The names of the files written.
    """
    frame_shape = (source.size[1], source.size[0])
    rng = None if seed is None else np.random.default_rng(seed)
    frames, seconds = [], []

    def saliency_maps():
        for frame in source:
            began = time.perf_counter()
            found = detector.detect(frame.rgb)
            seconds.append(time.perf_counter() - began)
            frames.append(frame)
            yield found.saliency

    video = OverlayVideo(out / "overlay", size=source.size, legend=FIXATION_LEGEND)
    rows, path, last = [], [], None
    try:
        for fixations, ior in scanpath(
            saliency_maps(), params=params, per_map=per_frame, frame_shape=frame_shape, rng=rng
        ):
            frame = frames[-1]
            has_truth = frame.truth.mask is not None or frame.truth.box is not None
            for order, fixation in enumerate(fixations):
                hit = inside(fixation.position, frame.truth) if has_truth else None
                x, y = fixation.position
                rows.append(
                    (frame.index, order, round(x, 2), round(y, 2), fixation.saliency, fixation.probability, hit)
                )
                path.append(fixation.position)
            video.add(draw_fixations(frame.rgb, path[-10 * per_frame :], ior=ior.values, truth=frame.truth.mask))
            last = frame
            frames.clear()
    finally:
        video.close()
    write_fixations_csv(rows, out / "fixations.csv")
    if last is not None:
        picture = with_legend(draw_fixations(last.rgb, path, truth=last.truth.mask), FIXATION_LEGEND[:3])
        write_png(out / "scanpath.png", picture)
    scored = [row[-1] for row in rows if row[-1] is not None]
    steps = [float(np.hypot(b[0] - a[0], b[1] - a[1])) for a, b in zip(path, path[1:])]
    summary = {
        "sequence": source.name,
        "video": str(source.path),
        "program": program,
        "resolution": None if detector.resolution is None else list(detector.resolution),
        "per_frame": per_frame,
        "ior": {"sigma": params.sigma, "decay": params.decay},
        "sampled": seed is not None,
        "seed": seed,
        "frames": len(seconds),
        "fixations": len(rows),
        "inside_rate": sum(scored) / len(scored) if scored else None,
        "mean_saccade_px": float(np.mean(steps)) if steps else None,
        "detector_ms_per_frame": 1000 * float(np.mean(seconds)) if seconds else None,
        "video_codec": video.codec,
        "versions": versions(),
    }
    write_json(out / "summary.json", summary)
    return summary, ("fixations.csv", "summary.json", "scanpath.png", video.path.name)
