"""Helpers of the hardening catalogue (tests/test_hardening_*.py): the real CLI on real files."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from brainprog import paths
from brainprog.cli.main import main

HORSES = ("horse001", "horse011", "horse023", "horse034", "horse046", "horse057", "horse067", "horse079", "horse090")


def run_cli(capsys, *argv) -> tuple[int, list[str]]:
    """Run ``brainprog ARGV`` in this process; return the exit code and the lines of standard error."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err.strip().splitlines()


def expect_one_line(result: tuple[int, list[str]], *needles: str) -> str:
    """Exit 2 with one ``brainprog: error:`` line (argparse: its last line) holding every needle."""
    code, lines = result
    assert code == 2, lines
    errors = [line for line in lines if "error:" in line]
    assert len(errors) == 1, lines
    if lines[0].startswith("brainprog: error:"):
        assert len(lines) == 1, lines
    for needle in needles:
        assert needle in errors[0], errors[0]
    return errors[0]


def small_set(root: Path, stems=HORSES) -> Path:
    """An image set of the shipped horses ``stems`` (real JPEGs and PNG masks) in ``root``."""
    sample = paths.sample_dir() / "weizmann_horse"
    (root / "images").mkdir(parents=True)
    (root / "masks").mkdir()
    for stem in stems:
        shutil.copy(sample / "images" / f"{stem}.jpg", root / "images")
        shutil.copy(sample / "masks" / f"{stem}.png", root / "masks")
    return root


def tiny_config(path: Path, data: Path, **extra: str) -> Path:
    """A seconds-long experiment: 64x48, 6 programs x 1 generation, 3 folds, one test fold."""
    sections = {
        "top": f'name = "tiny"\nseed = 1\n{extra.pop("top", "")}',
        "data": f'path = "{data}"\nresolution = [64, 48]\nfolds = 3\n{extra.pop("data", "")}',
        "protocol": f"runs_per_fold = 1\ntest_folds = [0]\n{extra.pop('protocol', '')}",
        "gp": f"population = 6\ngenerations = 1\n{extra.pop('gp', '')}",
    }
    assert not extra, extra
    text = sections.pop("top") + "".join(f"\n[{name}]\n{body}" for name, body in sections.items())
    path.write_text(text)
    return path


def root_bypasses_permissions(path: Path) -> None:
    """Skip when the test runs as a user (root) whom a read-only mode does not stop."""
    probe = path / ".probe"
    try:
        probe.write_text("x")
    except OSError:
        return
    probe.unlink()
    pytest.skip("running as root: a read-only folder is writable here")
