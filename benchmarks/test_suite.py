"""The default test run's wall time: one process against pytest-xdist, at the load there is or beside burners.

    python benchmarks/test_suite.py [--modes serial xdist] [--repeats N] [--burners K] [--logs DIR] [PATH ...]

Each repeat runs every mode once, one after the other (serial: ``pytest -q -n 0``; xdist: ``pytest -q
-n 2 --dist loadfile``, what ``make test`` runs), from the checkout, with ``slow`` excluded as by default;
``PATH ...`` (test files or folders) runs only those.
``--burners K`` starts K CPU-bound processes (``python3 -c "while True: pass"``) before the first run and
kills them after the last. Per run: the mode, the 1-minute load average at its start and end, pytest's
last line and the wall seconds, as a Markdown table row; each run's output goes to ``DIR/RUN-MODE.log``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine

from brainprog.paths import checkout_root

MODES = {"serial": ["-n", "0"], "xdist": ["-n", "2", "--dist", "loadfile"]}


def _load() -> float:
    return os.getloadavg()[0]


def run_suite(mode: str, log: Path, paths: list[str]) -> tuple[float, str, int]:
    """Wall seconds, pytest's last line and its exit code for one default run in ``mode`` (of ``paths``)."""
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *MODES[mode], *paths]
    started = time.perf_counter()
    with log.open("w") as out:
        done = subprocess.run(command, cwd=checkout_root(), stdout=out, stderr=subprocess.STDOUT)
    seconds = time.perf_counter() - started
    lines = [line for line in log.read_text().splitlines() if line.strip()]
    return seconds, (lines[-1].strip("= ") if lines else "(no output)"), done.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", nargs="+", choices=sorted(MODES), default=["serial", "xdist"])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--burners", type=int, default=0)
    parser.add_argument("paths", nargs="*", help="test files or folders (default: the whole suite)")
    parser.add_argument("--logs", type=Path, default=None, help="each run's output (default: a temporary folder)")
    args = parser.parse_args()
    logs = args.logs or Path(tempfile.mkdtemp(prefix="test-suite-"))
    logs.mkdir(parents=True, exist_ok=True)
    tests = " ".join(args.paths) or "the whole suite"
    print(f"{machine()}; {args.burners} burners; {tests}; logs in {logs}", flush=True)
    print("| run | mode | load (start → end) | result | exit | wall s |\n|---|---|---|---|---|---|", flush=True)
    burners = [subprocess.Popen(["python3", "-c", "while True: pass"]) for _ in range(args.burners)]
    try:
        for repeat in range(1, args.repeats + 1):
            for mode in args.modes:
                before = _load()
                seconds, last, code = run_suite(mode, logs / f"{repeat}-{mode}.log", args.paths)
                row = f"| {repeat} | {mode} | {before:.1f} → {_load():.1f} | {last} | {code} | {seconds:.0f} |"
                print(row, flush=True)
    finally:
        for burner in burners:
            burner.kill()
            burner.wait()


if __name__ == "__main__":
    main()
