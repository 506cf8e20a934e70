"""The Python API: what a notebook needs, one call each (``import brainprog``).

``load_program``, ``detector``, ``detect``, ``score``, ``evolve``, ``export``, ``teach`` and
``track``; what the command line does, with the same defaults.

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
    model: str | Path | None = None,
    tracker: str | None = None,
    start_frame: int = 0,
    box: tuple[float, float, float, float] | None = None,
    out: str | Path | None = None,
    kgain: float = 0.5,
    reacquire: bool = False,
    resolution: tuple[int, int] | None = None,
) -> dict:
    """Track the object of a video (DAVIS or OTB folder, or a video file with a sidecar) and score it.

    ``program`` drives a BP tracker (``tracker`` ``open``, ``closed`` — the default — or
    ``kalman``) at ``resolution`` (default: the one the program was evolved at); ``model`` (a
    ``teach`` folder or its ``model.json``) runs a taught model instead (``tracker`` default
    ``open``); an OpenCV ``tracker`` (``csrt``, ``kcf``, ...) needs neither. Tracking and scoring
    start at ``start_frame``; trackers that take a start box get ``box`` (drawn on frame
    ``start_frame`` − 1), else that frame's truth box.

    Returns the summary, scored in the field's conventions (``otb_precision_20px``,
    ``otb_success_auc``, ``davis_j``, ``davis_f``, ``inside_rate``, ``centroid_precision_20px``,
    ``fps``, ...; see :mod:`brainprog.tracking.scoring`); with ``out``, also writes the files
    ``brainprog track`` writes there.
    """
    from brainprog.datasets.videos import box_in_frame, drawn_box, open_video
    from brainprog.errors import ConfigError
    from brainprog.tracking.attention import Attention, load_model
    from brainprog.tracking.detectors import load_detectors
    from brainprog.tracking.registry import BP_TRACKERS, TRACKERS
    from brainprog.tracking.runner import check_start_frame, track_to_folder
    from brainprog.tracking.scoring import evaluate
    from brainprog.tracking.trackers import make_tracker, tracker_for

    tracker = tracker or ("open" if model is not None else "closed")
    if tracker not in TRACKERS:
        raise ConfigError(f"unknown tracker {tracker!r}; choose one of {', '.join(TRACKERS)}")
    if model is not None and tracker not in BP_TRACKERS:
        raise ConfigError(f"a taught model drives the BP trackers ({', '.join(BP_TRACKERS)}), not {tracker!r}")
    if isinstance(start_frame, bool) or not isinstance(start_frame, int) or start_frame < 0:
        raise ConfigError(f"start_frame must be an integer >= 0, got {start_frame!r}")
    source = open_video(video)
    check_start_frame(source, start_frame)
    if box is not None:
        box = box_in_frame(drawn_box(box, where="box"), source.size, where="box")
    bp = tracker in BP_TRACKERS
    if model is not None:
        chosen = make_tracker(tracker, kgain=kgain, attention=Attention(load_model(model)))
    else:
        detectors = load_detectors(str(program), resolution) if bp else None
        chosen = tracker_for(tracker, detectors, source.size, kgain=kgain, reacquire=reacquire)
    if out is None:
        return evaluate(chosen, source, start_frame=start_frame, start_box=box)[1]
    settings = {"tracker": tracker, "program": str(program) if bp and model is None else None}
    settings["model"] = None if model is None else str(model)
    return track_to_folder(chosen, source, out, settings=settings, start_frame=start_frame, start_box=box)[1]


def teach(
    video: str | Path,
    *,
    out: str | Path,
    frames: str | tuple[int, ...] | None = None,
    box: tuple[float, float, float, float] | None = None,
    frame: int = 0,
    boxes: str | Path | None = None,
    mask_from: str = "grabcut",
    budget_seconds: float = 10.0,
    seed: int | None = None,
    jobs: int = 2,
    references: bool = True,
    quiet: bool = True,
) -> dict:
    """Teach a tracker on a few frames of ``video``, then track and score the rest (``brainprog teach``).

    Teach from one drawn ``box`` ``(x, y, w, h)`` on ``frame`` (the way a tracker user starts),
    from ``boxes`` (an OTB ``groundtruth_rect.txt`` or a ``frame,x,y,w,h`` CSV) on ``frames``,
    or from the video's own masks on ``frames`` (``"0-9"`` or a tuple); a box's mask is estimated
    by ``mask_from`` (``grabcut``, ``ellipse`` or ``box``). Writes the model, its programs and the
    tracking into ``out`` (the folder ``brainprog track --model`` reads).

    Returns the taught tracker's summary (see :func:`track`) with ``references``: the OpenCV
    trackers started from the same box, the floors and the oracles, scored on the same frames.
    With ``quiet`` False the readable report goes to standard output.
    """
    import io
    import sys

    from brainprog.datasets.videos import drawn_box, open_video, read_box_file
    from brainprog.errors import ConfigError
    from brainprog.protocol.teach_video import TeachConfig, teach_video
    from brainprog.protocol.teaching import parse_frames
    from brainprog.tracking.box_masks import MASK_METHODS

    if mask_from not in MASK_METHODS:
        raise ConfigError(f"mask_from must be one of {', '.join(MASK_METHODS)}, got {mask_from!r}")
    if box is not None and (frames is not None or boxes is not None):
        raise ConfigError("box is one box on one frame; give boxes with frames for several")
    if box is not None:
        indices, drawn = (frame,), {frame: drawn_box(box, where="box")}
    elif frames is None:
        raise ConfigError("give the teaching frames (with the video's masks or boxes), or one box")
    else:
        try:
            indices = parse_frames(frames) if isinstance(frames, str) else tuple(sorted({int(i) for i in frames}))
        except ValueError as exc:
            raise ConfigError(f"frames: {exc}") from None
        drawn = None
        if boxes is not None:
            found = read_box_file(Path(boxes))
            missing = [i for i in indices if found.get(i) is None]
            if missing:
                raise ConfigError(f"{boxes}: no box for teaching frame {missing[0]}")
            drawn = {i: found[i] for i in indices}
    config = TeachConfig(
        frames=indices,
        boxes=drawn,
        mask_method=mask_from,
        budget_seconds=float(budget_seconds),
        seed=seed,
        jobs=jobs,
        references=references,
    )
    return teach_video(open_video(video), config, out=Path(out), report=io.StringIO() if quiet else sys.stdout)


def export(program: str | Path, path: str | Path, *, fmt: str | None = None, simplify: bool | None = None) -> Path:
    """Write ``program`` (a name, file or run folder) as text, a standalone Python module or JSON.

    ``fmt`` is ``"text"``, ``"python"`` or ``"json"`` (default: from the suffix of ``path``).
    """
    from brainprog.programs.export import export_program, output_format

    loaded = load_program(program)
    path = Path(path)
    return export_program(loaded.program, loaded.params, output_format(fmt, path), path, loaded.meta, simplify=simplify)
