"""One comparison of every attention method on the same data, as a reviewer asks for it.

Images: every method is scored on the test folds of an evolution's results folder (its
``folds.csv``), through the one scorer (:func:`~brainprog.protocol.scoring.score_image_set`;
the pixel classifier's mask and the ellipse as plain mask F, as in ``baselines.csv``). The
evolved programs are the folder's per-fold best runs (by training F), not evolved again.

Trackers: on every sequence, every method is scored from the frame after the last teaching
frame through the one tracking scorer (:func:`~brainprog.tracking.scoring.evaluate`), as
``brainprog teach`` and ``benchmarks/teach_track.py`` score them.

Every method says what it was given (:data:`GIVEN`).
"""

from __future__ import annotations

import csv
import io
import math
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from brainprog.errors import ConfigError
from brainprog.paths import SHARED, expand_shared
from brainprog.protocol.config import build_strict, read_config_data
from brainprog.provenance import source_commit, versions
from brainprog.records import write_json
from brainprog.safety import MAX_RESOLUTION_SIDE, MAX_SEED, MIN_IMAGE_SIDE, check_name, write_atomic

__all__ = [
    "IMAGE_METHODS",
    "TRACKER_METHODS",
    "ROWS",
    "FIXED_POINTS",
    "GIVEN",
    "TRACKER_KEYS",
    "REFERENCE_LABELS",
    "ImagePart",
    "TrackerPart",
    "CompareConfig",
    "REQUIRED",
    "load_compare_config",
    "ADS_METHODS",
    "compare_images",
    "tracker_sequences",
    "compare_trackers",
    "summary_rows",
    "markdown_table",
    "write_csv",
    "compare_to_folder",
]

IMAGE_METHODS = ("evolved", "itti", "itti-topdown", "itti-topdown-context", "pixel-classifier", "central-ellipse")
"""Methods scored on the image folds."""
TRACKER_METHODS = (
    "taught",
    "evolved",
    "itti",
    "itti-topdown",
    "itti-topdown-context",
    "csrt",
    "kcf",
    "mil",
    "frame-centre",
    "frozen",
    "truth-box",
    "truth-centroid",
    "truth-mask",
)
"""Methods scored on the sequences."""
ROWS = (
    ("Evolved programs (brain programming)", "evolved", "evolved"),
    ("Taught model (teach: evolved + appearance, ensemble)", None, "taught"),
    ("Itti-Koch", "itti", "itti"),
    ("Top-down Itti-Koch (papers/003 §4.2.1)", "itti-topdown", "itti-topdown"),
    ("Top-down Itti-Koch, context network (§4.2.2)", "itti-topdown-context", "itti-topdown-context"),
    ("Pixel classifier (features + random forest)", "pixel-classifier", None),
    ("Central ellipse / frame centre", "central-ellipse", "frame-centre"),
    ("CSRT", None, "csrt"),
    ("KCF", None, "kcf"),
    ("MIL", None, "mil"),
    ("Frozen last teaching box", None, "frozen"),
    ("Oracle: the truth box", None, "truth-box"),
    ("Oracle: the truth centroid, last teaching box's size", None, "truth-centroid"),
    ("Oracle: the truth mask (gaze at its pixel nearest the centroid)", None, "truth-mask"),
)
"""The table's rows: label, image method, tracker method (None: not run on that part)."""
FIXED_POINTS = ("frame-centre", "frozen", "truth-box", "truth-centroid", "truth-mask")
"""Tracker methods that answer without looking at the frame: their fps says nothing."""
GIVEN = {
    ("images", "evolved"): "training folds (evolution; the results folder's best run per fold)",
    ("images", "itti"): "nothing",
    ("images", "itti-topdown"): "training folds (weights fitted per image, averaged)",
    ("images", "itti-topdown-context"): "training folds (weights per image, network on map energies)",
    ("images", "pixel-classifier"): "training folds (500 pixels an image)",
    ("images", "central-ellipse"): "nothing",
    ("trackers", "taught"): "teaching frames' masks (evolution, appearance); last teaching box",
    ("trackers", "evolved"): "nothing of the video (the images' handed-on program, open loop)",
    ("trackers", "itti"): "nothing (open loop)",
    ("trackers", "itti-topdown"): "teaching frames' masks (weights), open loop",
    ("trackers", "itti-topdown-context"): "teaching frames' masks (weights, network), open loop",
    ("trackers", "csrt"): "last teaching frame's box",
    ("trackers", "kcf"): "last teaching frame's box",
    ("trackers", "mil"): "last teaching frame's box",
    ("trackers", "frame-centre"): "last teaching box's size",
    ("trackers", "frozen"): "last teaching frame's box",
    ("trackers", "truth-box"): "every frame's truth box",
    ("trackers", "truth-centroid"): "every frame's truth mask; last teaching box's size",
    ("trackers", "truth-mask"): "every frame's truth mask",
}
TRACKER_KEYS = (
    "otb_precision_20px",
    "otb_success_auc",
    "otb_success_rate",
    "davis_j",
    "davis_f",
    "inside_rate",
    "centroid_precision_20px",
    "inside_rate_offset",
    "centroid_precision_20px_offset",
    "lost_rate",
    "fps",
)
"""Per-sequence numbers kept for every tracker (``*_offset``: every gaze point moved by the teaching frames'
offset, :func:`brainprog.tracking.scoring.evaluate`)."""
REFERENCE_LABELS = {
    "frame-centre": "frame centre",
    "frozen": "frozen box",
    "truth-box": "oracle: truth box",
    "truth-centroid": "oracle: truth centroid",
    "truth-mask": "oracle: truth mask",
}
"""The comparison's names of the references of :mod:`brainprog.tracking.references`."""


