"""Shared helpers of the benchmark scripts: timing and machine description."""

from __future__ import annotations

import os
import platform
import time
from datetime import date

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


def machine() -> str:
    """One line describing where and when the benchmark ran."""
    cpu = processor_name() or platform.processor() or platform.machine()
    return (
        f"{date.today().isoformat()}, {cpu}, {len(os.sched_getaffinity(0))} cores, Python {platform.python_version()}"
    )
