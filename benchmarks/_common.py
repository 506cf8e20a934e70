"""Shared helpers of the benchmark scripts: timing, machine description, earlier trees and runs from them."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tarfile
import time
from datetime import date
from io import BytesIO
from pathlib import Path

from brainprog.paths import checkout_root
from brainprog.provenance import processor_name


def best_time(fn, *, repeat: int = 5, number: int = 1) -> float:
    """Best-of-``repeat`` seconds per call of ``fn`` (each repeat runs it ``number`` times)."""
    best = float("inf")
    for _ in range(repeat):
        started = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - started) / number)
    return best


def cpu_ms_per_item(fn, items, *, repeat: int = 3) -> float:
    """Best-of-``repeat`` CPU milliseconds per item of ``fn(item)`` over ``items``."""
    best = float("inf")
    for _ in range(repeat):
        started = time.process_time()
        for item in items:
            fn(item)
        best = min(best, (time.process_time() - started) * 1000.0 / len(items))
    return best


def machine() -> str:
    """One line describing where and when the benchmark ran."""
    cpu = processor_name() or platform.processor() or platform.machine()
    return (
        f"{date.today().isoformat()}, {cpu}, {len(os.sched_getaffinity(0))} cores, Python {platform.python_version()}"
    )


def extract(commit: str, into: Path) -> Path:
    """The tree of ``commit`` written under ``into``; returns its root."""
    archive = subprocess.run(
        ["git", "-C", str(checkout_root()), "archive", commit], check=True, capture_output=True
    ).stdout
    root = into / commit
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(root, filter="data")
    # A checkout whose primitives install as brainprog.primitives needs that name on the path too.
    if (root / "primitives").is_dir() and not (root / "brainprog" / "primitives").exists():
        if "brainprog.primitives" in (root / "pyproject.toml").read_text():
            (root / "brainprog" / "primitives").symlink_to(root / "primitives")
    return root


def run_from_tree(source: Path, code: str, args: list[str], *, cwd: Path, **env: str) -> dict:
    """The JSON last line that the Python ``code`` prints, run with ``args`` in a subprocess with the tree at
    ``source`` on ``PYTHONPATH`` (and ``env`` added); exits with its standard error's tail if it fails."""
    done = subprocess.run(
        [sys.executable, "-c", code, *args],
        env=dict(os.environ, PYTHONPATH=str(source), **env),
        cwd=cwd,
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        sys.exit(f"{source}: the run failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])
