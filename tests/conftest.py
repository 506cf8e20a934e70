"""Shared fixtures: the shipped sample, ../shared/data when present, a run killed at a named point, and the
helpers of the hardening catalogue (tests/hardening/: the real CLI on real files)."""

import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from brainprog import paths
from brainprog.cli.main import main
from brainprog.evolution.engine import KILL_AFTER
from brainprog.primitives import TERMINALS


@pytest.fixture(scope="session")
def checked_in_results() -> set[str]:
    """The names of the folders under ``results/`` that git tracks — what is checked in, not what a
    ``make demo`` or a user's own run wrote beside them (every folder there outside a git checkout)."""
    results = paths.checkout_root() / "results"
    listed = subprocess.run(["git", "ls-files", "results"], cwd=results.parent, capture_output=True, text=True)
    if listed.returncode != 0:
        return {p.name for p in results.iterdir() if p.is_dir()}
    return {Path(name).parts[1] for name in listed.stdout.splitlines() if len(Path(name).parts) > 2}


@pytest.fixture(scope="session")
def sample_dir() -> Path:
    """The sample installed with the package (``brainprog/sample``, always present)."""
    return paths.sample_dir()


@pytest.fixture(scope="session")
def swan(sample_dir):
    """The shipped sample sequence (davis2016-blackswan, 25 frames with masks), opened."""
    from brainprog.datasets.videos import open_video

    return open_video(sample_dir / "davis2016-blackswan")


@pytest.fixture(scope="session")
def horse_committee(tmp_path_factory) -> Path:
    """A committee file: the five per-fold best runs of the checked-in results/horse_5fold_prior (each the
    program its fold hands on), the first weighted 2, rule mean, at their evaluation resolution 160x120."""
    from brainprog.programs.committee import Committee
    from brainprog.programs.files import load_program_file, save_committee_file
    from brainprog.protocol.results import ResultsFolder

    best = ResultsFolder(paths.checkout_root() / "results" / "horse_5fold_prior").best_per_fold()
    members = [load_program_file(record.program) for record in best.values()]
    committee = Committee(members, weights=(2.0, 1.0, 1.0, 1.0, 1.0), meta={"resolution": [160, 120]})
    return save_committee_file(tmp_path_factory.mktemp("committee") / "horse_committee.json", committee)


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


HORSES = ("horse001", "horse011", "horse023", "horse034", "horse046", "horse057", "horse067", "horse079", "horse090")


@pytest.fixture
def run_cli(capsys):
    """``run_cli(*argv)`` runs ``brainprog ARGV`` in this process: the exit code and the lines of standard error."""

    def run(*argv) -> tuple[int, list[str]]:
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse
            code = exc.code
        return code, capsys.readouterr().err.strip().splitlines()

    return run


def _expect_one_line(result: tuple[int, list[str]], *needles: str) -> str:
    code, lines = result
    assert code == 2, lines
    errors = [line for line in lines if "error:" in line]
    assert len(errors) == 1, lines
    if lines[0].startswith("brainprog: error:"):
        assert len(lines) == 1, lines
    for needle in needles:
        assert needle in errors[0], errors[0]
    return errors[0]


@pytest.fixture(scope="session")
def expect_one_line():
    """``expect_one_line(run_cli(...), *needles)``: exit 2 with one ``brainprog: error:`` line (argparse: its
    last line) holding every needle; returns that line."""
    return _expect_one_line


def _small_set(root: Path, stems=HORSES) -> Path:
    sample = paths.sample_dir() / "weizmann_horse"
    (root / "images").mkdir(parents=True)
    (root / "masks").mkdir()
    for stem in stems:
        shutil.copy(sample / "images" / f"{stem}.jpg", root / "images")
        shutil.copy(sample / "masks" / f"{stem}.png", root / "masks")
    return root


@pytest.fixture(scope="session")
def small_set():
    """``small_set(root, stems=HORSES)``: an image set of those shipped horses (real JPEGs, PNG masks) in ``root``."""
    return _small_set


def _tiny_config(path: Path, data: Path, **extra: str) -> Path:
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


@pytest.fixture(scope="session")
def tiny_config():
    """``tiny_config(path, data, top=, data=, protocol=, gp=)``: a seconds-long experiment on ``data`` written to
    ``path`` (64x48, 6 programs x 1 generation, 3 folds, one test fold); the keywords add lines to a section."""
    return _tiny_config


def _root_bypasses_permissions(path: Path) -> None:
    probe = path / ".probe"
    try:
        probe.write_text("x")
    except OSError:
        return
    probe.unlink()
    pytest.skip("running as root: a read-only folder is writable here")


@pytest.fixture(scope="session")
def root_bypasses_permissions():
    """``root_bypasses_permissions(folder)`` skips the test when a read-only ``folder`` is still writable (root)."""
    return _root_bypasses_permissions
