"""The chain of papers/001: evolve on one object class, then track that object, with no box, in videos never seen.

A chain config is an experiment config (``data.kind = "frames"``) whose ``data.sequences`` name the
sequences of one class and whose ``data.folds`` equals their number, so that each fold holds one
sequence: every fold's runs evolve on the frames of the other sequences (leave one sequence out).
Its ``[chain]`` table (:class:`ChainTracking`) says how each left-out sequence's program is chosen
and how the sequence is then tracked by it, closed loop and with no box, from frame 0.

The program is never chosen on the left-out sequence. By default (``select = "train"``) it is the
best run of the fold by training F. With ``select = "held_out"`` (or ``"committee"``) it is chosen on
frames its evolution did not see: for each left-out sequence an experiment of its own leaves each
of the *other* sequences out in turn (:func:`held_out_config`), so every run there evolves on all
but one training sequence and is scored (its test F) on that one, the held-out F. ``held_out``
tracks with the run of the best held-out F; ``committee`` with the committee
(:class:`~brainprog.programs.committee.Committee`, the mean of max-normalised |SM|) of each held-out
sequence's best run. Either needs at least three sequences, and each run then evolves on one
sequence fewer.

Beside the evolved tracker every left-out sequence is tracked, on the same frames, by the same
tracker with Itti-Koch's stream instead of the program (with the config's ``[ads]`` settings, as the
program's), the floors (the frame centre; the frozen first-frame detection, the program's
proto-object box on frame 0 on every frame; the frozen truth box of frame 0), OpenCV's CSRT
given frame 0's truth box, an advantage the others lack, and the oracles (the truth box, centroid and
mask of every frame: each measure's ceiling).

Layout: the experiment's (:class:`~brainprog.protocol.results.ResultsFolder`), and::

    OUT/chain.csv       one row per (left-out sequence, tracker), then one mean row per tracker
    OUT/chain.md        the means, where the chain breaks per sequence, the full table
    OUT/chain.json      the tracking settings, each sequence's fold and program, every summary
    OUT/track/<seq>/    the evolved tracker's frames.csv (per frame) and summary.json
    OUT/held_out/<seq>/ with select 'held_out' or 'committee' (and no experiment in OUT itself): the
                        experiment choosing <seq>'s program, and its committee.json
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

from brainprog.datasets.folds import read_folds_csv
from brainprog.datasets.images import ImageSet
from brainprog.datasets.videos import open_video
from brainprog.errors import ConfigError, DataError
from brainprog.programs.committee import Committee
from brainprog.programs.files import load_program_file, save_committee_file
from brainprog.protocol.config import RunConfig, build_strict, config_from_file_data, read_config_data
from brainprog.protocol.experiment import Experiment, config_dataset
from brainprog.protocol.results import ResultsFolder, RunRecord
from brainprog.protocol.scoring import score_image_set
from brainprog.provenance import source_commit, versions
from brainprog.records import write_json
from brainprog.safety import write_atomic
from brainprog.tracking.attention import GAZE_POINTS
from brainprog.tracking.detectors import load_detectors, measure_detection
from brainprog.tracking.outputs import write_frames_csv
from brainprog.tracking.references import reference_trackers
from brainprog.tracking.registry import BP_TRACKERS, DEFAULT_KGAIN
from brainprog.tracking.scoring import evaluate, evaluate_all
from brainprog.tracking.tables import TABLE_COLUMNS, looks_at_frames, markdown_table, mean_row, write_table_csv
from brainprog.tracking.trackers import FixedBoxTracker, tracker_for

__all__ = [
    "SELECTIONS",
    "HELD_OUT",
    "Choice",
    "ChainTracking",
    "check_chain",
    "load_chain_config",
    "left_out",
    "held_out_config",
    "chosen_programs",
    "run_chain",
    "track_left_out",
    "chain_markdown",
]

EVOLVED, ITTI, FROZEN_DETECTION = "evolved", "itti-koch", "frozen detection"
"""Labels of the evolved tracker, the same tracker on Itti-Koch's stream, and the frozen first-frame detection."""
SELECTIONS = ("train", "held_out", "committee")
"""How a chain chooses each left-out sequence's program (``[chain] select``; see the module docstring)."""
HELD_OUT = "held_out"
"""The folder (in OUT) of the experiments choosing the programs on held-out sequences."""


