"""Frames per second of the taught tracker and OpenCV's trackers, side by side on the same frames; the
taught tracker's frame against an earlier commit's; the opt-in frame levers' speed and scores.

For each sequence (854x480 DAVIS frames, decoded once and not timed): teach a model on frames 0-9
(10 s of evolution, seed 2027), start every tracker at frame 9's truth box, then give each frame
to each tracker in turn, timing each call's wall and CPU time (OpenCV on one thread). On a shared
machine the ratios (taught / CSRT) are the measure to compare; the absolute fps move with the load.
The taught tracker's frame is also split: the CPU ms of its full-frame resize to the model's resolution
and of its maps (back-projection and both programs, ``Attention.maps``), each timed apart on the same
frames, and the rest (locating, sizing, the appearance update, the mask at frame size).

Then, with the same saved models, the taught tracker alone in a fresh process per tree, this checkout
and ``--reference`` (extracted with ``git archive``, run with this checkout's Python environment),
alternating for ``--rounds`` rounds: CPU ms per frame (best round) and a digest of every frame's
position, box, mask and lost flag, which must be the same in both trees. This checkout also runs the
opt-in levers (``Attention(resize="linear")``; frames decoded at a half or a quarter of each side,
``read_rgb(reduction=2 or 4)``, with ``Attention(frame_size=...)``), each timed and scored (OTB, DAVIS and
gaze, :func:`brainprog.tracking.scoring.summarize`) beside the default.

    python benchmarks/tracker_fps.py
    python benchmarks/tracker_fps.py --sequences blackswan cows --rounds 3 --reference e6a2e4c
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import extract, machine  # noqa: E402

from brainprog.datasets.videos import open_video  # noqa: E402
from brainprog.paths import checkout_root  # noqa: E402
from brainprog.tracking.attention import Attention, load_model  # noqa: E402
from brainprog.tracking.trackers import make_tracker, track  # noqa: E402

OPENCV = ("csrt", "kcf", "mil", "mosse")
DEFAULT_REFERENCE = "e6a2e4c"
"""The taught tracker's frame before the third round of speed work."""
LEVERS = {
    "default (exact)": {},
    "resize INTER_LINEAR": {"resize": "linear"},
    "decode at 1/2 a side": {"reduction": 2},
    "decode at 1/4 a side": {"reduction": 4},
}
"""The frame levers this checkout measures: Attention options, and ``reduction`` for ``read_rgb``."""
SCORES = ("otb_precision_20px", "otb_success_auc", "davis_jf", "inside_rate", "centroid_precision_20px")


def sequence_path(videos: Path, name: str) -> Path:
    return videos / f"davis2016-{name}"


def taught_run(model, frames, **options) -> tuple[list, float]:
    """The taught tracker (``open``, started at frame 9's truth box) on frames 10 onwards: the steps and
    the CPU seconds of its updates."""
    tracker = make_tracker("open", attention=Attention(model, **options))
    tracker.init(frames[9].rgb, frames[9].truth.box)
    steps, cpu = [], 0.0
    for frame in frames[10:]:
        began = time.thread_time()
        steps.append(tracker.update(frame.rgb))
        cpu += time.thread_time() - began
    return steps, cpu


def digest(steps) -> str:
    """A hash of every frame's position, box, lost flag and mask."""
    hashed = hashlib.sha256()
    for step in steps:
        hashed.update(repr((step.position, step.box, step.lost)).encode())
        hashed.update(b"-" if step.mask is None else np.packbits(step.mask).tobytes())
    return hashed.hexdigest()[:16]


def reduced_frames(videos: Path, name: str, frames, reduction: int):
    """``frames`` with their pixels decoded ``reduction`` times smaller a side (their truth as it is)."""
    from brainprog.datasets.readers import read_rgb

    files = sorted((sequence_path(videos, name) / "frames").glob("*.jpg"))
    if len(files) != len(frames):
        raise SystemExit(f"{sequence_path(videos, name)}: {len(files)} JPEG frames for {len(frames)} decoded")
    return [replace(frame, rgb=read_rgb(path, reduction=reduction)) for frame, path in zip(frames, files)]


