"""End-to-end latency and dropped frames of ``brainprog track --source`` at 30 fps on 854x480.

    python benchmarks/live_stream.py [--sequence NAME] [--fps 30] [--repeat 3] [--out FILE.json]

A DAVIS sequence of ``../shared/data`` (default davis2016-cows, 104 frames of 854x480) is written as
an MJPEG AVI at ``--fps`` and played in real time by ``brainprog track --source`` in a subprocess,
as a camera would deliver it. This script reads the JSON lines as they come and measures, per
processed frame, the **end-to-end latency**: from the frame's capture (its ``captured`` time, taken
when the reader thread got it) to the moment its line was read here, through the pipe. It also
records the tracker's own latency (``latency_ms``: capture to result, in the process), its step alone
(``step_ms``) and the frames dropped (those that arrived while the previous one was processed).
Three trackers: the taught model checked in for that sequence (``results/pareto_teach/cows_so``, an
ensemble at 214x120), the handed-on horse program (``results/horse_5fold/best.json``, open loop at
160x120) and table7 at the full 854x480 (open loop). Each runs ``--repeat`` times; the latencies are pooled.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import machine  # noqa: E402
from brainprog import paths  # noqa: E402

TRACKERS = {
    "taught model (cows_so)": ["--model", str(ROOT / "results" / "pareto_teach" / "cows_so")],
    "horse_5fold best, open": ["--program", str(ROOT / "results" / "horse_5fold" / "best.json"), "--tracker", "open"],
    "table7 at 854x480, open": ["--program", "table7", "--tracker", "open"],
}


def write_video(frames: Path, path: Path, fps: float) -> int:
    """The JPEGs of ``frames`` as an MJPEG AVI at ``fps``; the number of frames."""
    jpegs = sorted(frames.glob("*.jpg"))
    first = cv2.imread(str(jpegs[0]))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (first.shape[1], first.shape[0]))
    for jpeg in jpegs:
        writer.write(cv2.imread(str(jpeg)))
    writer.release()
    return len(jpegs)


def one_run(argv: list[str], video: Path, summary: Path) -> tuple[list[float], list[float], list[float], dict]:
    """Run the tracker on ``video``: end-to-end and in-process latencies, step times (ms), and the summary."""
    command = [sys.executable, "-m", "brainprog", "track", *argv, "--source", str(video), "--json", str(summary)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)
    end_to_end, in_process, steps = [], [], []
    for line in process.stdout:
        received = time.time()
        step = json.loads(line)
        end_to_end.append(1e3 * (received - step["captured"]))
        in_process.append(step["latency_ms"])
        steps.append(step["step_ms"])
    error = process.stderr.read()
    if process.wait() != 0:
        raise RuntimeError(f"{' '.join(command)} failed: {error}")
    return end_to_end, in_process, steps, json.loads(summary.read_text())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequence", default="davis2016-cows", help="a sequence of ../shared/data/videos")
    parser.add_argument("--fps", type=float, default=30.0, help="the video's frame rate (default 30)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per tracker (default 3)")
    parser.add_argument("--out", type=Path, help="also write the numbers as JSON")
    args = parser.parse_args()
    shared = paths.shared_data_dir()
    if shared is None:
        parser.error("../shared/data is not available")
    load_before = os.getloadavg()
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / f"{args.sequence}.avi"
        count = write_video(shared / "videos" / args.sequence / "frames", video, args.fps)
        size = "x".join(str(int(v)) for v in cv2.VideoCapture(str(video)).read()[1].shape[1::-1])
        for label, argv in TRACKERS.items():
            end_to_end, in_process, steps, read, dropped, processed = [], [], [], 0, 0, 0
            for run in range(args.repeat):
                e2e, inside, step, summary = one_run(argv, video, Path(tmp) / f"summary{run}.json")
                end_to_end += e2e
                in_process += inside
                steps += step
                read, dropped, processed = read + summary["read"], dropped + summary["dropped"], processed + len(e2e)
            results[label] = {
                "end_to_end_ms": {"median": float(np.median(end_to_end)), "p95": float(np.percentile(end_to_end, 95))},
                "in_process_ms": {"median": float(np.median(in_process)), "p95": float(np.percentile(in_process, 95))},
                "step_ms": {"median": float(np.median(steps)), "p95": float(np.percentile(steps, 95))},
                "read": read,
                "processed": processed,
                "dropped": dropped,
            }
    load_after = os.getloadavg()
    print(f"{machine()}; {args.sequence}, {count} frames of {size} played at {args.fps:g} fps, {args.repeat} runs each")
    print(f"load average {load_before[0]:.1f} before, {load_after[0]:.1f} after")
    print()
    print(
        "| tracker | capture → JSON line read (ms): median, p95 | capture → result in the process (ms): median, p95 "
        "| tracker's step (ms): median, p95 | frames processed / read | dropped |"
    )
    print("|---|---|---|---|---|---|")
    for label, r in results.items():
        e2e, inside, step = r["end_to_end_ms"], r["in_process_ms"], r["step_ms"]
        print(
            f"| {label} | {e2e['median']:.1f}, {e2e['p95']:.1f} | {inside['median']:.1f}, {inside['p95']:.1f} "
            f"| {step['median']:.1f}, {step['p95']:.1f} "
            f"| {r['processed']} / {r['read']} | {r['dropped']} ({r['dropped'] / r['read']:.1%}) |"
        )
    if args.out:
        args.out.write_text(json.dumps({"machine": machine(), "load": [load_before, load_after], **results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