def _resolution(name: str, value) -> None:
    if len(value) != 2 or not MIN_IMAGE_SIDE <= min(value) <= max(value) <= MAX_RESOLUTION_SIDE:
        raise ValueError(
            f"{name} must be [width, height], each in [{MIN_IMAGE_SIDE}, {MAX_RESOLUTION_SIDE}], got {list(value)}"
        )


def _methods(name: str, value: tuple[str, ...], known: tuple[str, ...]) -> None:
    unknown = [m for m in value if m not in known]
    if unknown:
        raise ValueError(f"{name}: unknown method {unknown[0]!r} (known: {', '.join(known)})")


@dataclass(frozen=True)
class ImagePart:
    """The image comparison: an image set, and the results folder whose folds and programs are compared."""

    path: str = ""
    """The image set (images/ and masks/); relative to the config file, '{shared}' as in experiment configs."""
    results: str = ""
    """An evolution's results folder: its folds.csv is the split, its per-fold best runs the evolved row."""
    resolution: tuple[int, int] = (160, 120)
    """Evaluation resolution (width, height) of every method (the evolution's)."""
    methods: tuple[str, ...] = IMAGE_METHODS

    def __post_init__(self):
        _resolution("images.resolution", self.resolution)
        _methods("images.methods", self.methods, IMAGE_METHODS)


@dataclass(frozen=True)
class TrackerPart:
    """The tracker comparison: sequences, teaching frames, and the evolved program run open loop."""

    videos: str = ""
    """A folder of sequences (DAVIS-style folders)."""
    sequences: tuple[str, ...] = ()
    """Sequence folder names; empty: every folder of ``videos`` whose name starts with 'davis2016-'."""
    quick_sequences: int = 3
    """With ``--quick``: only the first this many sequences."""
    teaching_frames: str = "0-9"
    """Frames whose annotation the taught methods are given (scored from the frame after the last)."""
    budget_seconds: float = 10.0
    """Seconds of evolution of the taught model per sequence."""
    jobs: int = 1
    """Worker processes of the taught model's evolution."""
    program: str = ""
    """The evolved program run open loop ('evolved'): a program or committee file or a run folder (relative to the
    config); a committee is described in the row's 'given' (its rule and members)."""
    resolution: tuple[int, int] = (214, 120)
    """Tracking resolution of Itti-Koch and the top-down variants (the teaching resolution)."""
    methods: tuple[str, ...] = TRACKER_METHODS

    def __post_init__(self):
        _resolution("trackers.resolution", self.resolution)
        _methods("trackers.methods", self.methods, TRACKER_METHODS)
        if not (math.isfinite(self.budget_seconds) and self.budget_seconds > 0):
            raise ValueError(f"trackers.budget_seconds must be > 0, got {self.budget_seconds}")
        if not 1 <= self.quick_sequences <= 1000:
            raise ValueError(f"trackers.quick_sequences must lie in [1, 1000], got {self.quick_sequences}")
        if not 1 <= self.jobs <= 256:
            raise ValueError(f"trackers.jobs must lie in [1, 256], got {self.jobs}")
        from brainprog.protocol.teaching import parse_frames

        parse_frames(self.teaching_frames)