def worker(args) -> int:
    """One tree's taught-tracker frames (see the module docstring), as one JSON line."""
    cv2.setNumThreads(1)
    out = {}
    for name in args.sequences:
        frames = list(open_video(sequence_path(args.videos, name)))
        model = load_model(args.models / f"{name}.json")
        out[name] = {}
        for lever, options in LEVERS.items() if args.levers else [("default (exact)", {})]:
            options = dict(options)
            reduction = options.pop("reduction", 1)
            seen, decode = frames, None
            if args.levers:  # the frames decoded again, timed: in full for the default, else reduced
                began = time.thread_time()
                decoded = reduced_frames(args.videos, name, frames, reduction)
                decode = time.thread_time() - began
                seen = frames if reduction == 1 else decoded
            if reduction != 1:
                options["frame_size"] = (frames[0].rgb.shape[1], frames[0].rgb.shape[0])
            steps, cpu = taught_run(model, seen, **options)
            decode = None if decode is None else decode / len(frames)
            out[name][lever] = {"cpu": cpu, "frames": len(steps), "digest": digest(steps), "decode": decode}
    print(json.dumps(out))
    return 0


def opencv_table(args, scratch: Path) -> None:
    """The first table: each sequence's model taught and saved under ``scratch``, every tracker in turn."""
    totals: dict[str, list[float]] = {}
    stages: dict[str, float] = {}
    for name in args.sequences:
        from brainprog.protocol.teaching import read_teaching_frames, teach
        from brainprog.tracking.attention import save_model

        source = open_video(sequence_path(args.videos, name))
        frames = list(source)
        model = teach(read_teaching_frames(source, tuple(range(10))), budget_seconds=10.0, seed=2027, jobs=1)
        save_model(scratch / f"{name}.json", model)
        trackers = {"taught": make_tracker("open", attention=Attention(model))}
        trackers |= {label: make_tracker(label) for label in OPENCV}
        start = frames[9]
        for tracker in trackers.values():
            tracker.init(start.rgb, start.truth.box)
        wall = dict.fromkeys(trackers, 0.0)
        cpu = dict.fromkeys(trackers, 0.0)
        for frame in frames[10:]:
            for label, tracker in trackers.items():
                began, began_cpu = time.perf_counter(), time.thread_time()
                tracker.update(frame.rgb)
                wall[label] += time.perf_counter() - began
                cpu[label] += time.thread_time() - began_cpu
        count = len(frames) - 10
        attention = Attention(model)
        resolution = tuple(model.resolution)
        began = time.thread_time()
        smalls = [cv2.resize(frame.rgb, resolution, interpolation=cv2.INTER_AREA) for frame in frames[10:]]
        stages["resize"] = stages.get("resize", 0.0) + time.thread_time() - began
        began = time.thread_time()
        for small in smalls:
            attention.maps(small)
        stages["maps"] = stages.get("maps", 0.0) + time.thread_time() - began
        line = f"{name:20s} {count} frames:"
        for label in trackers:
            totals.setdefault(label, [0.0, 0.0, 0])
            totals[label][0] += wall[label]
            totals[label][1] += cpu[label]
            totals[label][2] += count
            line += f"  {label} {count / wall[label]:.1f} fps ({count / cpu[label]:.1f} per CPU s)"
        print(line, flush=True)
    print("\n| tracker | fps (wall) | fps (per CPU second) | CPU ms per frame | CPU per frame ÷ taught's |")
    print("|---|---|---|---|---|")
    taught_cpu = totals["taught"][1] / totals["taught"][2]
    for label, (seconds, cpu_seconds, count) in totals.items():
        per = cpu_seconds / count
        print(
            f"| {label} | {count / seconds:.1f} | {count / cpu_seconds:.1f} | {1000 * per:.2f} | "
            f"{per / taught_cpu:.2f}x |"
        )
    resize, maps = (1000 * stages[name] / totals["taught"][2] for name in ("resize", "maps"))
    print(
        f"\ntaught tracker per frame: {1000 * taught_cpu:.2f} CPU ms = full-frame resize {resize:.2f} + maps "
        f"{maps:.2f} + the rest {1000 * taught_cpu - resize - maps:.2f}"
    )


