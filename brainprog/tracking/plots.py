"""Per-sequence plots of a tracker: trajectory, error over time, precision curve."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from brainprog.metrics import PRECISION_AT, PRECISION_THRESHOLDS
from brainprog.tracking.scoring import FrameScore


def _save(figure: Figure, path: str | Path) -> None:
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=100, bbox_inches="tight")


def plot_trajectory(
    scores: Sequence[FrameScore], path: str | Path, *, title: str = "", size: tuple[int, int] | None = None
) -> None:
    """Estimated path against the ground-truth centres, in image coordinates (y down)."""
    figure = Figure(figsize=(6, 4.5))
    axes = figure.add_subplot()
    axes.plot([s.truth_x for s in scores], [s.truth_y for s in scores], "g.-", lw=1, ms=3, label="ground truth")
    axes.plot([s.x for s in scores], [s.y for s in scores], "r.-", lw=1, ms=3, label="estimate")
    if size is not None:
        axes.set_xlim(0, size[0])
        axes.set_ylim(size[1], 0)
    else:
        axes.invert_yaxis()
    axes.set_aspect("equal", adjustable="datalim" if size is None else "box")
    axes.set_xlabel("x (px)")
    axes.set_ylabel("y (px)")
    axes.set_title(title or "trajectory")
    axes.legend(loc="best")
    _save(figure, path)


def plot_errors(scores: Sequence[FrameScore], path: str | Path, *, title: str = "") -> None:
    """Centre-location error and box IoU over time; lost frames marked."""
    figure = Figure(figsize=(7, 3.5))
    axes = figure.add_subplot()
    index = [s.index for s in scores]
    axes.plot(index, [s.center_error for s in scores], "b-", lw=1, label="centre error (px)")
    axes.axhline(PRECISION_AT, color="grey", ls=":", lw=1)
    lost = [s.index for s in scores if s.lost]
    if lost:
        axes.plot(lost, [0] * len(lost), "kx", ms=4, label="lost")
    axes.set_ylim(bottom=0)
    axes.set_xlabel("frame")
    axes.set_ylabel("centre error (px)")
    iou_axes = axes.twinx()
    iou_axes.plot(index, [s.iou for s in scores], "m-", lw=0.8, alpha=0.6)
    iou_axes.set_ylim(0, 1)
    iou_axes.set_ylabel("box IoU", color="m")
    axes.set_title(title or "error over time")
    axes.legend(loc="upper left")
    _save(figure, path)


def plot_precision(summary: dict, path: str | Path, *, title: str = "") -> None:
    """The precision curve (share of frames within t px of the truth, t = 0..50)."""
    figure = Figure(figsize=(5, 4))
    axes = figure.add_subplot()
    curve = summary["precision_curve"] or [0.0] * len(PRECISION_THRESHOLDS)
    axes.plot(PRECISION_THRESHOLDS, curve, "b-")
    axes.axvline(PRECISION_AT, color="grey", ls=":", lw=1)
    axes.set_xlim(0, PRECISION_THRESHOLDS[-1])
    axes.set_ylim(0, 1.02)
    axes.set_xlabel("location error threshold (px)")
    axes.set_ylabel("precision")
    value = summary["precision_20px"]
    default = "precision (no scored frame)" if value is None else f"precision at {PRECISION_AT:g} px = {value:.3f}"
    axes.set_title(title or default)
    _save(figure, path)
