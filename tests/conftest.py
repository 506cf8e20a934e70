"""Shared fixtures: the shipped sample and, when present, ../shared/data."""

from pathlib import Path

import pytest

from brainprog import paths


@pytest.fixture(scope="session")
def sample_dir() -> Path:
    """``data/sample`` of the checkout (always present)."""
    return paths.sample_dir()


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data``; the test is skipped where it does not exist."""
    found = paths.shared_data_dir()
    if found is None:
        pytest.skip("../shared/data is not available")
    return found
