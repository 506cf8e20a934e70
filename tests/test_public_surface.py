"""Every module of brainprog declares its public surface (``__all__``), and the benchmarks use only it.

A subpackage's ``__init__`` lists its public modules; a module lists the names it offers. A benchmark
importing a name a module does not list is reaching into its inside: the test names the file, the
line and the name.
"""

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _module_names() -> list[str]:
    names = []
    for path in sorted((ROOT / "brainprog").rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    names += [
        f"brainprog.primitives.{p.stem}" for p in sorted((ROOT / "primitives").glob("*.py")) if p.stem != "__init__"
    ]
    return [*names, "brainprog.primitives"]


@pytest.mark.parametrize("name", _module_names())
def test_every_module_declares_its_public_names_and_has_them(name):
    if name in ("brainprog.__main__",):
        pytest.skip("runs the CLI when imported")
    module = importlib.import_module(name)
    public = getattr(module, "__all__", None)
    assert isinstance(public, (list, tuple)) and all(isinstance(n, str) for n in public), f"{name}: no __all__"
    assert len(set(public)) == len(public), f"{name}: __all__ names a name twice"
    missing = [n for n in public if not hasattr(module, n) and importlib.util.find_spec(f"{name}.{n}") is None]
    assert not missing, f"{name}: __all__ names {missing}, which it does not have"


def _benchmark_imports():
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("brainprog"):
                for alias in node.names:
                    yield f"{path.relative_to(ROOT)}:{node.lineno}", node.module, alias.name


def _public(module: str, name: str) -> bool:
    """``name`` is in ``module``'s ``__all__``, or is one of its public submodules."""
    if name in importlib.import_module(module).__all__:
        return True
    return not name.startswith("_") and importlib.util.find_spec(f"{module}.{name}") is not None


def test_the_benchmarks_import_only_public_names():
    private = [
        f"{where}: {name} is not in {module}.__all__"
        for where, module, name in _benchmark_imports()
        if not _public(module, name)
    ]
    assert not private, "\n".join(private)
