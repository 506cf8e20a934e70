"""The floors: every module of brainprog imports only from its own layer or the layers below it.

Every import counts, at module level or inside a function (the CLI imports lazily), except those
under ``if TYPE_CHECKING:``. Modules of one layer may import each other, but two subpackages of one
layer never import each other both ways (directly or round a longer cycle). The one exception is
the lazy facade ``brainprog/__init__.py``, which imports the API on first use.
"""

import ast
from collections import defaultdict
from pathlib import Path

from brainprog import API

ROOT = Path(__file__).resolve().parents[2]

LAYERS = (
    ("errors", "allocator", "provenance", "geometry"),
    ("paths", "safety", "records", "metrics", "primitives"),
    ("ads", "datasets"),
    ("programs",),
    ("evolution", "tracking"),
    ("protocol",),
    ("reports",),
    ("api",),
    ("cli", "__main__"),
)
"""The layers, bottom first: each names the top-level modules and subpackages of ``brainprog`` in it."""
FACADE = "brainprog/__init__.py"

FLOOR = {unit: number for number, layer in enumerate(LAYERS, 1) for unit in layer}


def _modules() -> dict[str, tuple[str, ...]]:
    """Every module of the package: its path (relative to the checkout) -> its dotted name's parts."""
    found = {}
    for path in sorted((ROOT / "brainprog").rglob("*.py")):
        found[path.relative_to(ROOT).as_posix()] = (
            "brainprog",
            *path.relative_to(ROOT / "brainprog").with_suffix("").parts,
        )
    for path in sorted((ROOT / "primitives").glob("*.py")):  # installed as brainprog.primitives
        found[path.relative_to(ROOT).as_posix()] = ("brainprog", "primitives", path.stem)
    found.pop(FACADE)
    return found


def _unit(parts) -> str | None:
    """The top-level module or subpackage of a dotted name inside brainprog (None outside it)."""
    return parts[1] if len(parts) > 1 and parts[0] == "brainprog" else None


class _Imports(ast.NodeVisitor):
    """The brainprog units a module imports, with the line of each import, skipping TYPE_CHECKING blocks."""

    def __init__(self, parts: tuple[str, ...]):
        self.package = parts[:-1]  # the package a relative import starts from
        self.found: list[tuple[int, str, str]] = []  # (line, unit, what was imported)

    def visit_If(self, node: ast.If) -> None:
        test = node.test
        if (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
            isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
        ):
            for child in node.orelse:
                self.visit(child)
        else:
            self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self._add(node.lineno, tuple(alias.name.split(".")))

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        base = self.package[: len(self.package) - node.level + 1] if node.level else ()
        module = (*base, *(node.module.split(".") if node.module else ()))
        if module != ("brainprog",):
            self._add(node.lineno, module)
            return
        for alias in node.names:  # from brainprog import NAME: a unit, an API function, or the facade's own
            if alias.name in FLOOR:
                self._add(node.lineno, (*module, alias.name))
            elif alias.name in API:  # taken from brainprog.api through the facade
                self._add(node.lineno, (*module, "api"), f"brainprog.{alias.name}")

    def _add(self, line: int, module: tuple[str, ...], what: str | None = None) -> None:
        unit = _unit(module)
        if unit is not None:
            self.found.append((line, unit, what or ".".join(module)))


def _arrows() -> list[tuple[str, int, str, str, str]]:
    """Every import from one unit of brainprog into another: (path, line, from unit, to unit, what)."""
    arrows = []
    for path, parts in _modules().items():
        imports = _Imports(parts)
        imports.visit(ast.parse((ROOT / path).read_text(encoding="utf-8"), filename=path))
        source = _unit(parts)
        arrows += [(path, line, source, unit, what) for line, unit, what in imports.found if unit != source]
    return arrows


def _floor(unit: str) -> str:
    return f"{unit} (layer {FLOOR[unit]})"


def test_every_module_is_in_exactly_one_layer():
    units = [unit for layer in LAYERS for unit in layer]
    assert len(units) == len(set(units)), "a unit is named in two layers"
    present = {_unit(parts) for parts in _modules().values()}
    assert sorted(present - set(units)) == [], "modules in no layer: add them to LAYERS (and docs/reference/layout.md)"
    assert sorted(set(units) - present) == [], "LAYERS names modules that do not exist"


def test_no_module_imports_from_a_higher_layer():
    upward = [
        f"{path}:{line}: {_floor(source)} -> {_floor(target)} ({what})"
        for path, line, source, target, what in _arrows()
        if target in FLOOR and FLOOR[target] > FLOOR[source]
    ]
    assert not upward, "imports from a higher layer:\n" + "\n".join(upward)


def test_no_two_units_of_one_layer_import_each_other_round_a_cycle():
    edges = defaultdict(dict)  # unit -> {unit it imports: where, first seen}
    for path, line, source, target, _ in _arrows():
        if FLOOR.get(target) == FLOOR[source]:
            edges[source].setdefault(target, f"{path}:{line}")

    def path_back(start: str, goal: str, seen: set) -> list[str] | None:
        if start == goal:
            return [goal]
        seen.add(start)
        for following in sorted(edges[start]):
            if following not in seen and (rest := path_back(following, goal, seen)) is not None:
                return [start, *rest]
        return None

    cycles = set()
    for source in sorted(edges):
        for target in sorted(edges[source]):
            back = path_back(target, source, set())
            if back is not None and source == min(back):  # each cycle once, from its first unit
                cycle = [source, *back]
                cycles.add(" ; ".join(f"{a} -> {b} ({edges[a][b]})" for a, b in zip(cycle, cycle[1:])))
    assert not cycles, "import cycles within one layer:\n" + "\n".join(sorted(cycles))
