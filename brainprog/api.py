"""The Python API: what a notebook needs, one call each (``import brainprog``).

Every function takes keyword-only options and raises a
:class:`~brainprog.errors.BrainprogError` with a one-line message on bad input.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from brainprog.ads.saliency import Detection
from brainprog.programs.json_form import LoadedProgram
from brainprog.protocol.results import ResultsFolder
from brainprog.tracking.detectors import PROGRAM_RESOLUTION, ADSDetector

Resolution = tuple[int, int] | None | str


def load_program(source: str | Path) -> LoadedProgram:
    """A program by built-in name (``"table7"``), file (.json, or .txt text form) or run folder.

    Returns the program with the stream parameters and metadata it was saved with.
    """
    from brainprog.tracking.detectors import load_program_source

    return load_program_source(source)


def detector(program: str | Path = "itti", *, resolution: Resolution = PROGRAM_RESOLUTION) -> ADSDetector:
    """A detector for ``program`` (``"itti"``, a built-in name, a file or a run folder).

    ``resolution`` is (width, height), None for each image's own size, or ``"program"``: the
    resolution the program was evolved at (the default, as ``brainprog detect`` runs it).
    """
    from brainprog.tracking.detectors import resolve_detector

    return resolve_detector(str(program), resolution=resolution)


def detect(
    image: str | Path | np.ndarray, *, program: str | Path = "itti", resolution: Resolution = PROGRAM_RESOLUTION
) -> Detection:
    """Saliency map, conspicuity maps and proto-object of one image (a file, or an H x W x 3 uint8 RGB array)."""
    from brainprog.datasets.readers import read_rgb

    rgb = image if isinstance(image, np.ndarray) else read_rgb(image)
    return detector(program, resolution=resolution).detect(rgb)


def score(
    images: str | Path,
    *,
    program: str | Path = "itti",
    resolution: Resolution = PROGRAM_RESOLUTION,
    skip_bad: bool = False,
) -> dict:
    """F, precision and recall of ``program`` on an image set (a folder with images/ and masks/).

    Scored as the protocol scores a test fold (see :mod:`brainprog.protocol.scoring`).
    """
    from brainprog.datasets.images import ImageSet
    from brainprog.protocol.scoring import score_image_set

    image_set = ImageSet.open(images, on_error="skip" if skip_bad else "raise")
    if skip_bad:
        image_set.validate()
    return score_image_set(detector(program, resolution=resolution), image_set)


def evolve(
    config: str | Path | dict,
    *,
    out: str | Path,
    seed: int | None = None,
    jobs: int = 1,
    resume: bool = False,
    quiet: bool = True,
) -> ResultsFolder:
    """Run an experiment (a config file, or a dict with the file's keys) into the folder ``out``.

    Returns the results folder; ``folder.handed_on().program`` is the program to deploy.
    """
    import dataclasses

    from brainprog.protocol.config import config_from_dict, load_config
    from brainprog.protocol.experiment import Experiment

    run_config = config_from_dict(config) if isinstance(config, dict) else load_config(Path(config))
    if seed is not None:
        run_config = dataclasses.replace(run_config, seed=seed)
    experiment = Experiment(run_config, Path(out), jobs=jobs, quiet=quiet)
    experiment.run(resume=resume)
    return experiment.folder


def track(
    video: str | Path,
    *,
    program: str | Path = "itti",
    tracker: str = "closed",
    out: str | Path | None = None,
    kgain: float = 0.5,
    reacquire: bool = False,
    resolution: tuple[int, int] | None = None,
) -> dict:
    """Track the object of a video (DAVIS or OTB folder, or a video file with a sidecar) and score it.

    The detector runs at ``resolution`` (width, height), by default the one the program was evolved at.

    Returns the summary (``precision_20px``, ``inside_rate``, ``success_rate``, ``fps``, ...);
    with ``out``, also writes the files ``brainprog track`` writes there.
    """
    from brainprog.datasets.videos import open_video
    from brainprog.tracking.detectors import load_detectors
    from brainprog.tracking.registry import BP_TRACKERS
    from brainprog.tracking.runner import track_to_folder
    from brainprog.tracking.scoring import evaluate
    from brainprog.tracking.trackers import tracker_for

    source = open_video(video)
    bp = tracker in BP_TRACKERS
    detectors = load_detectors(str(program), resolution) if bp else None
    chosen = tracker_for(tracker, detectors, source.size, kgain=kgain, reacquire=reacquire)
    if out is None:
        return evaluate(chosen, source)[1]
    settings = {"tracker": tracker, "program": str(program) if bp else None}
    return track_to_folder(chosen, source, out, settings=settings)[1]


def export(program: str | Path, path: str | Path, *, fmt: str | None = None, simplify: bool | None = None) -> Path:
    """Write ``program`` (a name, file or run folder) as text, a standalone Python module or JSON.

    ``fmt`` is ``"text"``, ``"python"`` or ``"json"`` (default: from the suffix of ``path``).
    """
    from brainprog.programs.export import export_program, output_format

    loaded = load_program(program)
    path = Path(path)
    return export_program(loaded.program, loaded.params, output_format(fmt, path), path, loaded.meta, simplify=simplify)