@dataclass(frozen=True)
class Choice:
    """The program tracking one left-out sequence and the runs it was chosen from."""

    program: Path
    """The program (or committee) file."""
    fold: int | None
    """The left-out sequence's fold in the chain's experiment (None: chosen by an experiment of its own)."""
    runs: tuple[dict, ...]
    """The summaries of the chosen runs (one, or a committee's members)."""
    held_out_f: float | None
    """The F the choice was made on, on frames the runs' evolution did not see (None: chosen by training F)."""


@dataclass(frozen=True)
class ChainTracking:
    """How a chain chooses each left-out sequence's program and tracks it (the config's ``[chain]`` table)."""

    select: str = "train"
    """'train': the fold's best run by training F; 'held_out': the run with the best F on a held-out training
    sequence; 'committee': the committee of each held-out sequence's best run (the module docstring)."""

    tracker: str = "closed"
    """The BP tracker: 'closed' (papers/001 Eq. 11-13), 'open' or 'kalman'."""
    kgain: float = DEFAULT_KGAIN
    """kGain of the closed loop."""
    prior_sigma: float = 0.0
    """The prediction as a position prior (:class:`~brainprog.tracking.prior.PredictionPrior`): the Gaussian's sigma
    as a share of each side (the centre prior's is 1/6); 0 = off."""
    window: float = 0.0
    """Gating by the prediction: the map is kept only inside a box around it, half-sides this share of each
    side (:class:`~brainprog.tracking.prior.PredictionPrior`); 0 = off."""
    centre_start: bool = False
    """The centre prior on the first detection only: the tracker starts on the most central salient place."""
    reacquire: bool = False
    """Re-acquisition when the detection jumps or collapses: a window search, then saccades with inhibition of
    return."""
    gaze: str = "centroid"
    """The gaze point the tracker follows: the proto-object's 'centroid' or its 'peak'
    (:class:`~brainprog.tracking.trackers.BPTracker`)."""
    references: bool = True
    """Also track with Itti-Koch, the floors and CSRT (false: the evolved tracker alone)."""

    def __post_init__(self):
        if self.tracker not in BP_TRACKERS:
            raise ValueError(f"chain.tracker must be one of {', '.join(BP_TRACKERS)}, got {self.tracker!r}")
        if not 0.0 <= self.kgain <= 1.0:
            raise ValueError(f"chain.kgain must lie in [0, 1], got {self.kgain}")
        if self.gaze not in GAZE_POINTS:
            raise ValueError(f"chain.gaze must be one of {', '.join(GAZE_POINTS)}, got {self.gaze!r}")
        if not 0.0 <= self.prior_sigma <= 10.0:
            raise ValueError(f"chain.prior_sigma must lie in [0, 10] (0: off), got {self.prior_sigma}")
        if not 0.0 <= self.window <= 10.0:
            raise ValueError(f"chain.window must lie in [0, 10] (0: off), got {self.window}")
        if self.select not in SELECTIONS:
            raise ValueError(f"chain.select must be one of {', '.join(SELECTIONS)}, got {self.select!r}")


def check_chain(config: RunConfig, tracking: ChainTracking | None = None) -> None:
    """ConfigError unless ``config`` leaves one sequence out, with three sequences or more when ``tracking``
    chooses on held-out sequences (see the module docstring)."""
    data = config.data
    if data.kind != "frames" or len(data.sequences) < 2:
        raise ConfigError("a chain needs data.kind = 'frames' and at least two data.sequences (one class)")
    if data.folds != len(data.sequences):
        raise ConfigError(
            f"data.folds must equal the number of data.sequences ({len(data.sequences)}) so that each fold leaves "
            f"one sequence out, got {data.folds}"
        )
    if config.protocol.test_folds:
        raise ConfigError("a chain leaves every sequence out once: drop protocol.test_folds")
    if config.sweep:
        raise ConfigError("a chain runs one experiment: drop the [sweep] table")
    if tracking is not None and tracking.select != "train" and len(data.sequences) < 3:
        raise ConfigError(
            f"chain.select = {tracking.select!r} holds a training sequence out: it needs at least three data.sequences"
        )


