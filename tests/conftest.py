"""Shared fixtures: the shipped sample and, when present, ../shared/data."""

from pathlib import Path

import pytest

from brainprog import paths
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
