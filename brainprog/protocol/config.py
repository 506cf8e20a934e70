"""Experiment configuration: TOML or YAML files loaded into strict dataclasses.

An unknown key, a wrong type or an out-of-range value is a :class:`ConfigError`
naming the file and the key. Every default is documented on its field.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import get_type_hints

import yaml

from brainprog.ads.saliency import StreamParams
from brainprog.datasets.augment import Augmentation
from brainprog.errors import ConfigError
from brainprog.evolution.settings import GPConfig
from brainprog.paths import SHARED, expand_shared
from brainprog.programs.committee import MAX_MEMBERS
from brainprog.safety import (
    MAX_CACHE_MB,
    MAX_FOLDS,
    MAX_LEVELS,
    MAX_RESOLUTION_SIDE,
    MAX_RUNS,
    MAX_SEED,
    MIN_IMAGE_SIDE,
    check_at_least,
    check_at_most,
    check_choice,
    check_name,
    read_text,
)

__all__ = [
    "DataConfig",
    "PIXEL_CLASSIFIER_PROGRAMS",
    "ProtocolConfig",
    "FitnessConfig",
    "BACKENDS",
    "SCHEDULER_SCHEMES",
    "ClusterConfig",
    "RunConfig",
    "build_strict",
    "read_config_data",
    "load_config",
    "config_from_dict",
    "sweep_points",
    "config_from_file_data",
    "SWEEP_SECTIONS",
    "AUTO",
]

AUTO = "auto"
"""``protocol.committee = "auto"``: as many greedy additions (up to one per run) as score best."""


@dataclass(frozen=True)
class DataConfig:
    """Which images, at which resolution, split how."""

    kind: str = "images"
    """'images' (a folder with images/ and masks/) or 'frames' (DAVIS-style sequences, grouped folds)."""
    path: str = ""
    """The data's folder. In a config file a relative path resolves against the file's folder (elsewhere
    against the working directory); '{shared}' expands to ../shared/data next to a brainprog checkout."""
    resolution: tuple[int, int] = (160, 120)
    """Evaluation resolution (width, height): every image and mask is resized to it."""
    folds: int = 5
    fold_seed: int = 0
    """The seed of the split, when no ``folds_file`` gives it."""
    folds_file: str = ""
    """A split file (``group,fold``; :func:`brainprog.datasets.folds.split_folds`) giving the split instead
    of the seed, checked against the data; a relative path resolves like :attr:`path`. The checked-in
    protocols name theirs in ``data/annotations/folds/``."""
    frame_step: int = 1
    """For 'frames': keep every n-th frame."""
    sequences: tuple[str, ...] = ()
    """For 'frames': only these sequence folders under ``path`` (empty = every one). With ``folds`` equal to their
    number each fold holds one sequence: leave one sequence out."""
    on_error: str = "raise"
    """'raise' stops at the first bad item; 'skip' drops it with a warning and a count."""

    def __post_init__(self):
        check_choice("data.kind", self.kind, ("images", "frames"))
        check_choice("data.on_error", self.on_error, ("raise", "skip"))
        if len(self.resolution) != 2 or not MIN_IMAGE_SIDE <= min(self.resolution) <= max(self.resolution) <= (
            MAX_RESOLUTION_SIDE
        ):
            raise ValueError(
                f"data.resolution must be [width, height], each in [{MIN_IMAGE_SIDE}, {MAX_RESOLUTION_SIDE}], "
                f"got {list(self.resolution)}"
            )
        check_at_least("data.folds", self.folds, 2)
        check_at_most("data.folds", self.folds, MAX_FOLDS)
        check_at_least("data.fold_seed", self.fold_seed, 0)
        check_at_most("data.fold_seed", self.fold_seed, MAX_SEED)
        check_at_least("data.frame_step", self.frame_step, 1)
        if self.sequences and self.kind != "frames":
            raise ValueError("data.sequences selects sequences of data.kind 'frames'")
        if len(set(self.sequences)) != len(self.sequences):
            raise ValueError(f"data.sequences names a sequence twice: {list(self.sequences)}")

    def resolved_path(self) -> Path:
        """The data's folder (see :attr:`path`); a ConfigError when it is not set."""
        if not self.path:
            raise ConfigError("data.path is not set: give the folder of the images (or of the sequences)")
        return expand_shared(self.path).absolute()

    def resolved_folds_file(self) -> Path | None:
        """The split file (see :attr:`folds_file`), or None: the split is the seed's."""
        return expand_shared(self.folds_file).absolute() if self.folds_file else None