def load_chain_config(path: Path) -> tuple[RunConfig, ChainTracking]:
    """The experiment and the ``[chain]`` table of a chain config file; errors name the file."""
    path = Path(path)
    data = read_config_data(path)
    table = data.pop("chain", {})
    config = config_from_file_data(data, path)
    try:
        tracking = build_strict(ChainTracking, table, "chain")
        check_chain(config, tracking)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return config, tracking


def left_out(folder: ResultsFolder) -> dict[str, tuple[int, Path]]:
    """Sequence -> (its fold, the best program of the runs that never saw it)."""
    mapping, groups = read_folds_csv(folder.folds_csv)
    best = folder.best_per_fold()
    found = {}
    for item, fold in mapping.items():
        if fold not in best:
            raise DataError(f"{folder.root}: no finished run for fold {fold}")
        found[groups[item]] = (fold, best[fold].program)
    return dict(sorted(found.items()))


def held_out_config(config: RunConfig, sequence: str) -> RunConfig:
    """The experiment choosing ``sequence``'s program: the chain's other sequences, each left out once (its split
    the fold seed's), so that every run's test F is its F on a training sequence it did not evolve on."""
    others = tuple(name for name in config.data.sequences if name != sequence)
    data = dataclasses.replace(config.data, sequences=others, folds=len(others), folds_file="")
    return dataclasses.replace(config, data=data)


def _held_out_best(runs: list[RunRecord]) -> RunRecord:
    """The run with the best held-out F (its test F; the first of equals)."""
    return max(runs, key=lambda r: (float(r.summary["test_f"]), -runs.index(r)))


def chosen_programs(config: RunConfig, tracking: ChainTracking, experiment: Path) -> dict[str, Choice]:
    """Sequence -> the program that tracks it, chosen as ``tracking.select`` says from the finished runs in
    ``experiment`` (never on the sequence itself); a committee is written to its held-out folder."""
    experiment = Path(experiment)
    if tracking.select == "train":
        folder = ResultsFolder(experiment)
        return {
            sequence: Choice(program, fold, (folder.best_run(fold=fold).summary,), held_out_f=None)
            for sequence, (fold, program) in left_out(folder).items()
        }
    choices = {}
    for sequence in sorted(config.data.sequences):
        inner = ResultsFolder(experiment / HELD_OUT / sequence)
        runs = inner.runs()
        if not runs:
            raise DataError(f"{inner.root}: no finished run to choose {sequence}'s program from")
        if tracking.select == "held_out":
            run = _held_out_best(runs)
            choices[sequence] = Choice(run.program, None, (run.summary,), held_out_f=float(run.summary["test_f"]))
            continue
        members = [_held_out_best([r for r in runs if r.group == group]) for group in sorted({r.group for r in runs})]
        committee = Committee(
            [load_program_file(member.program) for member in members],
            proto_threshold=config.ads.proto_threshold,
            meta={"resolution": list(config.data.resolution)},
        )
        path = save_committee_file(inner.root / "committee.json", committee)
        held_out_f = sum(float(member.summary["test_f"]) for member in members) / len(members)
        choices[sequence] = Choice(path, None, tuple(member.summary for member in members), held_out_f=held_out_f)
    return choices


def run_chain(
    config: RunConfig,
    tracking: ChainTracking,
    out: Path,
    *,
    jobs: int = 1,
    quiet: bool = False,
    resume: bool = False,
) -> list[dict]:
    """Evolve every fold (leave one sequence out), or with a held-out selection every left-out sequence's
    experiment in OUT/held_out/, then track and score each left-out sequence (see :func:`track_left_out`).

    With ``resume`` the finished runs in ``out`` are kept (an unfinished one continues) and the
    tracking is done afresh. Returns the rows of ``chain.csv``.
    """
    check_chain(config, tracking)
    config_dataset(config)  # a sequence that is not there is refused before anything is written
    if tracking.select == "train":
        experiment = Experiment(config, out, jobs=jobs, quiet=quiet)
        experiment.run(resume=resume)
        return track_left_out(experiment.config, tracking, out, quiet=quiet)
    for sequence in sorted(config.data.sequences):
        inner = held_out_config(config, sequence)
        experiment = Experiment(inner, Path(out) / HELD_OUT / sequence, jobs=jobs, quiet=quiet)
        experiment.run(resume=resume)
        config = dataclasses.replace(config, seed=experiment.config.seed)  # a drawn seed, the same for every one
    return track_left_out(config, tracking, out, quiet=quiet)


