"""Shared fixtures: the shipped sample, ../shared/data when present, and a run killed at a named point."""

import os
import signal
import subprocess
from pathlib import Path

import pytest

from brainprog import paths
from brainprog.evolution.engine import KILL_AFTER
from brainprog.primitives import TERMINALS


@pytest.fixture(scope="session")
def sample_dir() -> Path:
    """The sample installed with the package (``brainprog/sample``, always present)."""
    return paths.sample_dir()


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data``; the test is skipped where it does not exist."""
    found = paths.shared_data_dir()
    if found is None:
        pytest.skip("../shared/data is not available")
    return found


def eager_efi_terminals(maps: dict) -> dict:
    """Every EFI terminal computed eagerly from the conspicuity maps (the naive reference)."""
    found = dict(maps)
    for terminal in TERMINALS.values():
        if terminal.base in maps and terminal.derivative is not None:
            found[terminal.name] = terminal.derive(maps[terminal.base])
    return found


@pytest.fixture(scope="session")
def efi_terminals():
    """:func:`eager_efi_terminals`, for tests that compare against a straight-line reference."""
    return eager_efi_terminals


@pytest.fixture
def run_killed():
    """Run a command with ``BRAINPROG_TEST_KILL_AFTER="checkpoint:N"``; it must die of SIGKILL right there.

    Call as ``run_killed(argv, checkpoints=N)``: the same on an idle and on a loaded machine.
    """

    def run(argv, *, checkpoints: int) -> None:
        env = os.environ | {KILL_AFTER: f"checkpoint:{checkpoints}"}
        done = subprocess.run(argv, env=env, capture_output=True, text=True)
        assert done.returncode == -signal.SIGKILL, done.stderr

    return run
