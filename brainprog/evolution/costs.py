"""What a program costs per frame: a per-primitive cost model calibrated on this machine, and measured times.

A program's milliseconds per frame are predicted as the fixed stages it needs (colour channels,
opponencies, the intensity map, one centre-surround per conspicuity map its EFI reads, the
proto-object) plus, for every node of the trees it actually runs, that primitive's time at the
size it runs at: the image's for EVO_O/EVO_C/EVO_S, the conspicuity maps' for the EFI. A
derivative terminal (``Dx_Iv``, ``Dyy_CM_O``) is computed once per frame however often a tree
reads it, so it is counted once. ``Iap``, the taught back-projection, is an input and costs nothing here.

The model is timed once on real images at the evaluation resolution (:func:`calibrate`), written
with its machine, resolution and versions (:meth:`CostModel.to_dict`), and checked against measured
whole-program times (:func:`validate`), whose error it records.
"""

from __future__ import annotations

import json
import math
import platform
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from deap import gp

from brainprog import primitives
from brainprog.ads import skeleton
from brainprog.ads.saliency import StreamParams, is_resolution
from brainprog.errors import RunDirError
from brainprog.evolution.variation import random_program
from brainprog.primitives.catalogue import APPEARANCE, COLOUR_CHANNELS, OPPONENTS
from brainprog.programs.run import detect
from brainprog.programs.trees import Program, is_constant, used_maps
from brainprog.provenance import processor_name, versions
from brainprog.records import check_header, read_json
from brainprog.safety import write_atomic

__all__ = [
    "FORMAT",
    "VERSION",
    "KEYS",
    "TIMED_STAGES",
    "FITTED",
    "STAGES",
    "DERIVATIVE_KERNELS",
    "CONSTANT_ARGUMENT",
    "CALIBRATION_REPEATS",
    "CALIBRATION_PROGRAMS",
    "CostModel",
    "read_cost_model",
    "write_cost_model",
    "nodes_run",
    "machine_record",
    "calibrate",
    "random_programs",
    "measure_ms",
    "measure_committee_ms",
    "model_error",
    "validate",
    "VALIDATION_PROGRAMS",
    "calibrated_and_checked",
    "recorded_or_calibrated",
]

FORMAT = "brainprog-cost-model"
VERSION = 1
KEYS = {"format", "version", "resolution", "machine", "stages", "nodes", "derivatives", "validation"}
TIMED_STAGES = ("colour_channels", "opponents", "intensity", "conspicuity", "proto_object")
"""The fixed stages of the stream, timed once each (``conspicuity``: one centre-surround)."""
FITTED = ("scale", "program", "per_node")
"""Fitted by least squares on :data:`CALIBRATION_PROGRAMS` measured programs: measured ms = ``scale`` x
(the timed stages and nodes a program runs) + ``program`` + ``per_node`` x nodes run (the interpreter's
overheads, and what timing a primitive alone misses of running it inside the stream)."""
STAGES = TIMED_STAGES + FITTED
IMAGE_LEVEL, CM_LEVEL = "image", "cm"
"""The two sizes nodes run at: the evaluation resolution (visual-map trees) and the conspicuity maps' (EFI)."""
DERIVATIVE_KERNELS = tuple(sorted({t.derivative for t in primitives.TERMINALS.values() if t.derivative}))
"""The derivative kernels of terminals (``dx``, ``gauss1``, ...)."""
CONSTANT_ARGUMENT = 0.5
"""The constant given to primitives that take one (``exp_k``) while timing them."""
CALIBRATION_REPEATS = 5
"""Timings per operation and image; the model keeps the fastest (then the median over images)."""
CALIBRATION_PROGRAMS = 24
"""Random programs whose measured times fit the overheads (``program``, ``per_node``)."""
CALIBRATION_SEED, VALIDATION_SEED = 0, 1
"""Seeds of the random programs that calibrate and those that validate a model (never the same)."""


