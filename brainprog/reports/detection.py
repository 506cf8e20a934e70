"""Detection examples: one test image run through a program, every stage of the stream drawn.

The panel shows the input, the saliency map, the proto-object against the ground truth with its
F, and the four conspicuity maps on one shared colour scale (those the EFI does not read are
computed for display and marked).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from brainprog.ads.saliency import Detection
from brainprog.datasets.folds import read_folds_csv, train_test
from brainprog.primitives.catalogue import CONSPICUITY_MAPS, PRIORS
from brainprog.primitives.names import as_mathtext, paper_name
from brainprog.programs.trees import reads_prior, used_maps
from brainprog.protocol.config import config_from_dict
from brainprog.protocol.experiment import open_dataset
from brainprog.protocol.results import ResultsFolder, RunRecord
from brainprog.protocol.scoring import detection_scores
from brainprog.tracking.detectors import resolve_detector

__all__ = ["PROTO_RGB", "TRUTH_RGB", "Example", "test_examples", "example_figure"]

PROTO_RGB = (1.0, 0.85, 0.0)
TRUTH_RGB = (0.0, 0.75, 0.0)


@dataclass(frozen=True)
class Example:
    """One image, its ground truth and what the program made of it."""

    stem: str
    rgb: np.ndarray
    truth: np.ndarray
    detection: Detection
    used_maps: tuple[str, ...]
    """The conspicuity maps the EFI reads, and the centre prior CP if it reads it."""

    @property
    def scores(self) -> tuple[float, float, float]:
        """(F, precision, recall) of the proto-object against the truth (0 for a degenerate map)."""
        return detection_scores(self.detection, self.truth)


def test_examples(config: dict, folder: ResultsFolder, record: RunRecord) -> list[tuple[str, Example, float]]:
    """The best and the worst test image of ``record`` (a cross-validation run), each as
    (label, example, F recorded by the run); the images are read from the config's data path
    and resized to its evaluation resolution, as the run saw them.

    Raises a BrainprogError (ConfigError or DataError) when the data is not reachable.
    """
    run_config = config_from_dict(config)
    mapping, _ = read_folds_csv(folder.folds_csv)
    stems = train_test(mapping, int(record.group))[1]
    scores = record.summary["test_f_per_image"]
    dataset = open_dataset(run_config)
    detector = resolve_detector(str(record.program), resolution=None, all_maps=True)
    efi = detector.program.tree("EFI")
    used = tuple(name for name in CONSPICUITY_MAPS if name in used_maps(efi)) + (
        tuple(PRIORS) if reads_prior(efi) else ()
    )
    best = max(range(len(scores)), key=lambda i: (scores[i], -i))
    worst = min(range(len(scores)), key=lambda i: (scores[i], i))
    chosen = [("best test image", best)] + ([("worst test image", worst)] if worst != best else [])
    examples = []
    for label, index in chosen:
        rgb, truth = dataset.subset([stems[index]]).load(0, resolution=run_config.data.resolution)
        example = Example(stems[index], rgb, truth, detector.detect(rgb), used)
        examples.append((label, example, float(scores[index])))
    return examples


def _outline(mask: np.ndarray) -> np.ndarray:
    inner = mask.copy()
    inner[1:-1, 1:-1] = mask[1:-1, 1:-1] & mask[:-2, 1:-1] & mask[2:, 1:-1] & mask[1:-1, :-2] & mask[1:-1, 2:]
    return mask & ~inner


def _comparison(example: Example) -> np.ndarray:
    """The image dimmed, the proto-object filled yellow, the truth outlined green (float RGB)."""
    image = example.rgb.astype(float) / 255 * 0.6
    proto = example.detection.proto_object
    image[proto] = 0.45 * image[proto] + 0.55 * np.array(PROTO_RGB)
    image[_outline(example.truth)] = TRUTH_RGB
    return image


def example_figure(example: Example, *, label: str) -> Figure:
    """The panel of one example (``label``: why it was chosen, e.g. 'best test image')."""
    figure = Figure(figsize=(13, 6.4), layout="constrained")
    grid = figure.add_gridspec(2, 5, width_ratios=[1, 1, 1, 1, 0.06])
    top = [figure.add_subplot(grid[0, i]) for i in range(3)]
    info = figure.add_subplot(grid[0, 3])
    saliency_bar = figure.add_subplot(grid[0, 4])
    maps = [figure.add_subplot(grid[1, i]) for i in range(4)]
    maps_bar = figure.add_subplot(grid[1, 4])
    f, precision, recall = example.scores
    height, width = example.rgb.shape[:2]

    top[0].imshow(example.rgb)
    top[0].set_title(f"input {example.stem} ({width}×{height} px)", fontsize="small")
    saliency = np.abs(example.detection.saliency)
    extent = (0, width, height, 0)  # the maps are coarser than the image: shown over it, in image pixels
    shown = top[1].imshow(saliency, cmap="magma", extent=extent)
    figure.colorbar(shown, cax=saliency_bar, label="|SM|")
    peak = example.detection.peak
    top[1].plot([peak[0]], [peak[1]], "+", color="cyan", ms=12, mew=2)
    top[1].set_title("saliency map |SM| (+ peak)", fontsize="small")
    top[2].imshow(_comparison(example))
    top[2].set_title(f"proto-object vs truth: F = {f:.3f}", fontsize="small")
    top[2].legend(
        handles=[
            Patch(color=PROTO_RGB, label="proto-object"),
            Line2D([], [], color=TRUTH_RGB, lw=2, label="ground truth outline"),
        ],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.02),
        fontsize="x-small",
        ncols=2,
        frameon=False,
    )
    info.axis("off")
    lines = [
        label,
        f"F {f:.3f}   precision {precision:.3f}   recall {recall:.3f}",
        f"proto-object {int(example.detection.proto_object.sum())} px, truth {int(example.truth.sum())} px",
        f"EFI reads: {', '.join(as_mathtext(paper_name(m)) for m in example.used_maps) or 'no CM'}",
    ]
    if example.detection.degenerate:
        lines.append("degenerate saliency map (constant or not finite)")
    info.text(0, 0.95, "\n".join(lines), va="top", fontsize="small", family="monospace", wrap=True)

    conspicuity = example.detection.conspicuity
    values = [conspicuity[name] for name in CONSPICUITY_MAPS if name in conspicuity]
    low = min(float(v.min()) for v in values) if values else 0.0
    high = max(float(v.max()) for v in values) if values else 1.0
    shown = None
    for axes, name in zip(maps, CONSPICUITY_MAPS):
        if name in conspicuity:
            shown = axes.imshow(conspicuity[name], cmap="viridis", vmin=low, vmax=max(high, low + 1e-12), extent=extent)
        else:
            axes.text(0.5, 0.5, "not computed", ha="center", va="center", transform=axes.transAxes)
        read = "read by the EFI" if name in example.used_maps else "not read by the EFI"
        axes.set_title(f"{as_mathtext(paper_name(name))} ({read})", fontsize="small")
    if shown is not None:
        figure.colorbar(shown, cax=maps_bar, label="CM value (shared scale)")
    for axes in top + maps:
        axes.set_xticks([])
        axes.set_yticks([])
    figure.suptitle(f"Detection example: {label}", fontsize="medium")
    return figure