@dataclass(frozen=True)
class CompareConfig:
    """A comparison: its name (the results folder ``results/<name>``), seed and two parts."""

    name: str = "compare"
    seed: int = 0
    """Seed of the pixel classifier, the context networks and the taught models."""
    images: ImagePart = field(default_factory=ImagePart)
    trackers: TrackerPart = field(default_factory=TrackerPart)

    def __post_init__(self):
        check_name(self.name)
        if not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed must lie in [0, 2**63 - 1], got {self.seed}")


def _absolute(value: str, folder: Path) -> str:
    if not value or SHARED in value or Path(value).is_absolute():
        return value
    return str((folder / value).resolve())


REQUIRED = {"images": ("images.results", "images.path"), "trackers": ("trackers.videos",)}
"""The keys a comparison config must set for each part it runs."""


def load_compare_config(path: Path, parts=tuple(REQUIRED)) -> CompareConfig:
    """Read a comparison config (TOML or YAML); relative paths resolve against its folder.

    Every key of :data:`REQUIRED` for ``parts`` must be set; a ConfigError naming the file otherwise.
    """
    path = Path(path)
    data = read_config_data(path)
    try:
        config = build_strict(CompareConfig, data, "")
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    for key in (key for part in parts for key in REQUIRED[part]):
        section, name = key.split(".")
        if not getattr(getattr(config, section), name):
            raise ConfigError(f"{path}: {key} is not set")
    images = {k: _absolute(getattr(config.images, k), path.parent) for k in ("path", "results")}
    trackers = {k: _absolute(getattr(config.trackers, k), path.parent) for k in ("videos", "program")}
    return CompareConfig(
        config.name,
        config.seed,
        ImagePart(**(asdict(config.images) | images)),
        TrackerPart(**(asdict(config.trackers) | trackers)),
    )


def _required(value: str, key: str) -> Path:
    if not value:
        raise ConfigError(f"{key} is not set")
    return expand_shared(value)


# ---- images ---------------------------------------------------------------------------------------------

ADS_METHODS = ("evolved", "itti", "itti-topdown", "itti-topdown-context")
"""Image methods that are a saliency map with a proto-object (scored through the one scorer, with a peak)."""


def _peak_inside(detector, images, truths) -> float:
    """The share of images whose |SM| peak lies inside the object (what papers/003's e_ROI aims at)."""
    return float(
        np.mean(
            [truth[peak[1], peak[0]] for truth, peak in ((t, detector.detect(i).peak) for i, t in zip(images, truths))]
        )
    )


