"""Program files on disk: read by suffix (``.txt`` text form, else JSON), written atomically.

A file holds a single program or a committee (:mod:`brainprog.programs.committee`); which one is
decided here, by the JSON ``format`` or the text form's first line, and nowhere else. Any problem
reading a file is a :class:`~brainprog.errors.ProgramError` whose message is one line naming the
file and the problem; a program file is never executed.
"""

from __future__ import annotations

import json
from pathlib import Path

from brainprog.ads.saliency import StreamParams
from brainprog.errors import ProgramError
from brainprog.programs import committee as committees
from brainprog.programs.committee import Committee
from brainprog.programs.json_form import LoadedProgram, json_default, one_line, program_from_dict, program_to_dict
from brainprog.programs.text_form import program_from_text
from brainprog.programs.trees import Program
from brainprog.safety import read_text, write_atomic

__all__ = [
    "MAX_FILE_BYTES",
    "TEXT_SUFFIX",
    "RUN_PROGRAM",
    "Loaded",
    "load_program_file",
    "load_single_program",
    "save_program_file",
    "save_committee_file",
]

MAX_FILE_BYTES = 4 * 1024 * 1024
"""Largest program file read (real programs are a few kilobytes)."""
TEXT_SUFFIX = ".txt"
"""Program files with this suffix are read in the text form, all others as JSON."""
RUN_PROGRAM = "best.json"
"""The program file of a run folder."""
Loaded = LoadedProgram | Committee
"""What a program file holds: a single program or a committee."""


def load_program_file(path: Path) -> Loaded:
    """Read a program or committee file (text form if it ends in .txt, else JSON).

    Any problem is a :class:`ProgramError` naming the file.
    """
    path = Path(path)
    text = read_text(path, what="program file", error=ProgramError, limit=MAX_FILE_BYTES)
    if path.suffix.lower() == TEXT_SUFFIX:
        try:
            if committees.is_committee_text(text):
                return committees.committee_from_text(text)
            return program_from_text(text)
        except ValueError as exc:
            raise ProgramError(f"{path}: {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ProgramError(
            f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg}); "
            f"text-form programs must end in {TEXT_SUFFIX}"
        ) from None
    except ValueError as exc:
        raise ProgramError(f"{path}: not valid JSON ({one_line(exc)})") from None
    except RecursionError:
        raise ProgramError(f"{path}: JSON nested too deeply") from None
    try:
        if isinstance(data, dict) and data.get("format") == committees.FORMAT:
            return committees.committee_from_dict(data)
        return program_from_dict(data)
    except ValueError as exc:
        raise ProgramError(f"{path}: {exc}") from None


def load_single_program(path: Path, *, use: str) -> LoadedProgram:
    """:func:`load_program_file` where only a single program will do (``use`` says for what)."""
    loaded = load_program_file(path)
    if isinstance(loaded, Committee):
        raise ProgramError(f"{path}: a committee of {len(loaded.members)} programs, not a single program {use}")
    return loaded


def _write_document(path: Path, data: dict, key: str, rows: str, brackets: str) -> Path:
    """``data`` as JSON, one line per top-level key but ``key``, whose ``rows`` (one per line) sit
    between ``brackets``, for hand editing; written atomically."""
    fields = [
        f" {json.dumps(name)}: {json.dumps(value, default=json_default)}"
        if name != key
        else f' "{key}": {brackets[0]}\n{rows}\n {brackets[1]}'
        for name, value in data.items()
    ]
    return write_atomic(path, "{\n" + ",\n".join(fields) + "\n}\n")


def save_program_file(
    path: Path, program: Program, *, params: StreamParams | None = None, meta: dict | None = None
) -> Path:
    """Write a program file (JSON, one line per tree for hand editing) atomically."""
    data = program_to_dict(program, params=params, meta=meta)
    trees = ",\n".join(f"  {json.dumps(kind)}: {json.dumps(tree)}" for kind, tree in data["trees"].items())
    return _write_document(path, data, "trees", trees, "{}")


def save_committee_file(path: Path, committee: Committee) -> Path:
    """Write a committee file (JSON, one line per member) atomically."""
    data = committees.committee_to_dict(committee)
    members = ",\n".join(f"  {json.dumps(m, default=json_default)}" for m in data["members"])
    return _write_document(path, data, "members", members, "[]")
