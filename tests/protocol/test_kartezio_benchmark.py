"""benchmarks/kartezio.py: it skips with one line when Kartezio's environment cannot be built, and
(opt-in, slow: it builds or reuses that environment) measures Kartezio's evaluations per second."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from brainprog.paths import checkout_root

SCRIPT = checkout_root() / "benchmarks" / "kartezio.py"


def run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *argv], capture_output=True, text=True, timeout=900)


def test_skips_with_one_line_when_the_environment_cannot_be_built(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    done = run("--venv", str(blocker / "venv"), "--out", str(tmp_path / "out"))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1].startswith("kartezio benchmark skipped: ")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_measures_kartezios_uncached_evaluations_per_second(shared_data, tmp_path):
    done = run("--evals-per-second", "--resolution", "160x120", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    last = done.stdout.strip().splitlines()[-1]
    assert re.fullmatch(r"kartezio_evals_per_s=\d+\.\d", last) and float(last.split("=")[1]) > 0
