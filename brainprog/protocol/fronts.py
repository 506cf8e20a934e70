"""A Pareto front on disk, the same for an experiment's run and a taught model: one writer, one reader.

Layout of a front written into a folder ``DIR``::

    DIR/front.csv               one row per member: its labels (a taught model's ``evolution``), member,
                                train_f, test_f, predicted_ms, nodes, program
    DIR/front/m{i}.{json,txt,py}   member i's program in its three forms (i: its row, two digits)

An experiment writes one front per two-objective run (``OUT/fold{f}/run{r}/``); a two-objective
``teach`` writes both its evolutions' fronts into its folder, labelled by ``evolution``.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

import pandas as pd

from brainprog.ads.saliency import StreamParams
from brainprog.errors import RunDirError
from brainprog.evolution.variation import size
from brainprog.programs.export import write_all_forms
from brainprog.programs.trees import Program
from brainprog.records import check_complete_csv
from brainprog.safety import read_text, write_atomic

__all__ = [
    "FRONT_COLUMNS",
    "FRONT_CSV",
    "FRONT_DIR",
    "FrontMember",
    "nondominated",
    "read_front_csv",
    "write_front",
    "FRONT_NUMBERS",
]

FRONT_DIR = "front"
"""The folder of a front's members, beside its table."""
FRONT_CSV = "front.csv"
"""A front's table."""
FRONT_COLUMNS = ("member", "train_f", "test_f", "predicted_ms", "nodes", "program")
"""The columns of every front table (after its label columns, if any)."""
FRONT_NUMBERS = ("member", "train_f", "predicted_ms", "nodes")
"""The columns that must hold a finite number in every row (``test_f`` too, but in final runs)."""


@dataclass(frozen=True)
class FrontMember:
    """One member of a Pareto front as it is written.

    Attributes
    ----------
    program : Program
        The member's program.
    params : StreamParams
        The stream it runs in (its evolved threshold set).
    train_f, test_f : float
        Its F on the training items and on the test items (None without a test set).
    predicted_ms : float
        Its milliseconds per frame as the cost model predicts them.
    labels : dict
        Leading columns naming the front it belongs to where one table holds several
        (``{"evolution": "bu"}``); empty for a table of one front.
    """

    program: Program
    params: StreamParams
    train_f: float
    test_f: float | None
    predicted_ms: float
    labels: dict = field(default_factory=dict)


def write_front(folder: Path, members: list[FrontMember], *, meta: dict) -> list[dict]:
    """Write ``members`` into ``folder`` (see the module docstring); return the table's rows.

    Parameters
    ----------
    folder : Path
        The existing folder the table and the ``front/`` folder go into.
    members : list of FrontMember
        In the order of the table (fastest first per front).
    meta : dict
        What every member's program file records besides its own row (experiment, fold, run,
        resolution ...).
    """
    target = Path(folder) / FRONT_DIR
    target.mkdir(exist_ok=True)
    rows = []
    for index, member in enumerate(members):
        stem = f"m{index:02d}"
        row = {**member.labels, "member": index, "train_f": member.train_f, "test_f": member.test_f}
        row |= {"predicted_ms": member.predicted_ms, "nodes": size(member.program)}
        row["program"] = f"{FRONT_DIR}/{stem}.json"
        recorded = {key: value for key, value in row.items() if key not in ("nodes", "program")}
        write_all_forms(target / stem, member.program, member.params, meta | recorded)
        rows.append(row)
    write_atomic(Path(folder) / FRONT_CSV, pd.DataFrame(rows).to_csv(index=False))
    return rows


def read_front_csv(path: Path, *, final: bool = False):
    """A front table as a DataFrame, refused in one line unless whole.

    Every row complete, a finite number in every score (no ``test_f`` in a final run), and each
    program a regular file of the front's own ``front/`` folder.

    Raises
    ------
    RunDirError
        The table is missing, truncated, lacks a column, or a row fails a check (its line named).
    """
    text = read_text(path, what="front table", error=RunDirError)
    check_complete_csv(text, path, what="front table", error=RunDirError)
    try:
        table = pd.read_csv(io.StringIO(text))
    except ValueError as exc:
        raise RunDirError(f"{path}: unreadable front table ({exc.__class__.__name__}: truncated or damaged)") from None
    missing = [c for c in FRONT_COLUMNS if c not in table.columns]
    if missing:
        raise RunDirError(f"{path}: front table without the column {missing[0]!r}")
    numbers = FRONT_NUMBERS if final else (*FRONT_NUMBERS, "test_f")
    for line, row in enumerate(table.to_dict("records"), start=2):
        for column in numbers:
            value = pd.to_numeric(row[column], errors="coerce")
            if not math.isfinite(value):
                raise RunDirError(f"{path}: line {line}: {column} is {row[column]!r}, not a finite number")
        _check_member_path(path, line, row["program"])
    return table


def _check_member_path(path: Path, line: int, program) -> None:
    """RunDirError unless ``program`` names a regular file ``front/NAME.json`` beside ``path`` (no link)."""
    parts = PurePosixPath(str(program)).parts
    plain = len(parts) == 2 and parts[0] == FRONT_DIR and parts[1].endswith(".json") and not parts[1].startswith(".")
    member = path.parent / str(program)
    if not plain or "\\" in str(program):
        raise RunDirError(
            f"{path}: line {line}: program {str(program)[:80]!r} is not a file of the run's {FRONT_DIR}/ folder"
        )
    if member.parent.is_symlink() or member.is_symlink() or not member.is_file():
        raise RunDirError(f"{path}: line {line}: {member} is not a regular file (missing, or a symbolic link)")


def nondominated(table, column: str):
    """The rows of a front table that no other row beats on both ``column`` (an F, higher is better)
    and ``predicted_ms`` (lower is better), fastest first."""
    ordered = table.sort_values(["predicted_ms", column], ascending=[True, False], kind="stable")
    keep, best = [], -1.0
    for index, value in zip(ordered.index, ordered[column]):
        if value > best:
            keep.append(index)
            best = value
    return ordered.loc[keep]