def track_left_out(
    config: RunConfig,
    tracking: ChainTracking,
    experiment: Path,
    out: Path | None = None,
    *,
    choices: dict[str, Choice] | None = None,
    quiet: bool = False,
) -> list[dict]:
    """Track each left-out sequence of the finished chain in ``experiment`` with the program
    :func:`chosen_programs` chooses for it (or ``choices`` gives), score it beside the references, and write
    chain.csv, chain.md, chain.json and track/ into ``out`` (default: ``experiment``). ``config`` is the
    chain's, its seed set. Returns the rows of chain.csv.
    """
    out = Path(experiment if out is None else out)
    started = time.time()
    rows, records = [], []
    choices = chosen_programs(config, tracking, experiment) if choices is None else choices
    for sequence, choice in choices.items():
        source = open_video(config.data.resolved_path() / sequence)
        summaries = _track_sequence(source, choice.program, config, tracking, out)
        records.append(
            {
                "sequence": sequence,
                "fold": choice.fold,
                "program": str(choice.program),
                "train_f": sum(run["train_f"] for run in choice.runs) / len(choice.runs),
                "held_out_f": choice.held_out_f,
                "test_f": _frames_f(choice.program, config, sequence),
                "runs": list(choice.runs),
                "tracking": summaries,
            }
        )
        for label, summary in summaries.items():
            rows.append({"sequence": sequence, "tracker": label, **{k: summary[k] for k in TABLE_COLUMNS}})
            if not looks_at_frames(summary):
                rows[-1]["fps"] = None
        if not quiet:
            evolved = summaries[EVOLVED]
            gaze = f"inside {evolved['inside_rate']:.3f}, gaze P@20px {evolved['centroid_precision_20px']:.3f}"
            print(f"{sequence}: {gaze}", flush=True)
    labels = list(dict.fromkeys(row["tracker"] for row in rows))
    means = [mean_row(label, [r for r in rows if r["tracker"] == label]) for label in labels]
    out.mkdir(parents=True, exist_ok=True)
    write_table_csv(out / "chain.csv", rows + means)
    write_atomic(out / "chain.md", chain_markdown(config, tracking, records, rows, means))
    record = {
        "config": config.as_dict(),
        "chain": dataclasses.asdict(tracking),
        "seed": config.seed,
        "experiment": str(Path(experiment).absolute()),
        "sequences": records,
        "versions": versions(),
        "source_commit": source_commit(),
        "tracking_seconds": round(time.time() - started, 2),
    }
    write_atomic(out / "chain.json", json.dumps(record, indent=1, default=float) + "\n")
    return rows + means


def _frames_f(program: Path, config: RunConfig, sequence: str) -> float:
    """The program's mean F on the sequence's frames as the chain's experiment scores a test fold (every
    ``frame_step``-th frame at the program's resolution)."""
    frames = ImageSet.open_frames(config.data.resolved_path(), sequences=[sequence], every=config.data.frame_step)
    return score_image_set(load_detectors(str(program))[0], frames)["mean_f"]