def side_by_side(args, scratch: Path) -> None:
    """The taught tracker's frame in this checkout and in ``--reference``, alternating; the levers' speed."""
    sources = {args.reference: extract(args.reference, scratch), "current": checkout_root()}
    runs: dict[str, list[dict]] = {name: [] for name in sources}
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", "--models", str(scratch)]
    command += ["--videos", str(args.videos), "--sequences", *args.sequences]
    for _ in range(args.rounds):
        for name, source in sources.items():
            env = dict(os.environ, PYTHONPATH=str(source))
            extra = ["--levers"] if name == "current" else []
            done = subprocess.run([*command, *extra], env=env, cwd=scratch, capture_output=True, text=True)
            if done.returncode:
                raise SystemExit(f"{name}: the worker failed:\n{done.stderr}")
            runs[name].append(json.loads(done.stdout.splitlines()[-1]))

    def best_ms(name: str, sequence: str, lever: str) -> float:
        return min(1000 * run[sequence][lever]["cpu"] / run[sequence][lever]["frames"] for run in runs[name])

    exact = "default (exact)"
    print(f"\n{args.rounds} rounds, alternating; CPU ms per frame of the taught tracker (best round):\n")
    print(f"| sequence | frames | {args.reference} | this checkout | ratio | same positions, boxes, masks |")
    print("|---|---|---|---|---|---|")
    totals = {args.reference: 0.0, "current": 0.0}
    count = 0
    for sequence in args.sequences:
        frames = runs["current"][0][sequence][exact]["frames"]
        reference, current = best_ms(args.reference, sequence, exact), best_ms("current", sequence, exact)
        digests = {run[sequence][exact]["digest"] for name in sources for run in runs[name]}
        totals[args.reference] += reference * frames
        totals["current"] += current * frames
        count += frames
        same = "yes" if len(digests) == 1 else "NO"
        print(f"| {sequence} | {frames} | {reference:.2f} | {current:.2f} | {reference / current:.2f}x | {same} |")
    mean = {name: total / count for name, total in totals.items()}
    print(
        f"| all | {count} | {mean[args.reference]:.2f} | {mean['current']:.2f} | "
        f"{mean[args.reference] / mean['current']:.2f}x | |"
    )
    print("\nThe levers (this checkout, same rounds; the JPEG decode, outside the tracker's frame, beside it):\n")
    print("| lever | CPU ms per frame | decode ms per frame |\n|---|---|---|")
    for lever in LEVERS:
        ms = sum(best_ms("current", s, lever) * runs["current"][0][s][lever]["frames"] for s in args.sequences) / count
        decode = 1000 * min(np.mean([run[s][lever]["decode"] for s in args.sequences]) for run in runs["current"])
        print(f"| {lever} | {ms:.2f} | {decode:.2f} |")


def lever_scores(args, scratch: Path) -> None:
    """Each lever's tracking scores on every sequence beside the default's."""
    from brainprog.tracking.scoring import score_frame, summarize

    print("\nScores (frames 10 onwards, the model's default settings); Δ from the default:\n")
    print(f"| sequence | lever | {' | '.join(SCORES)} |\n|---|---|{'---|' * len(SCORES)}")
    changes: dict[str, list[list[float]]] = {}
    for name in args.sequences:
        frames = list(open_video(sequence_path(args.videos, name)))
        model = load_model(scratch / f"{name}.json")
        shape = frames[0].rgb.shape[:2]
        base = None
        for lever, options in LEVERS.items():
            options = dict(options)
            seen = frames
            if "reduction" in options:
                seen = reduced_frames(args.videos, name, frames, options.pop("reduction"))
                options["frame_size"] = (shape[1], shape[0])
            tracker = make_tracker("open", attention=Attention(model, **options))
            steps = track(tracker, seen, start_frame=10)
            summary = summarize([score_frame(step, frame.truth, shape) for frame, step in steps])
            values = [summary[key] if summary[key] is not None else float("nan") for key in SCORES]
            if base is None:
                base = values
                cells = [f"{v:.3f}" for v in values]
            else:
                changes.setdefault(lever, []).append([v - b for v, b in zip(values, base)])
                cells = [f"{v:.3f} ({v - b:+.3f})" for v, b in zip(values, base)]
            print(f"| {name} | {lever} | {' | '.join(cells)} |", flush=True)
    print("\nMean change from the default over the sequences (mean |change| in brackets):\n")
    print(f"| lever | {' | '.join(SCORES)} |\n|---|{'---|' * len(SCORES)}")
    for lever, rows in changes.items():
        rows = np.asarray(rows)
        cells = [f"{m:+.3f} ({a:.3f})" for m, a in zip(np.nanmean(rows, axis=0), np.nanmean(np.abs(rows), axis=0))]
        print(f"| {lever} | {' | '.join(cells)} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--videos", type=Path, default=Path(__file__).resolve().parents[2] / "shared/data/videos")
    parser.add_argument("--sequences", nargs="+", default=["blackswan", "car-shadow", "cows"])
    parser.add_argument("--reference", default=DEFAULT_REFERENCE)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--levers", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--models", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        return worker(args)
    cv2.setNumThreads(1)
    print(f"Machine: {machine()}; load {os.getloadavg()[0]:.1f} at the start\n")
    with tempfile.TemporaryDirectory(prefix="brainprog-tracker-fps-") as scratch:
        scratch = Path(scratch)
        opencv_table(args, scratch)
        side_by_side(args, scratch)
        lever_scores(args, scratch)
    print(f"\nload {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
