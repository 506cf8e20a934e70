"""The figures of an evolution experiment: papers/001 Fig. 8 (fitness, diversity, nodes, depth per
generation over runs), Fig. 9 (primitive use in the best programs), the test F of every run, and the
Pareto fronts of a two-objective experiment.

Every function returns a matplotlib :class:`~matplotlib.figure.Figure` built with the object API
(save it with :func:`brainprog.tracking.plots.save_figure`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from brainprog.primitives.names import as_mathtext, paper_name
from brainprog.programs.trees import KIND_NAMES

__all__ = [
    "KIND_COLOURS",
    "ROLE_COLOURS",
    "fitness_figure",
    "diversity_figure",
    "complexity_figure",
    "USAGE_TOP",
    "usage_figure",
    "test_f_figure",
    "front_figure",
    "FPS_MANTISSAS",
    "FPS_TICK_GAP",
]

KIND_COLOURS = {"EVO_O": "tab:blue", "EVO_C": "tab:orange", "EVO_S": "tab:green", "EFI": "tab:purple"}
ROLE_COLOURS = {"function": "tab:blue", "terminal": "tab:orange"}


def _label(name: str) -> str:
    """A tree kind, function or terminal as the papers name it (:mod:`brainprog.primitives.names`)."""
    return as_mathtext(paper_name(name))


def _band(
    axes, table: pd.DataFrame, column: str, *, colour: str, label: str, style: str = "-", shade: bool = False
) -> None:
    """The mean of ``column`` over runs per generation (and, with ``shade``, its min-max range)."""
    grouped = table.groupby("generation")[column]
    mean = grouped.mean()
    axes.plot(mean.index, mean.to_numpy(), style, color=colour, lw=1.8, label=label)
    if shade:
        axes.fill_between(mean.index, grouped.min().to_numpy(), grouped.max().to_numpy(), color=colour, alpha=0.15)
    axes.xaxis.set_major_locator(MaxNLocator(integer=True))


def _runs_note(table: pd.DataFrame, *, shade: bool = False) -> str:
    runs = table["run_label"].nunique()
    return f"mean over {runs} run{'s' if runs != 1 else ''}" + (", shaded: min-max range" if shade else "")


def fitness_figure(table: pd.DataFrame) -> Figure:
    """Fig. 8 a: best, mean and median fitness (training F) per generation."""
    figure = Figure(figsize=(6.5, 4.2), layout="constrained")
    axes = figure.add_subplot()
    for column, colour, label in (
        ("best", "tab:red", "best individual"),
        ("mean", "tab:blue", "population mean"),
        ("median", "tab:green", "population median"),
    ):
        _band(axes, table, column, colour=colour, label=label, shade=True)
    axes.set_ylim(0, 1)
    axes.set_xlabel("generation")
    axes.set_ylabel("fitness (training F, 0-1)")
    axes.set_title(f"Fitness per generation ({_runs_note(table, shade=True)})", fontsize="medium")
    axes.grid(alpha=0.3)
    axes.legend(loc="lower right", fontsize="small")
    return figure


def diversity_figure(table: pd.DataFrame) -> Figure:
    """Fig. 8 b: share of unique trees per kind (left axis) and mean fitness-space distance (right)."""
    figure = Figure(figsize=(6.5, 4.2), layout="constrained")
    axes = figure.add_subplot()
    scaled = table.assign(**{f"unique_{k}": 100 * table[f"unique_{k}"] for k in KIND_NAMES})
    for kind in KIND_NAMES:
        _band(axes, scaled, f"unique_{kind}", colour=KIND_COLOURS[kind], label=f"unique {_label(kind)} trees")
    axes.set_ylim(0, 102)
    axes.set_xlabel("generation")
    axes.set_ylabel("unique trees (% of population)")
    distance_axes = axes.twinx()
    _band(distance_axes, table, "fitness_distance", colour="black", label="fitness-space distance", style="--")
    distance_axes.set_ylim(bottom=0)
    distance_axes.set_ylabel("mean distance of per-image F vectors")
    handles = axes.get_legend_handles_labels()[0] + distance_axes.get_legend_handles_labels()[0]
    axes.legend(handles=handles, loc="lower left", fontsize="small", framealpha=0.9)
    axes.set_title(f"Diversity per generation ({_runs_note(table)})", fontsize="medium")
    axes.grid(alpha=0.3)
    return figure


def complexity_figure(table: pd.DataFrame, *, max_depth: int) -> Figure:
    """Fig. 8 c-d: mean nodes and mean depth per tree kind, with the dynamic and hard depth limits."""
    figure = Figure(figsize=(11, 4.2), layout="constrained")
    nodes, depth = figure.subplots(1, 2)
    for kind in KIND_NAMES:
        _band(nodes, table, f"nodes_{kind}", colour=KIND_COLOURS[kind], label=_label(kind))
        _band(depth, table, f"depth_{kind}", colour=KIND_COLOURS[kind], label=_label(kind))
    _band(depth, table, "dynamic_max_depth", colour="grey", label="dynamic depth limit", style="--")
    depth.axhline(max_depth, color="black", ls=":", lw=1, label=f"hard depth limit ({max_depth})")
    for axes, what, unit in ((nodes, "Nodes", "mean nodes per tree"), (depth, "Depth", "mean tree depth (levels)")):
        axes.set_xlabel("generation")
        axes.set_ylabel(unit)
        axes.set_ylim(0, axes.get_ylim()[1] * 1.3)  # room for the legend above the lines
        axes.set_title(f"{what} per tree kind", fontsize="medium")
        axes.grid(alpha=0.3)
        axes.legend(loc="upper left", fontsize="small", ncols=3)
    figure.suptitle(f"Complexity of the population ({_runs_note(table)})", fontsize="medium")
    return figure


USAGE_TOP = 20
"""Names shown per tree kind in :func:`usage_figure` (the most used)."""


def usage_figure(usage: pd.DataFrame, *, programs: int, readers: dict[str, int]) -> Figure:
    """Fig. 9: for each tree kind, the share of the best programs using each function and terminal,
    counted only where the EFI reads that tree's map (``readers[kind]`` programs); the
    :data:`USAGE_TOP` most used names per kind."""
    figure = Figure(figsize=(12, 7.5), layout="constrained")
    panels = figure.subplots(1, len(KIND_NAMES))
    per_kind = {k: usage[usage["kind"] == k].sort_values(["programs", "count"], ascending=False) for k in KIND_NAMES}
    rows_shown = max(1, max(min(len(rows), USAGE_TOP) for rows in per_kind.values()))
    for axes, kind in zip(panels, KIND_NAMES):
        rows = per_kind[kind].head(USAGE_TOP)
        share = 100 * rows["programs"].to_numpy()
        positions = np.arange(len(rows))
        axes.barh(positions, share, color=[ROLE_COLOURS[r] for r in rows["role"]], height=0.7)
        for y, value, count in zip(positions, share, rows["count"]):
            axes.text(value + 1.5, y, f"{int(count)}×", va="center", fontsize="x-small")
        axes.set_yticks(positions, [_label(name) for name in rows["name"]])
        axes.set_ylim(rows_shown - 0.5, -0.5)
        axes.set_xlim(0, 118)
        axes.set_xlabel("best programs using it (%)")
        read = readers.get(kind, 0)
        where = "always read" if kind == "EFI" else f"read by the EFI in {read} of {programs}"
        hidden = len(per_kind[kind]) - len(rows)
        more = f"\n{hidden} rarer name{'s' if hidden > 1 else ''} not shown" if hidden > 0 else ""
        axes.set_title(f"{_label(kind)}\n({where}){more}", fontsize="medium")
        axes.grid(axis="x", alpha=0.3)
        if not len(rows):
            axes.text(0.5, 0.5, "never read", ha="center", va="center", transform=axes.transAxes)
    figure.legend(
        handles=[Patch(color=c, label=r) for r, c in ROLE_COLOURS.items()]
        + [Patch(color="none", label="n× = nodes over all best programs")],
        loc="outside lower center",
        ncols=3,
        fontsize="small",
    )
    figure.suptitle(f"Use of functions and terminals in the {programs} best programs", fontsize="medium")
    return figure


def test_f_figure(results: pd.DataFrame, baselines: pd.DataFrame) -> Figure:
    """Tables 5-6 at a glance: training and test F of every run per fold, with the baselines."""
    figure = Figure(figsize=(6.5, 4.2), layout="constrained")
    axes = figure.add_subplot()
    folds = sorted(results["fold"].unique())
    for offset, column, colour, label in (
        (-0.12, "train_f", "tab:blue", "train F"),
        (0.12, "test_f", "tab:red", "test F"),
    ):
        for fold in folds:
            values = results.loc[results["fold"] == fold, column]
            axes.plot(np.full(len(values), fold + offset), values, "o", color=colour, mfc="none", ms=6)
        axes.plot([], [], "o", color=colour, mfc="none", label=f"{label} of a run")
    for column, marker, colour, label in (
        ("itti_test_f", "_", "black", "Itti-Koch test F"),
        ("ellipse_test_f", "_", "tab:green", "central ellipse test F"),
    ):
        if column in baselines:
            axes.plot(baselines["fold"], baselines[column], marker, color=colour, ms=22, mew=2.5, label=label)
    axes.set_xticks(folds, [str(f) for f in folds])
    axes.set_xlim(min(folds) - 0.6, max(folds) + 0.6)
    axes.set_ylim(0, 1)
    axes.set_xlabel("test fold")
    axes.set_ylabel("F-measure (0-1)")
    axes.set_title("Training and test F per fold and run", fontsize="medium")
    axes.grid(axis="y", alpha=0.3)
    axes.legend(loc="lower right", fontsize="small")
    return figure


def front_figure(table: pd.DataFrame, pooled: pd.DataFrame, *, column: str, resolution: tuple[int, int]) -> Figure:
    """Accuracy (``column``) against predicted milliseconds per frame of every run's Pareto front (thin, one
    colour per fold), the front of all of them (bold), and frames per second on the top axis."""
    figure = Figure(figsize=(6.5, 4.4), layout="constrained")
    axes = figure.add_subplot()
    groups = sorted(table["fold"].astype(str).unique())
    colours = dict(zip(groups, [f"C{i}" for i in range(len(groups))]))
    for (fold, _), run in table.groupby([table["fold"].astype(str), "run"], sort=True):
        run = run.sort_values("predicted_ms")
        axes.plot(run["predicted_ms"], run[column], "o-", color=colours[fold], lw=0.8, ms=3, alpha=0.55)
    for fold, colour in colours.items():
        axes.plot([], [], "o-", color=colour, lw=0.8, ms=3, label=f"fold {fold} runs")
    axes.plot(pooled["predicted_ms"], pooled[column], "s-", color="black", lw=2, ms=6, label="front of all runs")
    width, height = resolution
    axes.set_xlabel(f"predicted ms per frame at {width}×{height} (cost model)")
    axes.set_ylabel(("test F" if column == "test_f" else "training F") + " (0-1)")
    top = axes.secondary_xaxis("top", functions=(_per_second, _per_second))
    top.set_xticks(_fps_ticks(*axes.get_xlim()))
    top.set_xlabel("frames per second")
    axes.grid(alpha=0.3)
    axes.legend(loc="lower right", fontsize="small")
    return figure


FPS_MANTISSAS = (1, 1.2, 1.5, 2, 2.5, 3, 4, 5, 6, 8)
"""Round frame rates the fps axis may label (times a power of ten)."""
FPS_TICK_GAP = 0.12
"""The least distance between two fps labels, as a share of the axis width."""


def _fps_ticks(low_ms: float, high_ms: float) -> list[float]:
    """Round frame rates to label on an axis of ``low_ms`` to ``high_ms`` per frame, at least
    :data:`FPS_TICK_GAP` of its width apart (frames per second crowd where the milliseconds are few)."""
    gap = FPS_TICK_GAP * (high_ms - low_ms)
    low_ms = max(low_ms, gap)  # near 0 ms the rates run to infinity: the first label one gap from 0
    decades = range(int(np.floor(np.log10(1000 / high_ms))), int(np.ceil(np.log10(1000 / low_ms))) + 1)
    rates = sorted(m * 10.0**d for d in decades for m in FPS_MANTISSAS)
    ticks, last = [], -np.inf
    for fps in reversed(rates):  # from the fewest milliseconds
        ms = 1000 / fps
        if low_ms <= ms <= high_ms and ms - last >= gap:
            ticks.append(fps)
            last = ms
    return ticks


def _per_second(ms):
    """ms per frame <-> frames per second (its own inverse); 0 maps to infinity without a warning."""
    ms = np.asarray(ms, dtype=float)
    with np.errstate(divide="ignore"):
        return 1000.0 / ms