def _track_sequence(source, program: Path, config: RunConfig, tracking: ChainTracking, out: Path) -> dict:
    """Every tracker's summary on one left-out sequence, the evolved tracker's outputs in OUT/track/<sequence>/."""
    options = {
        "kgain": tracking.kgain,
        "reacquire": tracking.reacquire,
        "prior_sigma": tracking.prior_sigma or None,
        "window": tracking.window or None,
        "centre_start": tracking.centre_start,
        "gaze": tracking.gaze,
    }
    detectors = load_detectors(str(program))
    evolved = tracker_for(tracking.tracker, detectors, source.size, **options)
    scores, summary = evaluate(evolved, source)
    summary = {"sequence": source.name, "program": str(program), **dataclasses.asdict(tracking), **summary}
    write_frames_csv(scores, out / "track" / source.name / "frames.csv")
    write_json(out / "track" / source.name / "summary.json", summary)
    summaries = {EVOLVED: summary}
    if not tracking.references:
        return summaries
    itti = load_detectors("itti", resolution=tuple(config.data.resolution), params=config.ads)
    trackers = [(ITTI, tracker_for(tracking.tracker, itti, source.size, **options))]
    trackers.append((FROZEN_DETECTION, FixedBoxTracker("frozen detection", _first_detection_box(detectors[0], source))))
    trackers += reference_trackers(source, 0, opencv=("csrt",))
    for (label, _), (_, scored) in zip(trackers, evaluate_all([tracker for _, tracker in trackers], source)):
        summaries[label] = scored
    return summaries


def _first_detection_box(detector, source) -> tuple:
    """The box of the program's proto-object on the first frame (the whole frame when it finds nothing)."""
    frame = next(iter(source))
    found = measure_detection(detector.detect(frame.rgb))
    width, height = source.size
    return (0, 0, width, height) if found is None else found.box


_SELECTED_BY = {
    "train": "each row's program is its fold's best run by training F",
    "held_out": "each row's program is the run with the best F on a held-out training sequence (its evolution "
    "on the other one)",
    "committee": "each row's program is the committee of each held-out training sequence's best run",
}
"""How chain.md says each ``select`` chose the programs."""


def chain_markdown(config: RunConfig, tracking: ChainTracking, records: list, rows: list, means: list) -> str:
    """chain.md: the means, per sequence what the program did on the frames and in the tracker, the full table."""
    lines = [
        f"# The class chain: {config.name}",
        "",
        f"Leave one sequence out over {', '.join(config.data.sequences)}: the programs evolved on the frames "
        f"of the others (every {config.data.frame_step}th frame at {config.data.resolution[0]}x"
        f"{config.data.resolution[1]}, population {config.gp.population}, {config.gp.generations} generations, "
        f"{config.protocol.runs_per_fold} run(s) per fold, seed {config.seed}); {_SELECTED_BY[tracking.select]}. "
        f"It tracked the left-out sequence with no box from frame 0: tracker "
        f"{tracking.tracker} (kGain {tracking.kgain}), prediction prior "
        f"{tracking.prior_sigma or 'off'}, gate {tracking.window or 'off'}, centre prior on the start "
        f"{'on' if tracking.centre_start else 'off'}, re-acquisition {'on' if tracking.reacquire else 'off'}, "
        f"gaze at the proto-object's {tracking.gaze}. CSRT is given "
        "frame 0's truth box; the frozen box is that box on every frame; the oracles read every frame's truth.",
        "",
        "## Means over the left-out sequences",
        "",
        markdown_table(means),
        "## Per left-out sequence: the program on the frames, then in the tracker",
        "",
        "| sequence | fold | train F | held-out F | frames: test F | frames: peak inside | frames: centroid inside "
        "| tracked: gaze inside | tracked: gaze P@20px | tracked: lost |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for record in records:
        evolved, run = record["tracking"][EVOLVED], record["runs"][0]
        outer = record["held_out_f"] is None
        cells = [
            record["sequence"],
            "–" if record["fold"] is None else str(record["fold"]),
            f"{record['train_f']:.3f}",
            "–" if outer else f"{record['held_out_f']:.3f}",
            f"{record['test_f']:.3f}",
            f"{run['test_peak_inside']:.3f}" if outer else "–",
            f"{run['test_centroid_inside']:.3f}" if outer else "–",
            f"{evolved['inside_rate']:.3f}",
            f"{evolved['centroid_precision_20px']:.3f}",
            f"{evolved['lost_rate']:.3f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Every tracker on every left-out sequence", "", markdown_table(rows)]
    return "\n".join(lines)