PIXEL_CLASSIFIER_PROGRAMS = 3000
"""Programs a test fold's evolution scores from which an unset ``protocol.pixel_classifier`` trains the classifier:
its training and scoring (features of every image, a 20-tree forest) take about as long as scoring 800 programs
on that fold, so from here on it adds at most about a quarter to the job (benchmarks/baselines_wait.py)."""


@dataclass(frozen=True)
class ProtocolConfig:
    """Cross-validation: which test folds to run, and how many independent runs per fold."""

    test_folds: tuple[int, ...] = ()
    """Folds used as test sets, 0-based; empty = all folds."""
    runs_per_fold: int = 6
    final_runs: int = 0
    """Extra runs trained on every item (no test set): the programs to deploy, in OUT/all/."""
    pixel_classifier: bool | None = None
    """Train and score the pixel-classifier baseline on every test fold (Itti-Koch and the ellipse always are):
    true, false, or unset: only where it costs little beside the evolution (see :meth:`RunConfig.pixel_classifier`)."""
    committee: int | str | None = None
    """Choose a committee of runs per test fold and hand on the final runs' where it beats the best single run
    (docs/concepts/protocol.md): the number of greedy additions (2 to MAX_MEMBERS), or "auto" (up to one per
    run, as many as score best); unset: none. The handed-on committee needs final_runs >= 2 (its members)."""

    def __post_init__(self):
        _check_committee(self.committee)
        check_at_least("protocol.runs_per_fold", self.runs_per_fold, 1)
        check_at_least("protocol.final_runs", self.final_runs, 0)
        check_at_most("protocol.runs_per_fold", self.runs_per_fold, MAX_RUNS)
        check_at_most("protocol.final_runs", self.final_runs, MAX_RUNS)
        if any(fold < 0 for fold in self.test_folds):
            raise ValueError(f"protocol.test_folds must be fold numbers >= 0, got {list(self.test_folds)}")


def _check_committee(committee) -> None:
    """ValueError unless ``protocol.committee`` is unset, "auto" or a number of additions, 2 to MAX_MEMBERS."""
    additions = isinstance(committee, int) and not isinstance(committee, bool) and 2 <= committee <= MAX_MEMBERS
    if committee is not None and not additions and committee != AUTO:
        raise ValueError(
            f'protocol.committee must be "{AUTO}" or a number of additions from 2 to {MAX_MEMBERS}, got {committee!r}'
        )


@dataclass(frozen=True)
class FitnessConfig:
    """What a program is scored for, per image."""

    peak_weight: float = 0.0
    """w_p of the per-image fitness (1 - w_p - w_c) * F + w_p * [peak of |SM| inside the object]
    + w_c * [proto-object's centroid inside the object]; both 0 = F alone (papers/001)."""
    centroid_weight: float = 0.0
    """w_c: the weight of the proto-object's centroid inside the object, the gaze point a centroid tracker follows."""

    def __post_init__(self):
        for key in ("peak_weight", "centroid_weight"):
            if not 0.0 <= getattr(self, key) <= 1.0:
                raise ValueError(f"fitness.{key} must lie in [0, 1], got {getattr(self, key)}")
        if self.peak_weight + self.centroid_weight > 1.0:
            raise ValueError(
                f"fitness.peak_weight + fitness.centroid_weight must be at most 1, got "
                f"{self.peak_weight} + {self.centroid_weight}"
            )


BACKENDS = ("local", "dask")
"""Where evaluation runs: 'local' (this machine's worker processes) or 'dask' (a ``dask.distributed`` cluster)."""
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
"""Address schemes of a Dask scheduler."""


@dataclass(frozen=True)
class ClusterConfig:
    """Where an experiment runs. Never changes a result, so ``--resume`` may pick another backend."""

    backend: str = "local"
    """'local' (the worker pool of ``--jobs``) or 'dask' (the scheduler at ``scheduler`` or ``scheduler_file``)."""
    scheduler: str = ""
    """A Dask scheduler's address, 'tcp://HOST:PORT'."""
    scheduler_file: str = ""
    """The JSON file a Dask scheduler writes with ``--scheduler-file`` (on a shared file system)."""

    def __post_init__(self):
        check_choice("cluster.backend", self.backend, BACKENDS)
        if self.backend == "local":
            if self.scheduler or self.scheduler_file:
                raise ValueError("cluster.scheduler and cluster.scheduler_file need cluster.backend = 'dask'")
            return
        if bool(self.scheduler) == bool(self.scheduler_file):
            raise ValueError("cluster.backend 'dask' needs exactly one of cluster.scheduler or cluster.scheduler_file")
        if self.scheduler:
            scheme, _, rest = self.scheduler.partition("://")
            host, _, port = rest.rpartition(":")
            if scheme not in SCHEDULER_SCHEMES or not host or not port.isdigit() or not 0 < int(port) < 65536:
                raise ValueError(f"cluster.scheduler must look like tcp://HOST:PORT, got {self.scheduler!r}")


