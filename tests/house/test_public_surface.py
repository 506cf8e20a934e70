"""Every module of brainprog declares its public surface (``__all__``), and the benchmarks use only it.

A subpackage's ``__init__`` lists its public modules; a module lists the names it offers. A benchmark
importing a name a module does not list is reaching into its inside: the test names the file, the
line and the name.
"""

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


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
    if not hasattr(module, "__path__"):  # a module: every name it defines without a leading _ is listed
        unlisted = [n for n in _defined(module.__file__) if n not in public]
        assert not unlisted, f"{name}: defines {unlisted} without listing them in __all__ (or name them _private)"


def _defined(path: str) -> list[str]:
    """The names a module's own top-level statements define (functions, classes, assignments), public ones."""
    names = []
    for node in ast.parse(Path(path).read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.append(node.name)
        elif isinstance(node, ast.Assign):
            names += [t.id for t in node.targets if isinstance(t, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.append(node.target.id)
    return [n for n in dict.fromkeys(names) if not n.startswith("_")]


@pytest.mark.parametrize(
    "package", sorted(p.parent for p in (ROOT / "brainprog").glob("*/__init__.py")), ids=lambda p: p.name
)
def test_a_subpackage_lists_every_public_module(package):
    modules = {p.stem for p in package.glob("*.py") if not p.stem.startswith("_")}
    modules |= {p.name for p in package.iterdir() if (p / "__init__.py").is_file()}
    public = set(importlib.import_module(f"brainprog.{package.name}").__all__)
    assert modules <= public, f"brainprog.{package.name}.__all__ lacks {sorted(modules - public)}"


def _benchmark_imports():
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("brainprog"):
                for alias in node.names:
                    yield f"{path.relative_to(ROOT)}:{node.lineno}", node.module, alias.name


def _public(module: str, name: str) -> bool:
    """``name`` is in ``module``'s ``__all__``, or is one of its public submodules."""
    imported = importlib.import_module(module)
    if name in imported.__all__:
        return True
    package = hasattr(imported, "__path__")
    return package and not name.startswith("_") and importlib.util.find_spec(f"{module}.{name}") is not None


def test_the_benchmarks_import_only_public_names():
    private = [
        f"{where}: {name} is not in {module}.__all__"
        for where, module, name in _benchmark_imports()
        if not _public(module, name)
    ]
    assert not private, "\n".join(private)