@dataclass(frozen=True)
class CostModel:
    """Milliseconds of every stage, primitive and derivative on one machine at one resolution.

    ``nodes`` and ``derivatives`` map a level (:data:`IMAGE_LEVEL`, :data:`CM_LEVEL`) to
    name -> ms; ``validation`` records the model's error against measured whole programs.
    """

    resolution: tuple[int, int]
    stages: dict
    nodes: dict
    derivatives: dict
    machine: dict = field(default_factory=dict)
    validation: dict = field(default_factory=dict)

    def predict(self, program: Program) -> float:
        """Predicted milliseconds per frame of ``program`` at :attr:`resolution`."""
        stages = self.stages
        overheads = stages["program"] + stages["per_node"] * nodes_run(program)
        return max(0.0, stages["scale"] * self.stream_ms(program) + overheads)

    def predict_committee(self, committee) -> float:
        """Predicted milliseconds per frame of a committee: the sum of its members' (members of one skeleton
        share their conspicuity maps when run, so this bounds the measured time from above)."""
        return float(sum(self.predict(member.program) for member in committee.members))

    def stream_ms(self, program: Program) -> float:
        """The sum of the stages and nodes ``program`` runs, without the interpreter's overheads."""
        efi = program.tree("EFI")
        needed = used_maps(efi)
        total = self.stages["proto_object"] + self.stages["conspicuity"] * len(needed)
        reads = set()
        for kind in program.used_kinds():
            total += self._tree_nodes(program.tree(kind), IMAGE_LEVEL, reads)
        total += self._tree_nodes(efi, CM_LEVEL, reads)
        if "CM_I" in needed:
            reads.add("VM_I")
        if reads & (set(COLOUR_CHANNELS) | set(OPPONENTS) | {"VM_I"}) or any(
            primitives.TERMINALS[name].base in COLOUR_CHANNELS for name in reads if name in primitives.TERMINALS
        ):
            total += self.stages["colour_channels"]
        if reads & set(OPPONENTS):
            total += self.stages["opponents"]
        if "VM_I" in reads:
            total += self.stages["intensity"]
        return float(total)

    def _tree_nodes(self, tree, level: str, reads: set) -> float:
        """Time of ``tree``'s function nodes at ``level``, plus its derivative terminals not yet in ``reads``."""
        total = 0.0
        for node in tree:
            if isinstance(node, gp.Terminal):
                if is_constant(node) or node.name in APPEARANCE or node.name in reads:
                    continue
                reads.add(node.name)
                derivative = primitives.TERMINALS[node.name].derivative
                if derivative is not None:
                    total += self.derivatives[level][derivative]
            else:
                total += self.nodes[level][node.name]
        return total

    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "resolution": list(self.resolution),
            "machine": self.machine,
            "stages": self.stages,
            "nodes": self.nodes,
            "derivatives": self.derivatives,
            "validation": self.validation,
        }

    @classmethod
    def from_dict(cls, data) -> CostModel:
        """The model of :meth:`to_dict`'s output; ValueError naming the first problem."""
        check_header(data, label="a cost model", what="a cost model", fmt=FORMAT, version=VERSION, keys=KEYS)
        tables = {"stages": {"": data["stages"]}, "nodes": data["nodes"], "derivatives": data["derivatives"]}
        wanted = {
            "stages": {"": STAGES},
            "nodes": dict.fromkeys((IMAGE_LEVEL, CM_LEVEL), tuple(primitives.PRIMITIVES)),
            "derivatives": dict.fromkeys((IMAGE_LEVEL, CM_LEVEL), DERIVATIVE_KERNELS),
        }
        for key, levels in wanted.items():
            for level, names in levels.items():
                table = tables[key].get(level) if isinstance(tables[key], dict) else None
                for name in names:
                    value = table.get(name) if isinstance(table, dict) else None
                    low = -1e6 if name in FITTED and key == "stages" else 0  # a fitted overhead may be negative
                    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value < 1e6:
                        where = f"{key}.{level}.{name}" if level else f"{key}.{name}"
                        raise ValueError(f"{where} must be a number in [{low:g}, 1e6) (ms), got {value!r}")
        if not is_resolution(data["resolution"]):
            raise ValueError(f"resolution must be [width, height], got {data['resolution']!r}")
        return cls(
            tuple(data["resolution"]),
            data["stages"],
            data["nodes"],
            data["derivatives"],
            data["machine"],
            data["validation"],
        )