def compare_images(part: ImagePart, *, seed: int, log=print) -> list[dict]:
    """One row per (fold, method): ``fold``, ``method``, ``n``, ``mean_f`` (and what the method needed)."""
    from brainprog.ads.topdown import fit_images, fit_topdown
    from brainprog.datasets.folds import read_folds_csv, train_test
    from brainprog.datasets.images import ImageSet
    from brainprog.evolution.stacks import ImageStack
    from brainprog.metrics import f_measure
    from brainprog.protocol.baselines import central_ellipse
    from brainprog.protocol.pixel_classifier import pixel_classifier_masks, train_pixel_classifier
    from brainprog.protocol.results import ResultsFolder
    from brainprog.protocol.scoring import score_image_set
    from brainprog.tracking.detectors import ADSDetector, resolve_detector

    results = ResultsFolder(_required(part.results, "images.results"))
    mapping, _ = read_folds_csv(results.folds_csv)
    image_set = ImageSet.open(_required(part.path, "images.path"))
    stems = [s for s in image_set.stems if s in mapping]
    missing = sorted(set(mapping) - set(stems))
    if missing:
        raise ConfigError(f"{results.folds_csv}: item {missing[0]!r} is not in the image set {image_set.root}")
    resolution = tuple(part.resolution)
    loaded = dict(zip(stems, zip(*image_set.subset(stems).load_all(resolution=resolution))))
    fits = {}
    if {"itti-topdown", "itti-topdown-context"} & set(part.methods):
        began = time.perf_counter()
        fits = dict(zip(stems, fit_images([loaded[s][0] for s in stems], [loaded[s][1] for s in stems])))
        log(f"  top-down weights fitted on each of {len(stems)} images in {time.perf_counter() - began:.1f} s")
    best = results.best_per_fold() if "evolved" in part.methods else {}
    rows = []
    for fold in sorted(set(mapping.values())):
        train, test = train_test(mapping, fold)
        test_set = image_set.subset(test)
        truths = [loaded[s][1] for s in test]
        for method in part.methods:
            began = time.perf_counter()
            extra = {}
            if method == "evolved":
                if fold not in best:
                    raise ConfigError(f"{results.root}: no finished run of fold {fold}")
                record = best[fold]
                detector = resolve_detector(str(record.program), resolution=resolution)
                extra = {"run": record.run, "recorded_test_f": record.summary.get("test_f")}
            elif method == "itti":
                detector = resolve_detector("itti", resolution=resolution)
            elif method in ("itti-topdown", "itti-topdown-context"):
                weights = fit_topdown([fits[s] for s in train], method=method, seed=seed, resolution=resolution)
                detector = ADSDetector(method, params=weights.params, resolution=resolution, topdown=weights)
                extra = {
                    "train_e_roi_bottom_up": weights.fit["mean_e_roi_bottom_up"],
                    "train_e_roi_fitted": weights.fit["mean_e_roi_fitted"],
                }
                extra |= {"weights": weights.weights} if weights.weights is not None else {}
            elif method == "pixel-classifier":
                with tempfile.TemporaryDirectory(prefix="brainprog-compare-") as folder:
                    train_stack = ImageStack.write(
                        Path(folder), "train", [loaded[s][0] for s in train], [loaded[s][1] for s in train]
                    )
                    test_stack = ImageStack.write(Path(folder), "test", [loaded[s][0] for s in test], truths)
                    forest = train_pixel_classifier(train_stack, seed=seed)
                    masks, ms = pixel_classifier_masks(forest, test_stack)
                mean_f = float(np.mean([f_measure(m, t)[0] for m, t in zip(masks, truths)]))
                extra = {"ms_per_image": ms}
            else:
                mean_f = float(np.mean([f_measure(central_ellipse(t.shape), t)[0] for t in truths]))
            if method in ADS_METHODS:
                mean_f = score_image_set(detector, test_set)["mean_f"]
                extra["peak_inside"] = _peak_inside(detector, [loaded[s][0] for s in test], truths)
            seconds = time.perf_counter() - began
            rows.append(
                {"fold": fold, "method": method, "n_train": len(train), "n": len(test), "mean_f": mean_f}
                | {"seconds": round(seconds, 2)}
                | extra
            )
            log(f"  fold {fold} {method:22s} test F {mean_f:.3f} ({seconds:.1f} s)")
    return rows


# ---- trackers -------------------------------------------------------------------------------------------


def tracker_sequences(part: TrackerPart, *, quick: bool) -> list[Path]:
    """The sequence folders compared (the first ``quick_sequences`` with ``quick``)."""
    videos = _required(part.videos, "trackers.videos")
    if not videos.is_dir():
        raise ConfigError(f"{videos}: trackers.videos is not a folder")
    if part.sequences:
        paths = [videos / name for name in part.sequences]
        absent = [p for p in paths if not p.is_dir()]
        if absent:
            raise ConfigError(f"{absent[0]}: no such sequence (trackers.sequences)")
    else:
        paths = sorted(p for p in videos.iterdir() if p.is_dir() and p.name.startswith("davis2016-"))
        if not paths:
            raise ConfigError(f"{videos}: no davis2016-* sequence")
    return paths[: part.quick_sequences] if quick else paths


