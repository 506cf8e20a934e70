"""Where brainprog's own files live: the sample installed with the package, and the checkout's folders.

Everything is computed on call, never at import. Relative paths given by a user resolve
against the working directory, or, in a config file, against the config file's folder.
"""

from __future__ import annotations

from pathlib import Path

from brainprog.errors import ConfigError

__all__ = [
    "SHARED",
    "package_dir",
    "sample_dir",
    "demo_config",
    "annotations_dir",
    "demo_box_file",
    "BUILTIN_PROGRAMS",
    "builtin_program",
    "checkout_root",
    "experiments_dir",
    "shared_data_dir",
    "expand_shared",
]

SHARED = "{shared}"
"""In a config's ``data.path``: the ``../shared/data`` folder next to a brainprog checkout."""


def package_dir() -> Path:
    """The installed ``brainprog`` package."""
    return Path(__file__).resolve().parent


def sample_dir() -> Path:
    """The small real sample installed with the package (``brainprog/sample``)."""
    return package_dir() / "sample"


def demo_config() -> Path:
    """The config of ``brainprog demo`` (next to the sample it reads)."""
    return sample_dir() / "demo.toml"


BUILTIN_PROGRAMS = {"table7": "table7_dinosaur.json"}
"""Program files installed with the package, by the name ``--program`` accepts:
``table7`` is papers/001 Table 7 (the toy-dinosaur tracker) as transcribed."""


def builtin_program(name: str) -> Path:
    """The file of a built-in program (see :data:`BUILTIN_PROGRAMS`)."""
    return sample_dir() / BUILTIN_PROGRAMS[name]


def annotations_dir() -> Path:
    """The annotations that define the protocols: the checkout's ``data/annotations/`` (installed with the
    package as ``brainprog/annotations``): split files of the folds, box files of videos."""
    root = checkout_root()
    return package_dir() / "annotations" if root is None else root / "data" / "annotations"


def demo_box_file() -> Path:
    """The box ``brainprog demo`` draws around the swan on frame 0 of the sample sequence."""
    return annotations_dir() / "boxes" / "blackswan.csv"


def checkout_root() -> Path | None:
    """The brainprog checkout the package runs from (the folder with ``pyproject.toml``), or None."""
    root = package_dir().parent
    return root if (root / "pyproject.toml").is_file() and (root / "experiments").is_dir() else None


def experiments_dir() -> Path | None:
    """The checkout's folder of experiment configs (``experiments/``), or None outside a checkout."""
    root = checkout_root()
    return None if root is None else root / "experiments"


def shared_data_dir() -> Path | None:
    """``../shared/data`` next to the checkout, if there is a checkout and that folder exists."""
    root = checkout_root()
    candidate = None if root is None else root.parent / "shared" / "data"
    return candidate if candidate is not None and candidate.is_dir() else None


def expand_shared(path: str) -> Path:
    """``path`` with ``{shared}`` expanded; a clear error where there is no ``../shared/data``."""
    if SHARED not in path:
        return Path(path)
    shared = shared_data_dir()
    if shared is None:
        where = "outside a brainprog checkout" if checkout_root() is None else f"next to {checkout_root()}"
        raise ConfigError(
            f"data.path {path!r}: {SHARED} means ../shared/data next to a brainprog checkout, "
            f"and there is none {where}; give the data's folder instead"
        )
    return Path(path.replace(SHARED, str(shared)))
