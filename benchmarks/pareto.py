"""Accuracy against speed: two-objective fronts next to the single-objective best, timed side by side.

Horses (``--experiment``, a ``gp.objectives = ["f", "ms"]`` results folder, and ``--reference``, the
single-objective one on the same folds): per test fold, the single-objective best run (by training
F, as handed on) and the fastest front member of that fold keeping at least ``--keep`` of its test F,
both timed here in one process at each ``--resolution``; every front member is timed too (the front's
fps range, and the cost model's error on the members at the evolution resolution).

Taught DAVIS sequences (``--teach DIR ...``, folders written by ``brainprog teach --objectives f,ms``,
each with ``--teach-reference`` folders of ``brainprog teach`` on the same frames): the same comparison
per sequence and evolution (bottom-up, and with Iap), the F measured on the frames after teaching, at
the teaching resolution; Iap programs are timed given the back-projection (the tracker computes it for
every frame whatever the program).

    python benchmarks/pareto.py --experiment results/horse_5fold_pareto --reference REF --out pareto.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import best_time, machine  # noqa: E402
from brainprog.cli.options import parse_resolution  # noqa: E402
from brainprog.datasets.videos import open_video  # noqa: E402
from brainprog.evolution.costs import measure_ms, model_error  # noqa: E402
from brainprog.evolution.evaluator import Evaluator  # noqa: E402
from brainprog.evolution.stacks import ImageStack  # noqa: E402
from brainprog.programs.files import load_program_file  # noqa: E402
from brainprog.protocol.picking import evolution_resolution, measurement_images  # noqa: E402
from brainprog.protocol.results import ResultsFolder  # noqa: E402
from brainprog.protocol.teaching import frames_after  # noqa: E402
from brainprog.records import read_json  # noqa: E402
from brainprog.tracking.attention import load_model  # noqa: E402

REPEATS = 5


def _timings(programs: list, frames: dict) -> list[dict]:
    """Measured ms of every (program, params) at every resolution of ``frames`` (resolution -> images)."""
    return [
        {f"{w}x{h}": round(measure_ms(p, images, params, repeats=REPEATS), 3) for (w, h), images in frames.items()}
        for p, params in programs
    ]


def horses(experiment: Path, reference: Path, resolutions: list, keep: float) -> dict:
    folder, ref = ResultsFolder(experiment), ResultsFolder(reference)
    evolved_at = evolution_resolution(folder)
    frames = {r: measurement_images(folder, r) for r in [evolved_at] + [r for r in resolutions if r != evolved_at]}
    front = folder.front_table()
    loaded = [load_program_file(experiment / p) for p in front["program"]]
    best = ref.best_per_fold()
    references = [load_program_file(best[f].program) for f in sorted(best)]
    times = _timings([(p.program, p.params) for p in references + loaded], frames)
    ref_times, front_times = times[: len(references)], times[len(references) :]
    key = "{}x{}".format(*evolved_at)
    front["measured_ms"] = [t[key] for t in front_times]
    folds = []
    for (fold, record), ref_time in zip(sorted(best.items()), ref_times):
        target = keep * record.summary["test_f"]
        members = front[(front["fold"].astype(str) == str(fold)) & (front["test_f"] >= target)]
        row = {"fold": fold, "single_objective": {"run": record.run, "test_f": record.summary["test_f"]} | ref_time}
        if not members.empty:
            chosen = members.sort_values("measured_ms").iloc[0]
            timing = front_times[int(chosen.name)]
            row["fastest_kept"] = {"program": chosen["program"], "test_f": float(chosen["test_f"])} | timing
            row["speedup"] = {r: round(ref_time[r] / timing[r], 2) for r in timing}
        folds.append(row)
    fps = {r: sorted(round(1000.0 / t[r], 1) for t in front_times) for r in front_times[0]}
    return {
        "experiment": str(experiment),
        "reference": str(reference),
        "keep": keep,
        "front_members": len(front),
        "folds": folds,
        "front_fps_range": {r: [values[0], values[-1]] for r, values in fps.items()},
        "cost_model_on_front": model_error(front["predicted_ms"], front["measured_ms"]),
        "cost_model_validation": read_json(folder.cost_model_json, what="cost model")["validation"],
    }


def _scored_f(model, program, images, masks) -> float:
    """Mean F of ``program``'s proto-object on ``images`` (``Iap`` from ``model``'s taught appearance)."""
    maps = [model.appearance.back_project(image) for image in images]
    with tempfile.TemporaryDirectory() as folder:
        stack = ImageStack.write(Path(folder), "scored", images, masks, appearance=maps)
        return float(Evaluator(stack, model.params).metrics([program])[0][:, 0].mean())


def _taught_timings(programs: list, frames: dict, model) -> list[dict]:
    """Measured ms of every program at every resolution of ``frames``, given the taught back-projection."""
    maps = {r: [model.appearance.back_project(image) for image in images] for r, images in frames.items()}
    return [
        {
            f"{w}x{h}": round(measure_ms(p, images, model.params, repeats=REPEATS, appearances=maps[(w, h)]), 3)
            for (w, h), images in frames.items()
        }
        for p in programs
    ]


def taught(pairs: list, resolutions: list, keep: float) -> list[dict]:
    """Per taught sequence and evolution: the single-objective program against the fastest kept front member."""
    rows = []
    for folder, reference in pairs:
        model, ref_model = load_model(folder / "model.json"), load_model(reference / "model.json")
        source = open_video(Path(model.meta["video"]))
        start = model.meta["teaching_frames"][-1] + 1
        images, masks = frames_after(source, start, resolution=tuple(model.resolution))
        picked = np.linspace(0, len(images) - 1, min(6, len(images))).astype(int)
        frames = {}
        for r in [tuple(model.resolution)] + resolutions:
            at_r = images if r == tuple(model.resolution) else frames_after(source, start, resolution=r)[0]
            frames[r] = [at_r[i] for i in picked]
        front = pd.read_csv(folder / "front.csv")
        key = "{}x{}".format(*model.resolution)
        back_projection = {  # Iap's own cost, which the tracker pays for every frame whatever the program
            f"{w}x{h}": round(1000 * np.median([best_time(lambda i=i: model.appearance.back_project(i)) for i in f]), 3)
            for (w, h), f in frames.items()
        }
        for name in ("bu", "evolved"):
            ref_program = ref_model.programs[name]
            ref_f = _scored_f(ref_model, ref_program, images, masks)
            members = front[(front["evolution"] == name) & (front["test_f"] >= keep * ref_f)]
            row = {"sequence": source.name, "evolution": name, "single_objective_f": round(ref_f, 4)}
            row |= {"members": int((front["evolution"] == name).sum()), "kept": len(members)}
            if name == "evolved":
                row["back_projection_ms"] = back_projection
            if not members.empty:
                programs = [load_program_file(folder / p).program for p in members["program"]]
                times = _taught_timings(programs + [ref_program], frames, model)
                fastest = min(range(len(programs)), key=lambda i: times[i][key])
                row["fastest_kept"] = {"program": members["program"].iloc[fastest]} | times[fastest]
                row["fastest_kept"]["test_f"] = round(float(members["test_f"].iloc[fastest]), 4)
                row["single_objective"] = times[-1]
                row["speedup"] = {r: round(times[-1][r] / times[fastest][r], 2) for r in times[-1]}
            rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", type=Path)
    parser.add_argument("--reference", type=Path)
    parser.add_argument("--teach", type=Path, nargs="*", default=[])
    parser.add_argument("--teach-reference", type=Path, nargs="*", default=[])
    parser.add_argument("--resolution", type=parse_resolution, nargs="*", default=[(854, 480)])
    parser.add_argument("--keep", type=float, default=0.95)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    record = {"machine": machine()}
    if args.experiment:
        record["horses"] = horses(args.experiment, args.reference, args.resolution, args.keep)
    if args.teach:
        record["taught"] = taught(list(zip(args.teach, args.teach_reference)), args.resolution, args.keep)
    args.out.write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
