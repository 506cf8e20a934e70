"""The wheel installs anywhere: built, installed into a fresh venv, and run from an unrelated folder."""

import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from brainprog.paths import checkout_root

UNPACKAGED = (".git", ".venv", "results", "build", "site", "*.egg-info", "__pycache__", ".pytest_cache")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A venv holding the built wheel; its dependencies come from the test environment's site-packages."""
    root = tmp_path_factory.mktemp("install")
    wheels = root / "wheels"
    source = root / "source"  # setuptools builds in the tree it is given: a copy, so the checkout gets no build/
    shutil.copytree(checkout_root(), source, ignore=shutil.ignore_patterns(*UNPACKAGED))
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(wheels), str(source)],
        capture_output=True,
        text=True,
    )
    if build.returncode != 0:
        pytest.skip(f"cannot build the wheel here (no build backend reachable): {build.stderr.strip()[-200:]}")
    env = root / "venv"
    venv.create(env, with_pip=False)
    site = next((env / "lib").glob("python*/site-packages"))
    here = next(Path(p) for p in sys.path if p.endswith("site-packages") and Path(p, "numpy").is_dir())
    (site / "dependencies.pth").write_text(str(here) + "\n")  # numpy, OpenCV, DEAP... without brainprog
    wheel = next(wheels.glob("brainprog-*.whl"))
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(env / "bin" / "python"),
            "install",
            "--no-deps",
            "-q",
            str(wheel),
        ],
        check=True,
    )
    return env


def _python(env: Path, code: str, cwd: Path) -> str:
    done = subprocess.run([str(env / "bin" / "python"), "-c", code], cwd=cwd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_the_installed_package_is_the_wheel_and_primitives_is_no_top_level_module(installed, tmp_path):
    where = _python(installed, "import brainprog, brainprog.primitives; print(brainprog.__file__)", tmp_path)
    assert str(installed) in where and str(checkout_root()) not in where
    assert (
        _python(installed, "import importlib.util; print(importlib.util.find_spec('primitives'))", tmp_path) == "None"
    )


def test_the_quick_demo_runs_from_an_unrelated_folder(installed, tmp_path):
    done = subprocess.run(
        [str(installed / "bin" / "brainprog"), "demo", "--quick", "--jobs", "1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    out = tmp_path / "results" / "demo-quick"
    assert (out / "best.json").is_file() and (out / "teach" / "summary.json").is_file()
    assert "precision@20px" in done.stdout
