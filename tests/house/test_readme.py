"""The Python API example of the docs' overview page runs as written, and the tree is ruff-clean."""

import os
import re
import shutil
import subprocess
import sys

import pytest

from brainprog.paths import checkout_root

OVERVIEW = checkout_root() / "docs" / "reference" / "overview.md"


def test_the_python_api_example_runs(tmp_path, monkeypatch, capsys):
    text = OVERVIEW.read_text()
    section = text[text.index("## Python API") :]
    code = re.search(r"```python\n(.*?)```", section, flags=re.S).group(1)
    shutil.copytree(checkout_root() / "brainprog" / "sample", tmp_path / "brainprog" / "sample")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, str(OVERVIEW), "exec"), {})
    printed = capsys.readouterr().out
    assert "Itti-Koch on the sample: mean F" in printed and "precision@20px" in printed
    assert (tmp_path / "results" / "notebook" / "best_module.py").is_file()


@pytest.mark.skipif(shutil.which("ruff", path=os.path.dirname(sys.executable)) is None, reason="ruff not installed")
def test_the_tree_is_ruff_clean():
    ruff = shutil.which("ruff", path=os.path.dirname(sys.executable))
    for command in ([ruff, "check", "."], [ruff, "format", "--check", "."]):
        done = subprocess.run(command, cwd=checkout_root(), capture_output=True, text=True)
        assert done.returncode == 0, done.stdout[-3000:]