@dataclass(frozen=True)
class RunConfig:
    """A whole experiment."""

    name: str = "experiment"
    seed: int | None = None
    """Master seed; drawn and recorded when absent."""
    data: DataConfig = field(default_factory=DataConfig)
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    gp: GPConfig = field(default_factory=GPConfig)
    ads: StreamParams = field(default_factory=StreamParams)
    fitness: FitnessConfig = field(default_factory=FitnessConfig)
    augment: Augmentation = field(default_factory=Augmentation)
    """Altered copies of every training image (none by default); test images are never altered."""
    sweep: dict = field(default_factory=dict)
    """Departures from this config, each run as its own experiment: 'section.key' -> list of values."""
    cache_mb: int = 1024
    """Budget (MiB, all processes together) of the per-image colour-terminal cache. It keeps the base terminals
    (channels, opponencies, VM_I; 77 KB each at 160x120), not their derivatives: one horse_5fold run keeps
    at most 233 MiB (13 maps of each of its 245 images)."""
    map_cache_mb: int = 256
    """Budget (MiB, all processes together) of the per-image conspicuity-map cache."""
    cluster: ClusterConfig = field(default_factory=ClusterConfig)

    def __post_init__(self):
        check_name(self.name)
        if self.seed is not None:
            check_at_least("seed", self.seed, 0)
            check_at_most("seed", self.seed, MAX_SEED)
        for key in ("cache_mb", "map_cache_mb"):
            check_at_least(key, getattr(self, key), 0)
            check_at_most(key, getattr(self, key), MAX_CACHE_MB)
        check_at_most("ads.levels", self.ads.levels, MAX_LEVELS)
        for key in ("centres", "deltas"):
            if len(getattr(self.ads, key)) > MAX_LEVELS:
                raise ValueError(f"ads.{key} may hold at most {MAX_LEVELS} values")
        unknown = [fold for fold in self.protocol.test_folds if fold >= self.data.folds]
        if unknown:
            raise ValueError(
                f"protocol.test_folds: fold {unknown[0]} does not exist; data.folds = {self.data.folds} "
                f"gives folds 0..{self.data.folds - 1}"
            )

    def pixel_classifier(self) -> bool:
        """Whether the pixel classifier is trained: ``protocol.pixel_classifier`` when set, else whether each test
        fold's evolution scores at least :data:`PIXEL_CLASSIFIER_PROGRAMS` programs."""
        if self.protocol.pixel_classifier is not None:
            return self.protocol.pixel_classifier
        return self.programs_per_fold() >= PIXEL_CLASSIFIER_PROGRAMS

    def programs_per_fold(self) -> int:
        """Programs one test fold's runs score: runs x islands x population x (generations + 1)."""
        gp = self.gp
        return self.protocol.runs_per_fold * gp.islands * gp.population * (gp.generations + 1)

    def as_dict(self) -> dict:
        return _to_plain(dataclasses.asdict(self))

    def result_dict(self) -> dict:
        """:meth:`as_dict` without ``cluster``: what decides the results (compared on ``--resume``)."""
        return {key: value for key, value in self.as_dict().items() if key != "cluster"}


def _to_plain(value):
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [_to_plain(v) for v in value]
    return value