def _trackers(part: TrackerPart, source, frames, *, seed: int, log) -> list[tuple[str, object, dict]]:
    """(method, tracker, what its fit recorded) of every method for one sequence, fitted or taught on ``frames``."""
    from brainprog.ads.topdown import fit_images, fit_topdown
    from brainprog.protocol.teaching import teach
    from brainprog.tracking.attention import Attention
    from brainprog.tracking.detectors import ADSDetector, load_detectors
    from brainprog.tracking.references import reference_trackers
    from brainprog.tracking.trackers import make_tracker, tracker_for

    trackers = []
    fits = None
    references = dict(reference_trackers(source, frames.indices[-1] + 1, box=frames.boxes[-1], opencv=()))
    for method in part.methods:
        if method == "taught":
            began = time.perf_counter()
            model = teach(
                frames, budget_seconds=part.budget_seconds, seed=seed, jobs=part.jobs, resolution=tuple(part.resolution)
            )
            log(f"    taught in {time.perf_counter() - began:.1f} s")
            trackers.append((method, make_tracker("open", attention=Attention(model)), {}))
        elif method == "evolved":
            if not part.program:
                raise ConfigError("trackers.program is not set (the evolved program the 'evolved' row runs)")
            detectors = load_detectors(part.program)
            committee = detectors[0].committee
            given = {} if committee is None else {"committee": _committee_given(committee)}
            trackers.append((method, tracker_for("open", detectors, source.size), given))
        elif method == "itti":
            detector = ADSDetector("itti", resolution=tuple(part.resolution))
            trackers.append((method, make_tracker("open", detector), {}))
        elif method in ("itti-topdown", "itti-topdown-context"):
            fits = fits or fit_images(frames.images, frames.masks)
            weights = fit_topdown(fits, method=method, seed=seed, resolution=tuple(part.resolution))
            detector = ADSDetector(method, params=weights.params, resolution=weights.resolution, topdown=weights)
            fitted = {"teach_e_roi_bottom_up": weights.fit["mean_e_roi_bottom_up"]}
            fitted["teach_e_roi_fitted"] = weights.fit["mean_e_roi_fitted"]
            trackers.append((method, make_tracker("open", detector), fitted))
        elif method in ("csrt", "kcf", "mil"):
            trackers.append((method, make_tracker(method), {}))
        else:
            trackers.append((method, references[REFERENCE_LABELS[method]], {}))
    return trackers


def _committee_given(committee) -> str:
    """What the 'evolved' row says of a committee it runs: the rule, the weights and every member."""
    return f"{committee.summary()}: {'; '.join(committee.member_labels())}"


def compare_trackers(part: TrackerPart, *, seed: int, quick: bool, log=print) -> list[dict]:
    """One row per (sequence, method) with :data:`TRACKER_KEYS`, scored from the frame after teaching."""
    from brainprog.datasets.videos import open_video
    from brainprog.protocol.teaching import parse_frames, read_teaching_frames
    from brainprog.tracking.scoring import evaluate
    from brainprog.tracking.tables import reference_line

    indices = parse_frames(part.teaching_frames)
    start = indices[-1] + 1
    rows = []
    for path in tracker_sequences(part, quick=quick):
        source = open_video(path)
        log(f"  {source.name} ({len(source)} frames, scored from {start})")
        frames = read_teaching_frames(source, indices, resolution=tuple(part.resolution))
        offset = frames.gaze_offset
        for method, tracker, fitted in _trackers(part, source, frames, seed=seed, log=log):
            _, summary = evaluate(tracker, source, start_frame=start, gaze_offset=offset)
            rows.append({"sequence": source.name, "method": method} | {k: summary[k] for k in TRACKER_KEYS} | fitted)
            log(reference_line(method, summary, width=22))
    return rows


# ---- the table ------------------------------------------------------------------------------------------


def _fmt(value, digits: int = 3) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _mean(values) -> float | None:
    kept = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(kept)) if kept else None