def read_cost_model(path: Path) -> CostModel:
    """The cost model written at ``path`` (a RunDirError line if it is missing, damaged or malformed)."""
    try:
        return CostModel.from_dict(read_json(path, what="cost model"))
    except ValueError as exc:
        raise RunDirError(f"{path}: {exc}") from None


def write_cost_model(path: Path, model: CostModel) -> None:
    write_atomic(path, json.dumps(model.to_dict(), indent=1) + "\n")


def nodes_run(program: Program) -> int:
    """Nodes of the trees ``program`` runs: its EFI and the visual-map trees the EFI reads."""
    return len(program.tree("EFI")) + sum(len(program.tree(kind)) for kind in program.used_kinds())


def machine_record() -> dict:
    """What a cost model belongs to: the processor, the resolution-independent versions."""
    found = versions()
    return {
        "processor": processor_name() or platform.processor() or "unknown",
        "machine": platform.machine(),
        "python": found["python"],
        "brainprog": found["brainprog"],
        "numpy": found["numpy"],
        "opencv": found["opencv-contrib-python-headless"],
    }


def _timed_ms(function, arguments: list[tuple], repeats: int) -> float:
    """Milliseconds of ``function(*a)``: the median over the ``a`` of ``arguments`` of the fastest of
    ``repeats`` calls (the fastest is the one least disturbed by other processes sharing the cores)."""
    times = []
    for args in arguments:
        function(*args)  # warm-up: first calls allocate (and page in) what later calls reuse
        fastest = math.inf
        for _ in range(repeats):
            started = time.perf_counter_ns()
            function(*args)
            fastest = min(fastest, time.perf_counter_ns() - started)
        times.append(fastest)
    return float(np.median(times)) / 1e6


def calibrate(images: list, params: StreamParams = StreamParams(), *, repeats: int = CALIBRATION_REPEATS) -> CostModel:
    """Time every stage, primitive and derivative on ``images`` (RGB uint8, all of one size).

    Primitives are timed on real maps of the images: the value and saturation channels at the
    image's size, and conspicuity maps of those at the EFI's.
    """
    programs = random_programs(CALIBRATION_PROGRAMS, seed=CALIBRATION_SEED)
    for program in programs:
        measure_ms(program, images, params, repeats=1)  # warm-up, so the heap has grown to its working size
    channels = [skeleton.colour_channels(rgb) for rgb in images]
    full = [(c["Iv"], c["Is"]) for c in channels]
    cms = [(params.conspicuity(c["Iv"]), params.conspicuity(c["Is"])) for c in channels]
    maps = [params.conspicuity(skeleton.intensity(c)) for c in channels]
    shape = images[0].shape[:2]
    stages = {
        "colour_channels": _timed_ms(skeleton.colour_channels, [(rgb,) for rgb in images], repeats),
        "opponents": _timed_ms(skeleton.opponents, [(c,) for c in channels], repeats),
        "intensity": _timed_ms(skeleton.intensity, [(c,) for c in channels], repeats),
        "conspicuity": _timed_ms(params.conspicuity, [(c["Iv"],) for c in channels], repeats),
        "proto_object": _timed_ms(
            lambda sm: skeleton.proto_object(sm, shape, params.proto_threshold) and skeleton.is_degenerate(sm),
            [(m,) for m in maps],
            repeats,
        ),
    }
    nodes, derivatives = {}, {}
    for level, pairs in ((IMAGE_LEVEL, full), (CM_LEVEL, cms)):
        nodes[level] = {
            name: _timed_ms(prim, [_arguments(prim, pair) for pair in pairs], repeats)
            for name, prim in sorted(primitives.PRIMITIVES.items())
        }
        derivatives[level] = {
            name: _timed_ms(_derivative(name), [(pair[0],) for pair in pairs], repeats) for name in DERIVATIVE_KERNELS
        }
    width, height = shape[1], shape[0]
    model = CostModel((width, height), stages | dict.fromkeys(FITTED, 0.0), nodes, derivatives, machine_record())
    measured = np.array([measure_ms(p, images, params, repeats=repeats) for p in programs])
    design = np.stack(
        [[model.stream_ms(p) for p in programs], np.ones(len(programs)), [nodes_run(p) for p in programs]]
    )
    fitted, *_ = np.linalg.lstsq(design.T, measured, rcond=None)
    model.stages.update({name: round(float(value), 6) for name, value in zip(FITTED, fitted)})
    return model


