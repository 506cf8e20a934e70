"""Throughput of the closed-loop tracker on shared DAVIS sequences (854x480), one core.

    python benchmarks/tracking.py --quick            # one sequence; last line: fps=<value>
    python benchmarks/tracking.py [--program P] [--reacquire] [--field] [--sequences a b ...]

The program defaults to ``results/davis_frames/best.json`` if it exists, else
``results/horse_5fold_prior/best.json``, else the Itti-Koch baseline (``itti``). The time per frame
is split into the detector (the ADS) and the rest of the tracker (with ``--field``, the neural
field and the proto-object spread on its output are in the rest); decoding the JPEG frames is
timed apart and not counted in the tracker's fps. On a shared machine the tracker's CPU time per
frame is the steadier measure; ``cpu_fps`` (frames per CPU second of the tracker) is printed before
the last line.
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
from _common import machine  # noqa: E402

from brainprog.datasets.videos import open_video  # noqa: E402
from brainprog.paths import checkout_root, shared_data_dir  # noqa: E402
from brainprog.tracking.detectors import PROGRAM_RESOLUTION, resolve_detector  # noqa: E402
from brainprog.tracking.field import FieldDetector, FieldParams  # noqa: E402
from brainprog.tracking.registry import DEFAULT_KGAIN  # noqa: E402
from brainprog.tracking.scoring import evaluate  # noqa: E402
from brainprog.tracking.trackers import make_tracker  # noqa: E402

QUICK_SEQUENCE = "davis2016-blackswan"


def default_program() -> str:
    """The best checked-in program, or ``itti`` when there is none."""
    for candidate in ("davis_frames", "horse_5fold_prior"):
        path = checkout_root() / "results" / candidate / "best.json"
        if path.is_file():
            return str(path)
    return "itti"


class TimedDetector:
    """Forwards to a detector and adds up the time spent in it."""

    def __init__(self, detector):
        self.detector = detector
        self.seconds = 0.0
        self.calls = 0

    def detect(self, rgb):
        return self._timed(self.detector.detect, rgb)

    def detect_at_resolution(self, rgb):
        return self._timed(self.detector.detect_at_resolution, rgb)

    def _timed(self, method, rgb):
        begin = time.perf_counter()
        found = method(rgb)
        self.seconds += time.perf_counter() - begin
        self.calls += 1
        return found

    def __getattr__(self, name):
        return getattr(self.detector, name)


class TimedFrames:
    """Iterates a video source and adds up the time spent decoding frames."""

    def __init__(self, source):
        self.source = source
        self.size = source.size
        self.seconds = 0.0
        self.cpu_seconds = 0.0

    @property
    def skipped(self) -> int:
        return self.source.skipped

    def __iter__(self):
        frames = iter(self.source)
        while True:
            begin, begin_cpu = time.perf_counter(), time.process_time()
            frame = next(frames, None)
            self.seconds += time.perf_counter() - begin
            self.cpu_seconds += time.process_time() - begin_cpu
            if frame is None:
                return
            yield frame


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"only {QUICK_SEQUENCE}")
    parser.add_argument("--program", default=None, help="program file or 'itti' (default: best of results/, else itti)")
    parser.add_argument("--sequences", nargs="+", help="sequence folder names (default: all)")
    parser.add_argument("--reacquire", action="store_true", help="enable re-acquisition")
    parser.add_argument("--kgain", type=float, default=DEFAULT_KGAIN)
    parser.add_argument("--field", action="store_true", help="put the default neural field before the proto-object")
    parser.add_argument(
        "--native",
        dest="resolution",
        action="store_const",
        const=None,
        default=PROGRAM_RESOLUTION,
        help="run the detector on the full 854x480 frames instead of at the resolution the program was evolved at",
    )
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    shared = shared_data_dir()
    if shared is None:
        print("../shared/data not found: nothing to time", file=sys.stderr)
        return 1
    videos = shared / "videos"
    names = (
        [QUICK_SEQUENCE]
        if args.quick
        else args.sequences or sorted(p.name for p in videos.iterdir() if (p / "frames").is_dir())
    )
    program = args.program or default_program()
    print(
        f"# closed-loop tracker, program {program}, kGain {args.kgain}, reacquire "
        f"{args.reacquire}, field {args.field}, detector resolution {args.resolution}, "
        f"cv2 threads {cv2.getNumThreads()}"
    )
    print(f"# {machine()}")
    print(
        f"{'sequence':28s} {'frames':>6s} {'fps':>7s} {'ADS ms':>7s} {'rest ms':>7s} {'decode ms':>9s} {'prec@20':>7s}"
    )
    frames = seconds = cpu_seconds = 0.0
    for name in names:
        source = open_video(videos / name)
        detector = TimedDetector(resolve_detector(program, resolution=args.resolution))
        frame_detector = FieldDetector(detector, FieldParams()) if args.field else detector
        tracker = make_tracker(
            "closed", frame_detector, kgain=args.kgain, reacquire=args.reacquire, crop_detector=detector
        )
        timed = TimedFrames(source)
        begin_cpu = time.process_time()
        _, summary = evaluate(tracker, timed)
        cpu_seconds += time.process_time() - begin_cpu - timed.cpu_seconds
        n, spent = summary["frames"], summary["seconds"]
        frames += n
        seconds += spent
        precision = summary["precision_20px"]
        print(
            f"{name:28s} {n:6d} {n / spent:7.1f} {1000 * detector.seconds / n:7.1f} "
            f"{1000 * (spent - detector.seconds) / n:7.2f} {1000 * timed.seconds / n:9.1f} "
            f"{precision if precision is not None else float('nan'):7.3f}"
        )
    print(f"cpu_fps={frames / cpu_seconds:.1f}")
    print(f"fps={frames / seconds:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