def summary_rows(image_rows: list[dict], tracker_rows: list[dict]) -> list[dict]:
    """The table's rows (:data:`ROWS` that were run): per-fold F mean and σ, tracker means over sequences."""
    out = []
    for label, image_method, tracker_method in ROWS:
        folds = [r["mean_f"] for r in image_rows if r["method"] == image_method]
        runs = [r for r in tracker_rows if r["method"] == tracker_method]
        if not folds and not runs:
            continue
        row = {"label": label, "image_method": image_method if folds else None}
        row["tracker_method"] = tracker_method if runs else None
        row["image_given"] = GIVEN[("images", image_method)] if folds else None
        row["test_f"] = float(np.mean(folds)) if folds else None
        row["test_f_sd"] = float(np.std(folds, ddof=1)) if len(folds) > 1 else None
        row["peak_inside"] = _mean([r.get("peak_inside") for r in image_rows if r["method"] == image_method])
        row["folds"] = len(folds)
        committee = next((r["committee"] for r in runs if r.get("committee")), None)
        row["tracker_given"] = (
            GIVEN[("trackers", tracker_method)] + ("" if committee is None else f"; {committee}") if runs else None
        )
        row["sequences"] = len(runs)
        row |= {key: _mean([r[key] for r in runs]) for key in TRACKER_KEYS}
        out.append(row)
    return out


def markdown_table(rows: list[dict]) -> str:
    """The comparison as one Markdown table."""
    lines = [
        "| method | given (images) | test F, mean ± σ over folds | peak inside | given (tracking) "
        "| OTB precision@20px | OTB success AUC | DAVIS J | DAVIS F | gaze inside | gaze centroid precision@20px "
        "| fps |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        f = (
            "–"
            if row["test_f"] is None
            else _fmt(row["test_f"]) + ("" if row["test_f_sd"] is None else f" ± {_fmt(row['test_f_sd'])}")
        )
        lines.append(
            f"| {row['label']} | {row['image_given'] or '–'} | {f} | {_fmt(row['peak_inside'])} | "
            f"{row['tracker_given'] or '–'} | "
            f"{_fmt(row['otb_precision_20px'])} | {_fmt(row['otb_success_auc'])} | {_fmt(row['davis_j'])} | "
            f"{_fmt(row['davis_f'])} | {_fmt(row['inside_rate'])} | {_fmt(row['centroid_precision_20px'])} | "
            f"{'–' if row['tracker_method'] in FIXED_POINTS else _fmt(row['fps'], 0)} |"
        )
    return "\n".join(lines) + "\n"


def write_csv(path: Path, rows: list[dict]) -> Path:
    """``rows`` as CSV, columns in first-seen order (nested values as their text)."""
    columns = list(dict.fromkeys(key for row in rows for key in row))
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=columns)
    writer.writeheader()
    writer.writerows(rows)
    return write_atomic(path, text.getvalue())


def compare_to_folder(
    config: CompareConfig, out: Path, *, config_file: Path, parts: tuple[str, ...], quick: bool = False, log=print
) -> dict:
    """Run the comparison ``config`` (read from ``config_file``) into ``out``: its ``parts``, ``images``
    and/or ``trackers``.

    Writes ``images.csv`` and ``trackers.csv`` (the parts run), ``compare.md`` (one row per method)
    and ``compare.json`` (the config, what ran, the rows, timings, versions); returns that record.
    ``log`` is given each line of progress.
    """
    began = time.perf_counter()
    timings, image_rows, tracker_rows = {}, [], []
    if "images" in parts:
        log(f"images: {config.images.path}, on the folds of {config.images.results}")
        started = time.perf_counter()
        image_rows = compare_images(config.images, seed=config.seed, log=log)
        timings["images_seconds"] = round(time.perf_counter() - started, 1)
        write_csv(out / "images.csv", image_rows)
    if "trackers" in parts:
        log(f"trackers: {config.trackers.videos}, teaching frames {config.trackers.teaching_frames}")
        started = time.perf_counter()
        tracker_rows = compare_trackers(config.trackers, seed=config.seed, quick=quick, log=log)
        timings["trackers_seconds"] = round(time.perf_counter() - started, 1)
        write_csv(out / "trackers.csv", tracker_rows)
    timings["seconds"] = round(time.perf_counter() - began, 1)
    rows = summary_rows(image_rows, tracker_rows)
    write_atomic(out / "compare.md", markdown_table(rows))
    record = {
        "config_file": str(config_file),
        "config": read_config_data(config_file),
        "ran": {
            "parts": list(parts),
            "quick": quick,
            "sequences": sorted({r["sequence"] for r in tracker_rows}),
            "folds": sorted({r["fold"] for r in image_rows}),
        },
        "rows": rows,
        "timings": timings,
        "versions": versions(),
        "source_commit": source_commit(),
    }
    write_json(out / "compare.json", record)
    return record
