"""Tracking figures: trajectory, error over time, OTB precision and success plots.

Each ``*_figure`` function returns a matplotlib :class:`~matplotlib.figure.Figure` (object API,
Agg canvas, no pyplot state); :func:`save_figure` writes it as PNG. The per-frame input is the
table of ``frames.csv`` (:func:`brainprog.tracking.outputs.read_frames_csv`), so a track folder
and a report draw the same pictures from the same file.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from brainprog.metrics import PRECISION_AT, PRECISION_THRESHOLDS, SUCCESS_THRESHOLDS
from brainprog.safety import write_atomic

__all__ = [
    "TRUTH_COLOUR",
    "ESTIMATE_COLOUR",
    "LINE_STYLES",
    "save_figure",
    "trajectory_figure",
    "errors_figure",
    "mean_curve",
    "precision_figure",
    "success_figure",
]

TRUTH_COLOUR = "tab:green"
ESTIMATE_COLOUR = "tab:red"
LINE_STYLES = ("-", "--", "-.", ":")
"""Trackers on one chart differ by colour and line style, so equal curves stay visible."""


def save_figure(figure: Figure, path: str | Path, *, dpi: int = 100) -> Path:
    """Write ``figure`` as a PNG with nothing clipped; return the path."""
    FigureCanvasAgg(figure)
    png = io.BytesIO()
    figure.savefig(png, format="png", dpi=dpi, bbox_inches="tight", pad_inches=0.1, facecolor="white")
    return write_atomic(path, png.getbuffer())


def trajectory_figure(frames: pd.DataFrame, *, title: str, size: tuple[int, int] | None = None) -> Figure:
    """Estimated path against the ground-truth centres, in image coordinates (y down)."""
    figure = Figure(figsize=(6, 4.8), layout="constrained")
    axes = figure.add_subplot()
    axes.plot(frames["truth_x"], frames["truth_y"], ".-", color=TRUTH_COLOUR, lw=1, ms=3, label="ground truth")
    axes.plot(frames["x"], frames["y"], ".-", color=ESTIMATE_COLOUR, lw=1, ms=3, label="estimate")
    start = frames.dropna(subset=["x"]).head(1)
    if len(start):
        axes.plot(
            start["x"],
            start["y"],
            "o",
            mfc="none",
            color="black",
            ms=8,
            label=f"first estimate (frame {int(start['index'].iloc[0])})",
        )
    if size is not None:
        axes.set_xlim(0, size[0])
        axes.set_ylim(size[1], 0)
        axes.set_aspect("equal", adjustable="box")
    else:
        axes.invert_yaxis()
        axes.set_aspect("equal", adjustable="datalim")
    axes.set_xlabel("x (px)")
    axes.set_ylabel("y (px, down)")
    axes.set_title(f"Trajectory: {title}")
    axes.grid(alpha=0.3)
    axes.legend(loc="best", fontsize="small")
    return figure


def errors_figure(frames: pd.DataFrame, *, title: str) -> Figure:
    """The OTB box-centre error and the gaze point's distance to the mask centroid (left axis) and box
    IoU (right axis) per frame; lost frames marked."""
    figure = Figure(figsize=(7.5, 3.8), layout="constrained")
    axes = figure.add_subplot()
    lines = axes.plot(
        frames["index"], frames["otb_center_error"], "-", color="tab:blue", lw=1.2, label="OTB box-centre error (px)"
    )
    lines += axes.plot(
        frames["index"], frames["centroid_error"], "--", color="tab:green", lw=1.0, label="gaze to centroid (px)"
    )
    lines.append(axes.axhline(PRECISION_AT, color="grey", ls=":", lw=1, label=f"{PRECISION_AT:g} px threshold"))
    lost = frames[frames["lost"] == 1]
    if len(lost):
        lines += axes.plot(lost["index"], np.zeros(len(lost)), "kx", ms=5, label="lost")
    axes.set_ylim(bottom=0)
    axes.set_xlabel("frame")
    axes.set_ylabel("error (px)")
    iou_axes = axes.twinx()
    lines += iou_axes.plot(frames["index"], frames["iou"], "-", color="tab:purple", lw=1, alpha=0.7, label="box IoU")
    iou_axes.set_ylim(0, 1.02)
    iou_axes.set_ylabel("box IoU (0-1)")
    axes.set_title(f"Error over time: {title}")
    axes.grid(alpha=0.3)
    axes.legend(handles=lines, loc="upper left", fontsize="small", framealpha=0.9)
    return figure


def mean_curve(summaries: list[dict], key: str) -> np.ndarray | None:
    """The mean of the summaries' ``key`` curves (OTB's overall plot), skipping sequences without one."""
    curves = [s[key] for s in summaries if s.get(key)]
    return np.mean(np.asarray(curves, dtype=float), axis=0) if curves else None


def _style(number: int, label: str) -> str:
    """Oracles dashed; every other tracker in :data:`LINE_STYLES`' other styles, by turn."""
    if label.startswith("oracle"):
        return "--"
    others = [style for style in LINE_STYLES if style != "--"]
    return others[number % len(others)]


def precision_figure(curves: dict[str, list[dict]], *, title: str) -> Figure:
    """OTB precision plot (box-centre error): for each label (a tracker), its mean precision curve
    over its sequences; the legend gives the precision at 20 px; oracles dashed."""
    figure = Figure(figsize=(5.5, 4.4), layout="constrained")
    axes = figure.add_subplot()
    for number, (label, summaries) in enumerate(curves.items()):
        style = _style(number, label)
        curve = mean_curve(summaries, "otb_precision_curve")
        if curve is None:
            axes.plot([], [], label=f"{label} (no scored frame)")
            continue
        at = float(np.interp(PRECISION_AT, PRECISION_THRESHOLDS, curve))
        axes.plot(PRECISION_THRESHOLDS, curve, style, lw=1.8, label=f"{label} [{at:.3f} at {PRECISION_AT:g} px]")
    axes.axvline(PRECISION_AT, color="grey", ls=":", lw=1)
    axes.set_xlim(0, PRECISION_THRESHOLDS[-1])
    axes.set_ylim(-0.02, 1.02)
    axes.set_xlabel("box-centre error threshold (px)")
    axes.set_ylabel("precision (share of frames)")
    axes.set_title(f"OTB precision plot: {title}")
    axes.grid(alpha=0.3)
    axes.legend(loc="best", fontsize="small")
    return figure


def success_figure(curves: dict[str, list[dict]], *, title: str) -> Figure:
    """OTB success plot: for each label, its mean success curve; the legend gives the AUC; oracles dashed."""
    figure = Figure(figsize=(5.5, 4.4), layout="constrained")
    axes = figure.add_subplot()
    for number, (label, summaries) in enumerate(curves.items()):
        style = _style(number, label)
        curve = mean_curve(summaries, "otb_success_curve")
        if curve is None:
            axes.plot([], [], label=f"{label} (no scored frame)")
            continue
        axes.plot(SUCCESS_THRESHOLDS, curve, style, lw=1.8, label=f"{label} [AUC {curve.mean():.3f}]")
    axes.set_xlim(0, 1)
    axes.set_ylim(-0.02, 1.02)
    axes.set_xlabel("overlap threshold (box IoU)")
    axes.set_ylabel("success rate (share of frames)")
    axes.set_title(f"OTB success plot: {title}")
    axes.grid(alpha=0.3)
    axes.legend(loc="best", fontsize="small")
    return figure
