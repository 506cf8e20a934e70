"""Wall and CPU time of whole commands — ``teach`` and ``track --model`` as a user types them — with
this checkout against an earlier commit, side by side.

    python benchmarks/commands.py                          # against 2e754c1, 2 repeats
    python benchmarks/commands.py --reference 2e754c1 --repeats 3 --sequence davis2016-cows

Three commands, each run from both trees in turn (alternating, so both see the same load), each
in a fresh folder, with this checkout's Python environment:

* ``teach --video SEQ --frames 0-9 --generations G --seed 0`` (annotated video and references
  included): its scores must be the same from both trees, bit for bit;
* ``teach`` with its default 10 s budget (how long a user waits; the model differs run to run);
* ``track --model M --video SHORT`` (M taught once by this checkout, SHORT a 50-frame sequence):
  the same scores from both.

It also times VP8 on the sequence's frames at its width, at 640 and at the width the annotated video
is written at now, with the encoded video's PSNR against the frames it was given and its size.
``--only`` runs some of the commands. The last lines are ``<command>_speedup=<reference wall / current
wall>``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
from _common import extract, machine

from brainprog.datasets.videos import open_video
from brainprog.paths import shared_data_dir
from brainprog.tracking.rendering import VIDEO_WIDTH, browser_codec

DEFAULT_REFERENCE = "2e754c1"
"""main before the third round of speed work on whole commands."""

SCORES = ("otb_precision_20px", "otb_success_auc", "davis_j", "davis_f", "inside_rate", "centroid_precision_20px")


def run(source: Path | None, arguments: list[str], out: Path) -> dict:
    """``brainprog ARGUMENTS --out OUT`` from ``source`` (None: this checkout): wall and CPU seconds."""
    env = dict(os.environ) if source is None else dict(os.environ, PYTHONPATH=str(source))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    # cwd: ``python -m`` puts the working directory first on the path, which would import this checkout
    subprocess.run(
        [sys.executable, "-m", "brainprog", *arguments, "--out", str(out)],
        check=True,
        env=env,
        cwd=out.parent,
        capture_output=True,
    )
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"wall": wall, "cpu": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), "out": out}


def scores(out: Path) -> dict:
    """The headline scores of a tracking folder and of its references."""
    found = {"taught": {key: json.loads((out / "summary.json").read_text())[key] for key in SCORES}}
    references = out / "references.json"
    if references.exists():
        for label, summary in json.loads(references.read_text()).items():
            found[label] = {key: summary[key] for key in SCORES}
    return found


def vp8(sequence: Path, width: int, frames: int = 20) -> dict:
    """VP8 on the first ``frames`` frames of ``sequence`` scaled to ``width``: CPU ms per frame of the
    encoding thread, mean PSNR (dB) of the decoded video against the frames given, KiB per frame."""
    images = [cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR) for frame, _ in zip(open_video(sequence), range(frames))]
    height = round(images[0].shape[0] * width / images[0].shape[1] / 2) * 2
    images = [cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA) for image in images]
    fourcc, suffix, _ = browser_codec()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"v{suffix}"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 10.0, (width, height))
        started = time.thread_time()
        for image in images:
            writer.write(image)
        writer.release()
        ms = (time.thread_time() - started) / len(images) * 1000
        capture = cv2.VideoCapture(str(path))
        psnr = [cv2.PSNR(image, capture.read()[1]) for image in images]
        return {"ms": ms, "psnr": sum(psnr) / len(psnr), "kib": path.stat().st_size / 1024 / len(images)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", default=DEFAULT_REFERENCE, help="commit to compare with")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--sequence", default="davis2016-cows", help="the sequence teach runs on")
    parser.add_argument("--short", default="davis2016-blackswan", help="the 50-frame sequence track runs on")
    parser.add_argument("--generations", type=int, default=60)
    parser.add_argument(
        "--only", nargs="+", choices=("teach_generations", "teach_budget", "track_model"), help="run only these"
    )
    args = parser.parse_args()

    videos = shared_data_dir() / "videos"
    sequence, short = videos / args.sequence, videos / args.short
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="brainprog-commands-") as scratch:
        scratch = Path(scratch)
        sources = {args.reference: extract(args.reference, scratch), "current": None}
        model = scratch / "model"
        run(None, ["teach", "--video", str(sequence), "--frames", "0-9", "--generations", "20", "--seed", "1"], model)
        teach = ["teach", "--video", str(sequence), "--frames", "0-9", "--seed", "0"]
        commands = {
            "teach_generations": [*teach, "--generations", str(args.generations)],
            "teach_budget": teach,
            "track_model": ["track", "--model", str(model), "--video", str(short)],
        }
        commands = {name: arguments for name, arguments in commands.items() if name in (args.only or commands)}
        print(f"teach on {args.sequence} ({len(open_video(sequence))} frames), track on {args.short}")
        print("\n| repeat | command | code | wall s | CPU s |\n|---|---|---|---|---|")
        results = {(command, name): [] for command in commands for name in sources}
        for repeat in range(args.repeats):
            for command, arguments in commands.items():
                for name, source in sources.items():
                    result = run(source, arguments, scratch / f"{command}-{name}-{repeat}")
                    results[command, name].append(result)
                    print(f"| {repeat} | {command} | {name} | {result['wall']:.1f} | {result['cpu']:.1f} |", flush=True)
        print()
        for command in {"teach_generations", "track_model"} & set(commands):
            same = scores(results[command, args.reference][0]["out"]) == scores(results[command, "current"][0]["out"])
            print(f"{command}: the same scores from both: {'yes' if same else 'NO'}")
        widths = dict.fromkeys((open_video(short).size[0], 640, VIDEO_WIDTH))
        encoded = {width: vp8(short, width) for width in widths}
        for width, found in encoded.items():
            ratio = found["ms"] / encoded[VIDEO_WIDTH]["ms"]
            print(
                f"VP8 at {width} wide: {found['ms']:.1f} CPU ms a frame ({ratio:.2f}x {VIDEO_WIDTH}'s), "
                f"PSNR {found['psnr']:.2f} dB, {found['kib']:.1f} KiB a frame"
            )
        print(f"load average at end {os.getloadavg()[0]:.1f}")
        for command in commands:
            best = {name: min(r["wall"] for r in results[command, name]) for name in sources}
            cpu = {name: min(r["cpu"] for r in results[command, name]) for name in sources}
            print(f"{command}: best wall {best['current']:.1f} s (reference {best[args.reference]:.1f} s)")
            print(f"{command}_cpu_ratio={cpu[args.reference] / cpu['current']:.2f}")
            print(f"{command}_speedup={best[args.reference] / best['current']:.2f}")


if __name__ == "__main__":
    main()