def build_strict(cls, data, where: str):
    """Instantiate dataclass ``cls`` from a mapping, rejecting unknown keys and wrong types."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where or 'top level'}: expected a table of keys, got {type(data).__name__}")
    hints = get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - fields)
    if unknown:
        prefix = f"{where}." if where else ""
        raise ConfigError(f"unknown key '{prefix}{unknown[0]}' (known: {', '.join(sorted(fields))})")
    values = {}
    for key, raw in data.items():
        name = f"{where}.{key}" if where else key
        hint = hints[key]
        if dataclasses.is_dataclass(hint):
            values[key] = build_strict(hint, raw, name)
        else:
            values[key] = _coerce(raw, hint, name)
    try:
        return cls(**values)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _coerce(raw, hint, name):
    text = str(hint)
    if text == "tuple[str, ...]":
        if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
            raise ConfigError(f"{name} must be a list of strings, got {raw!r}")
        return tuple(raw)
    if hint is dict:
        if not isinstance(raw, dict):
            raise ConfigError(f"{name} must be a table, got {raw!r}")
        return raw
    if text.startswith("tuple"):
        if not isinstance(raw, list) or not all(isinstance(v, int) and not isinstance(v, bool) for v in raw):
            raise ConfigError(f"{name} must be a list of integers, got {raw!r}")
        return tuple(raw)
    if hint is bool or hint is str:
        ok = isinstance(raw, hint)
    elif text == "bool | None":
        ok = raw is None or isinstance(raw, bool)
    elif hint is int or text == "int | None":
        ok = (isinstance(raw, int) and not isinstance(raw, bool)) or (raw is None and "None" in text)
    elif hint is float:
        ok = isinstance(raw, (int, float)) and not isinstance(raw, bool)
        raw = float(raw) if ok else raw
    else:
        ok = True
    if not ok:
        expected = text.replace(" | None", "") if "None" in text else hint.__name__
        raise ConfigError(f"{name} must be {expected}, got {raw!r}")
    return raw


def read_config_data(path: Path) -> dict:
    """The plain data of a TOML (.toml) or YAML (.yaml/.yml) config file; errors name the file."""
    path = Path(path)
    if path.suffix not in (".toml", ".yaml", ".yml"):
        raise ConfigError(f"{path}: config must be .toml, .yaml or .yml")
    text = read_text(path, what="config file", error=ConfigError)
    try:
        return tomllib.loads(text) if path.suffix == ".toml" else yaml.load(text, _StrictLoader) or {}
    except (tomllib.TOMLDecodeError, yaml.YAMLError, ValueError, RecursionError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else exc.__class__.__name__
        raise ConfigError(f"{path}: malformed config ({first[:200]})") from None


def load_config(path: Path) -> RunConfig:
    """Read a TOML (.toml) or YAML (.yaml/.yml) experiment file; errors name the file."""
    path = Path(path)
    return config_from_file_data(read_config_data(path), path)


def config_from_file_data(data: dict, path: Path) -> RunConfig:
    """The experiment of the plain ``data`` read from the config file ``path`` (see :func:`load_config`)."""
    try:
        config = config_from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    if not config.data.path:
        raise ConfigError(f"{path}: data.path is not set: give the folder of the images (or of the sequences)")
    return _relative_to(config, path.parent)


class _StrictLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key given twice in one mapping (as TOML does)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (line {key_node.start_mark.line + 1})", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _relative_to(config: RunConfig, folder: Path) -> RunConfig:
    """``config`` with a relative ``data.path`` and ``data.folds_file`` made absolute against ``folder``
    (the config file's)."""

    def resolved(value: str) -> str:
        if not value or SHARED in value or Path(value).is_absolute():
            return value
        return str((folder / value).resolve())

    data = dataclasses.replace(
        config.data, path=resolved(config.data.path), folds_file=resolved(config.data.folds_file)
    )
    return dataclasses.replace(config, data=data)


def config_from_dict(data: dict) -> RunConfig:
    """Build a RunConfig from plain data (as written to a results folder's config.json).

    Every point of a ``sweep`` table is built too, so a bad sweep value is an error here.
    """
    config = build_strict(RunConfig, data, "")
    sweep_points(config)
    return config


SWEEP_SECTIONS = ("data", "protocol", "gp", "ads", "fitness", "augment")
"""The sections of a config a sweep may change."""


def sweep_points(config: RunConfig) -> list[tuple[str, RunConfig]]:
    """The sweep as (label, config) pairs: one departure from ``config`` per listed value, sweep removed.

    A key is 'section.key' ('ads.proto_threshold', 'gp.selection', ...); the label is 'key=value'.
    """
    base = config.as_dict() | {"sweep": {}}
    points = []
    for key, values in config.sweep.items():
        section, _, field_name = key.partition(".")
        if section not in SWEEP_SECTIONS or not field_name:
            raise ConfigError(f"sweep.{key}: a sweep key is 'section.key', section {'/'.join(SWEEP_SECTIONS)}")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"sweep.{key} must be a non-empty list of values")
        for value in values:
            data = base | {section: base[section] | {field_name: value}}
            try:
                variant = build_strict(RunConfig, data, "")
            except ConfigError as exc:
                raise ConfigError(f"sweep.{key} = {value!r}: {exc}") from None
            label = f"{key}={'-'.join(map(str, value)) if isinstance(value, list) else value}"
            points.append((label, dataclasses.replace(variant, name=f"{config.name}-{label}")))
    return points
