"""Where the project's shipped files live (computed on call, never at import)."""

from pathlib import Path


def project_root() -> Path:
    """The folder holding ``brainprog/``, ``data/`` and ``experiments/``."""
    return Path(__file__).resolve().parent.parent


def sample_dir() -> Path:
    """The small real sample shipped with the project (``data/sample``)."""
    return project_root() / "data" / "sample"


def experiments_dir() -> Path:
    """The folder of experiment configs (``experiments/``)."""
    return project_root() / "experiments"


def shared_data_dir() -> Path | None:
    """``../shared/data`` next to the project checkout, if it exists."""
    candidate = project_root().parent / "shared" / "data"
    return candidate if candidate.is_dir() else None
