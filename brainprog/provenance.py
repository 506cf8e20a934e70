"""What a results folder records about how it was made: package versions, the source commit, the processor."""

from __future__ import annotations

import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["PACKAGES", "processor_name", "versions", "source_commit"]

PACKAGES = (
    "numpy",
    "opencv-contrib-python-headless",
    "scikit-image",
    "scikit-learn",
    "scipy",
    "deap",
    "loky",
    "pandas",
    "matplotlib",
)


def processor_name() -> str | None:
    """The processor's model name from ``/proc/cpuinfo``, or None where there is none."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def versions() -> dict:
    """Versions of Python, brainprog and its main dependencies."""
    found = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in ("brainprog",) + PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = None
    return found


def source_commit() -> str | None:
    """The git commit of the running brainprog checkout ('+dirty' if modified), or None."""
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+dirty" if dirty else "")