def random_programs(count: int, *, seed: int) -> list[Program]:
    """``count`` random programs as generation 0 draws them (ramped half-and-half, depths 1-4)."""
    rng = np.random.default_rng(seed)
    return [random_program(rng, 1, 4) for _ in range(count)]


def _arguments(prim, pair) -> tuple:
    images = iter(pair)
    return tuple(CONSTANT_ARGUMENT if t == primitives.CONSTANT else next(images) for t in prim.arg_types)


def _derivative(kernel_name: str):
    terminal = next(t for t in primitives.TERMINALS.values() if t.derivative == kernel_name)
    return terminal.derive


def measure_ms(
    program: Program, images: list, params: StreamParams = StreamParams(), *, repeats: int = 3, appearances=None
) -> float:
    """Measured milliseconds per frame of ``program`` on ``images`` as ``detect`` runs it (fresh terminals):
    the median over the images of the fastest of ``repeats`` runs. ``appearances``: each image's ``Iap``
    map, for a program that reads it (given, not timed, as the cost model counts it)."""
    maps = [None] * len(images) if appearances is None else appearances
    return _timed_ms(
        lambda rgb, appearance: detect(program, rgb, params, appearance=appearance), list(zip(images, maps)), repeats
    )


def measure_committee_ms(committee, images: list, *, repeats: int = 3) -> float:
    """Measured milliseconds per frame of a :class:`~brainprog.programs.committee.Committee` as ``detect`` runs
    it (every member and the combination), timed as :func:`measure_ms` times a program."""
    return _timed_ms(committee.detect, [(rgb,) for rgb in images], repeats)


def model_error(predicted, measured) -> dict:
    """Median and max relative error |predicted - measured| / measured, and Spearman's rank correlation."""
    predicted, measured = np.asarray(predicted, float), np.asarray(measured, float)
    relative = np.abs(predicted - measured) / measured
    return {
        "programs": int(measured.size),
        "median_relative_error": round(float(np.median(relative)), 4),
        "max_relative_error": round(float(relative.max()), 4),
        "rank_correlation": round(_spearman(predicted, measured), 4),
    }


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    if a.size < 2:
        return float("nan")
    ranks_a = np.argsort(np.argsort(a)).astype(float)
    ranks_b = np.argsort(np.argsort(b)).astype(float)
    return float(np.corrcoef(ranks_a, ranks_b)[0, 1])


def validate(model: CostModel, programs: list, images: list, params: StreamParams = StreamParams()) -> dict:
    """The model's error (see :func:`model_error`) on ``programs``, each measured on ``images``."""
    predicted = [model.predict(p) for p in programs]
    measured = [measure_ms(p, images, params) for p in programs]
    return model_error(predicted, measured)


VALIDATION_PROGRAMS = 24
"""Random programs (other than the calibration ones) whose measured times check a new model."""


def calibrated_and_checked(images: list, params: StreamParams = StreamParams()) -> CostModel:
    """A model calibrated on the first half of ``images`` and validated (its ``validation``) on the other half."""
    half = max(1, len(images) // 2)
    model = calibrate(images[:half], params)
    checked = random_programs(VALIDATION_PROGRAMS, seed=VALIDATION_SEED)
    return replace(model, validation=validate(model, checked, images[half:] or images, params))


def recorded_or_calibrated(path: Path, images: list, params: StreamParams = StreamParams()) -> CostModel:
    """The cost model recorded at ``path`` (so a resumed run predicts exactly as before), else a
    :func:`calibrated_and_checked` one, written there."""
    if path.exists():
        return read_cost_model(path)
    model = calibrated_and_checked(images, params)
    write_cost_model(path, model)
    return model
