"""The Pareto front's frames-per-second axis labels round rates that do not collide."""

import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from brainprog.paths import checkout_root
from brainprog.protocol.fronts import nondominated
from brainprog.protocol.results import ResultsFolder
from brainprog.reports.figures import FPS_TICK_GAP, front_figure

PARETO = checkout_root() / "results" / "horse_5fold_pareto"


def _fps_labels(figure):
    """The fps ticks inside the axis, their labels' boxes on the drawn figure and the axis's ms range."""
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    (axes,) = figure.axes
    (top,) = axes.child_axes
    low, high = axes.get_xlim()
    inside = [(t, label) for t, label in zip(top.get_xticks(), top.get_xticklabels()) if low <= 1000 / t <= high]
    boxes = sorted((label.get_window_extent(renderer=canvas.get_renderer()) for _, label in inside), key=lambda b: b.x0)
    return [t for t, _ in inside], boxes, (low, high)


def _front(ms_low: float, ms_high: float) -> pd.DataFrame:
    ms = pd.Series([ms_low + (ms_high - ms_low) * i / 9 for i in range(10)])
    return pd.DataFrame({"fold": 0, "run": 0, "predicted_ms": ms, "test_f": 0.3 + 0.05 * ms.rank()})


@pytest.mark.parametrize(("low", "high"), [(0.55, 1.7), (0.05, 40.0), (2.0, 2.5), (10.0, 300.0)])
def test_fps_labels_are_round_spaced_and_never_overlap(low, high):
    table = _front(low, high)
    ticks, boxes, (left, right) = _fps_labels(
        front_figure(table, nondominated(table, "test_f"), column="test_f", resolution=(160, 120))
    )
    assert len(ticks) >= 2, ticks
    positions = sorted(1000 / t for t in ticks)
    assert all(b - a >= FPS_TICK_GAP * (right - left) - 1e-9 for a, b in zip(positions, positions[1:]))
    assert all(float(f"{t:.2g}") == t for t in ticks), ticks  # round rates
    assert all(a.x1 < b.x0 for a, b in zip(boxes, boxes[1:])), "fps labels overlap"


def test_the_checked_in_front_has_separate_fps_labels():
    table = ResultsFolder(PARETO).front_table()
    figure = front_figure(table, nondominated(table, "test_f"), column="test_f", resolution=(160, 120))
    ticks, boxes, _ = _fps_labels(figure)
    assert len(ticks) >= 3 and all(a.x1 < b.x0 for a, b in zip(boxes, boxes[1:]))
