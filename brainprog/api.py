"""The Python API: what a notebook needs, one call each (``import brainprog``).

Functions
---------
load_program
    A program by name, file or run folder.
detector
    A reusable detector for a program at a resolution.
detect
    Saliency, conspicuity maps and proto-object of one image.
score
    F, precision and recall of a program on an image set.
evolve
    Run an experiment (the k-fold protocol) into a results folder.
export
    Write a program as text, a standalone NumPy/OpenCV module or JSON.
teach
    Teach a tracker on a video from its masks or from one drawn box, then track and score the rest.
track
    Track a video with a program, a taught model or an OpenCV tracker, and score it.
stream
    Follow the object on a live source (camera, stream URL, video file in real time), frame by frame.

What the command line does, with the same defaults. Every function takes keyword-only options
and raises a :class:`~brainprog.errors.BrainprogError` with a one-line message on bad input.
Images are ``uint8`` RGB arrays (H x W x 3) or files; a grey, float or other array is refused
rather than guessed at (convert it with ``cv2.cvtColor`` / ``(x * 255).astype(np.uint8)``).
The examples below run as the suite's doctests, on the sample installed with the package.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from brainprog.ads.saliency import Detection
from brainprog.programs.committee import Committee
from brainprog.programs.json_form import LoadedProgram
from brainprog.protocol.results import ResultsFolder
from brainprog.safety import STALL_SECONDS
from brainprog.tracking.detectors import PROGRAM_RESOLUTION, ADSDetector
from brainprog.tracking.live import LiveTracking

__all__ = ["Resolution", "load_program", "detector", "detect", "score", "evolve", "track", "teach", "export", "stream"]

Resolution = tuple[int, int] | None | str


def load_program(source: str | Path) -> LoadedProgram | Committee:
    """A program (or committee of programs) by built-in name, file or run folder.

    Parameters
    ----------
    source : str or Path
        ``"table7"`` (papers/001 Table 7), a program or committee file (``.json``, or the ``.txt``
        text form) or a run folder (its ``best.json``). Program files are parsed, never executed.

    Returns
    -------
    LoadedProgram or Committee
        The program with the stream parameters and metadata it was saved with, or the committee
        (its ``members``, each such a program, ``rule``, ``weights`` and ``proto_threshold``).

    Raises
    ------
    ProgramError
        The name is unknown or the file is missing or malformed.

    Examples
    --------
    >>> loaded = brainprog.load_program("table7")
    >>> len(loaded.program.trees), loaded.program.used_kinds()
    (4, ['EVO_C'])
    """
    from brainprog.tracking.detectors import load_program_source

    return load_program_source(source)


def detector(program: str | Path = "itti", *, resolution: Resolution = PROGRAM_RESOLUTION) -> ADSDetector:
    """A reusable detector: ``program`` run in the dorsal stream at ``resolution``.

    Parameters
    ----------
    program : str or Path
        ``"itti"`` (the hand-designed stream), a built-in name, a program file or a run folder.
    resolution : (int, int), None or "program"
        (width, height) to run at, None for each image's own size, or ``"program"`` (the default):
        the resolution the program was evolved at, as ``brainprog detect`` runs it.

    Returns
    -------
    ADSDetector
        Call ``.detect(rgb)`` on ``uint8`` RGB frames.

    Raises
    ------
    ProgramError
        ``program`` cannot be loaded.

    Examples
    --------
    >>> found = brainprog.detector("itti", resolution=(160, 120)).detect(np.zeros((120, 160, 3), np.uint8))
    >>> found.proto_object.shape
    (120, 160)
    """
    from brainprog.tracking.detectors import resolve_detector

    return resolve_detector(str(program), resolution=resolution)


def _rgb(image) -> np.ndarray:
    """``image`` as a ``uint8`` H x W x 3 array (a file is read); DataError naming what is wrong."""
    from brainprog.datasets.readers import read_rgb
    from brainprog.errors import DataError

    if not isinstance(image, np.ndarray):
        return read_rgb(image)
    if image.ndim != 3 or image.shape[2] != 3:
        raise DataError(f"image: expected an H x W x 3 RGB array, got shape {image.shape}")
    if image.dtype != np.uint8:
        raise DataError(f"image: expected uint8 pixels (0-255), got {image.dtype}; convert it first")
    if min(image.shape[:2]) < 8:
        raise DataError(f"image: {image.shape[1]}x{image.shape[0]} is smaller than 8 pixels a side")
    return image


def detect(
    image: str | Path | np.ndarray, *, program: str | Path = "itti", resolution: Resolution = PROGRAM_RESOLUTION
) -> Detection:
    """Saliency map, conspicuity maps and proto-object of one image.

    Parameters
    ----------
    image : str, Path or numpy.ndarray
        An image file, or an H x W x 3 ``uint8`` RGB array.
    program, resolution
        As :func:`detector` takes them.

    Returns
    -------
    Detection
        ``saliency`` (the map), ``conspicuity`` (by kind), ``proto_object`` (bool mask at the
        image's size) and ``peak`` ((x, y) of the |SM| maximum).

    Raises
    ------
    DataError
        The file cannot be read, or the array is not ``uint8`` RGB.

    Examples
    --------
    >>> horse = brainprog.paths.sample_dir() / "weizmann_horse" / "images" / "horse001.jpg"
    >>> found = brainprog.detect(horse, program="table7")
    >>> found.proto_object.dtype, len(found.peak)
    (dtype('bool'), 2)
    """
    return detector(program, resolution=resolution).detect(_rgb(image))


def score(
    images: str | Path,
    *,
    program: str | Path = "itti",
    resolution: Resolution = PROGRAM_RESOLUTION,
    skip_bad: bool = False,
) -> dict:
    """F, precision and recall of ``program`` on an image set, as the protocol scores a test fold.

    Parameters
    ----------
    images : str or Path
        A folder with ``images/`` and ``masks/`` (same stems).
    program, resolution
        As :func:`detector` takes them.
    skip_bad : bool
        Skip unreadable or mismatched items (counted) instead of raising.

    Returns
    -------
    dict
        ``mean_f``, ``mean_precision``, ``mean_recall``, ``n`` and per-image rows.

    Raises
    ------
    DataError
        An image or mask is missing, corrupt or of the wrong size (unless ``skip_bad``).

    Examples
    --------
    >>> scores = brainprog.score(brainprog.paths.sample_dir() / "weizmann_horse", program="itti")
    >>> scores["n"], 0.0 < scores["mean_f"] < 1.0
    (30, True)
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
    """Run an experiment — k folds × runs of brain programming — into the folder ``out``.

    Parameters
    ----------
    config : str, Path or dict
        A config file (TOML or YAML, as in ``experiments/``) or a dict with the file's keys.
    out : str or Path
        The results folder (created; a finished or started experiment there needs ``resume``).
    seed : int, optional
        Overrides the config's seed.
    jobs : int
        Worker processes.
    resume : bool
        Continue an interrupted experiment from its last checkpoints.
    quiet : bool
        No progress output.

    Returns
    -------
    ResultsFolder
        ``folder.best_run()``, ``folder.handed_on().program`` (the program to deploy), ...

    Raises
    ------
    ConfigError
        The config is malformed; RunDirError when ``out`` holds another experiment.

    Examples
    --------
    >>> folder = brainprog.evolve(
    ...     {"name": "doc", "seed": 1, "data": {"path": str(brainprog.paths.sample_dir() / "weizmann_horse"),
    ...      "resolution": [32, 24], "folds": 2}, "protocol": {"runs_per_fold": 1},
    ...      "gp": {"population": 4, "generations": 1}},
    ...     out=tmp / "doc")
    >>> 0.0 <= folder.best_run().train_f <= 1.0
    True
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

    Parameters
    ----------
    video : str or Path
        The video and its ground truth.
    program : str or Path
        Drives a BP tracker (``tracker`` ``open``, ``closed`` — the default — or ``kalman``), as
        :func:`detector` takes it.
    model : str or Path, optional
        A taught model (a ``teach`` folder or its ``model.json``) instead of ``program``
        (``tracker`` default ``open``).
    tracker : str, optional
        A BP tracker, or an OpenCV one (``csrt``, ``kcf``, ``mil``, ...), which needs neither.
    start_frame : int
        Track and score from this frame on.
    box : (x, y, w, h), optional
        A start box drawn on frame ``start_frame`` − 1 (or 0) for the trackers that take one;
        default: that frame's truth box.
    out : str or Path, optional
        Also write what ``brainprog track`` writes there.
    kgain, reacquire, resolution
        The closed loop's kGain, re-acquisition by saccades, the detector's resolution.

    Returns
    -------
    dict
        The summary, scored in the field's conventions (``otb_precision_20px``,
        ``otb_success_auc``, ``davis_j``, ``davis_f``, ``inside_rate``,
        ``centroid_precision_20px``, ``fps``, ...; see :mod:`brainprog.tracking.scoring`); with
        ``out``, the files ``brainprog track`` writes are written there too.

    Raises
    ------
    ConfigError
        An unknown tracker, a model with an OpenCV tracker, or a start frame beyond the video;
        DataError for an unreadable video or a box outside the frame.

    Examples
    --------
    >>> swan = brainprog.paths.sample_dir() / "davis2016-blackswan"
    >>> summary = brainprog.track(swan, tracker="csrt", start_frame=10)
    >>> summary["scored_frames"], summary["otb_precision_20px"] > 0.5
    (15, True)
    """
    from brainprog.datasets.videos import box_in_frame, drawn_box, open_video
    from brainprog.errors import ConfigError
    from brainprog.tracking.runner import check_start_frame, track_to_folder
    from brainprog.tracking.scoring import evaluate
    from brainprog.tracking.trackers import chosen_tracker

    if isinstance(start_frame, bool) or not isinstance(start_frame, int) or start_frame < 0:
        raise ConfigError(f"start_frame must be an integer >= 0, got {start_frame!r}")
    source = open_video(video)
    check_start_frame(source, start_frame)
    if box is not None:
        box = box_in_frame(drawn_box(box, where="box"), source.size, where="box")
    chosen, settings = chosen_tracker(
        tracker, source.size, program=str(program), model=model, kgain=kgain, reacquire=reacquire, resolution=resolution
    )
    if out is None:
        return evaluate(chosen, source, start_frame=start_frame, start_box=box)[1]
    return track_to_folder(chosen, source, out, settings=settings, start_frame=start_frame, start_box=box)[1]


def stream(
    source: str | int | Path,
    *,
    program: str | Path = "itti",
    model: str | Path | None = None,
    tracker: str | None = None,
    box: tuple[float, float, float, float] | None = None,
    max_frames: int | None = None,
    duration: float | None = None,
    timeout: float = STALL_SECONDS,
    kgain: float = 0.5,
    resolution: tuple[int, int] | None = None,
) -> LiveTracking:
    """Follow the object on a live source, as ``brainprog track --source`` does.

    Frames are read as they come (a reader thread); a frame that arrives while the previous one is
    still being processed is dropped and counted. Iterate the result for one
    :class:`~brainprog.tracking.live.LiveStep` per processed frame (``.as_json()`` is the line the
    command prints); afterwards ``.ended`` says why it stopped and ``.summary()`` gives the counts and
    latencies.

    Parameters
    ----------
    source : str, int or Path
        A camera index, a stream URL (``rtsp://``, ``http://``) or a video file, played at its own
        frame rate.
    program, model, tracker, kgain, resolution
        As :func:`track` takes them; an OpenCV tracker needs ``box``.
    box : (x, y, w, h), optional
        A start box on the first processed frame, for the trackers that need one.
    max_frames, duration : optional
        Stop after that many processed frames, or seconds.
    timeout : float
        Seconds without a frame after which a source counts as stalled.

    Returns
    -------
    LiveTracking
        An iterable of the steps, read once.

    Raises
    ------
    DataError
        The source cannot be opened; while iterating, a camera or stream ended or stalled.
    ConfigError
        An unknown tracker, a model with an OpenCV tracker, or an OpenCV tracker without ``box``.

    Examples
    --------
    >>> import cv2
    >>> frames = sorted((brainprog.paths.sample_dir() / "davis2016-blackswan" / "frames").glob("*.jpg"))
    >>> writer = cv2.VideoWriter(str(tmp / "swan.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 5, (854, 480))
    >>> written = [writer.write(cv2.imread(str(path))) for path in frames]
    >>> writer.release()
    >>> run = brainprog.stream(tmp / "swan.avi", program="itti", max_frames=3)
    >>> steps = [step.as_json() for step in run]
    >>> counts = run.summary()
    >>> len(steps), counts["read"] == counts["processed"] + counts["dropped"], run.ended
    (3, True, 'max-frames')
    """
    from brainprog.datasets.streams import open_stream
    from brainprog.datasets.videos import box_in_frame, drawn_box
    from brainprog.errors import ConfigError
    from brainprog.tracking.live import LiveTracking
    from brainprog.tracking.registry import BP_TRACKERS, TRACKERS
    from brainprog.tracking.trackers import chosen_tracker

    tracker = tracker or ("open" if model is not None else "closed")
    if tracker not in TRACKERS:
        raise ConfigError(f"unknown tracker {tracker!r}; choose one of {', '.join(TRACKERS)}")
    if model is not None and tracker not in BP_TRACKERS:
        raise ConfigError(f"a taught model drives the BP trackers ({', '.join(BP_TRACKERS)}), not {tracker!r}")
    if tracker not in BP_TRACKERS and box is None:
        raise ConfigError(f"tracker {tracker!r} needs a start box on a live stream: give box=(x, y, w, h)")
    live = open_stream(source, timeout=timeout)
    if box is not None:
        box = box_in_frame(drawn_box(box, where="box"), live.size, where="box")
    chosen, _ = chosen_tracker(
        tracker, live.size, program=str(program), model=model, kgain=kgain, resolution=resolution
    )
    return LiveTracking(chosen, live, start_box=box, max_frames=max_frames, duration=duration)


def teach(
    video: str | Path,
    *,
    out: str | Path,
    frames: str | tuple[int, ...] | None = None,
    box: tuple[float, float, float, float] | None = None,
    frame: int | None = None,
    boxes: str | Path | None = None,
    mask_from: str = "grabcut",
    budget_seconds: float = 10.0,
    generations: int | None = None,
    seed: int | None = None,
    jobs: int = 2,
    references: bool = True,
    self_train: int | None = None,
    video_out: bool = True,
    quiet: bool = True,
) -> dict:
    """Teach a tracker on a few frames of ``video``, then track and score the rest (``brainprog teach``).

    Parameters
    ----------
    video : str or Path
        A DAVIS or OTB folder, a frame folder or a video file.
    out : str or Path
        Where the model, its programs and the tracking are written (the folder
        ``brainprog track --model`` reads).
    frames : str or tuple of int, optional
        Teaching frames (``"0-9"``), taught from the video's masks or from ``boxes``.
    box : (x, y, w, h), optional
        One box drawn on ``frame`` — the way a tracker user starts; its mask is estimated.
    frame : int, optional
        The frame ``box`` is drawn on (default 0).
    boxes : str or Path, optional
        Drawn boxes of ``frames``: an OTB ``groundtruth_rect.txt`` or a ``frame,x,y,w,h`` CSV.
    mask_from : {"grabcut", "ellipse", "box"}
        How a box's mask is estimated (:mod:`brainprog.tracking.box_masks`).
    budget_seconds, generations, seed, jobs
        Seconds of evolution (both programs together) — or, with ``generations``, that many
        generations each, the same model for the same seed on any machine — the random seed (None:
        drawn and recorded) and the worker processes.
    references : bool
        Score the references beside the taught tracker.
    self_train : int or None
        Self-training (``teach --self-train``): track this many frames ahead, then teach again with
        the confident ones (their masks the tracker's regions); 0 teaches once; None: 15 frames when
        one frame teaches, else 0.
    video_out : bool
        Write the annotated video and strip (``teach --no-video`` when False).
    quiet : bool
        No readable report on standard output.

    Returns
    -------
    dict
        The taught tracker's summary (see :func:`track`), scored from the frame after the last
        teaching frame, with ``references``: the OpenCV trackers started from the same box, the
        floors and the oracles, scored on the same frames. With ``quiet`` False the readable
        report goes to standard output.

    Raises
    ------
    ConfigError
        Contradicting or missing teaching options; DataError for a box outside its frame, a box
        file without a box for a teaching frame, or a video too short.

    Examples
    --------
    >>> swan = brainprog.paths.sample_dir() / "davis2016-blackswan"
    >>> taught = brainprog.teach(swan, box=(120, 70, 395, 320), out=tmp / "swan", budget_seconds=1, seed=1,
    ...                          jobs=1, references=False)
    >>> taught["scored_from_frame"], taught["taught_from"]
    (1, 'grabcut')
    """
    import io
    import sys

    from brainprog.datasets.videos import open_video
    from brainprog.protocol.teach_video import TeachConfig, teach_video, teaching_request

    indices, drawn = teaching_request(frames=frames, box=box, frame=frame, boxes=boxes)
    config = TeachConfig(
        frames=indices,
        boxes=drawn,
        mask_method=mask_from,
        budget_seconds=float(budget_seconds),
        generations=generations,
        seed=seed,
        jobs=jobs,
        references=references,
        self_train=None if self_train is None else int(self_train),
        video=video_out,
    )
    return teach_video(open_video(video), config, out=Path(out), report=io.StringIO() if quiet else sys.stdout)


def export(program: str | Path, path: str | Path, *, fmt: str | None = None, simplify: bool | None = None) -> Path:
    """Write ``program`` as readable text, a standalone NumPy/OpenCV module, a program file or a C++ source.

    Parameters
    ----------
    program : str or Path
        As :func:`load_program` takes it (a program or a committee).
    path : str or Path
        The file to write.
    fmt : {"text", "python", "json", "cpp"}, optional
        Default: from the suffix of ``path`` (``.txt``, ``.py``, ``.json``, ``.cpp``; ``cpp`` also writes a
        ``CMakeLists.txt`` beside it).
    simplify : bool, optional
        Exact simplification first (default: the text and Python forms are simplified).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ProgramError
        ``program`` cannot be loaded or ``fmt`` is unknown.

    Examples
    --------
    >>> module = brainprog.export("table7", tmp / "table7.py")
    >>> "def saliency" in module.read_text()
    True
    """
    from brainprog.programs.export import export_loaded, output_format

    path = Path(path)
    return export_loaded(load_program(program), output_format(fmt, path), path, simplify=simplify)
