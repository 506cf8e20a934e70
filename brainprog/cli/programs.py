"""``brainprog export`` and ``brainprog show``: evolved programs as text, Python or JSON."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from brainprog.errors import ProgramError
from brainprog.programs.export import FORMATS, SUFFIXES, export_program
from brainprog.programs.files import load_program_file
from brainprog.programs.json_form import LoadedProgram
from brainprog.programs.text_form import program_text

RUN_PROGRAM = "best.json"
"""The program file of a run folder."""


def register(subparsers) -> None:
    export = subparsers.add_parser(
        "export", help="write a program as readable text, a standalone Python module or JSON"
    )
    export.add_argument(
        "source",
        type=Path,
        metavar="RUN_DIR|PROGRAM",
        help=f"a run folder (its {RUN_PROGRAM}) or a program file (.json, or .txt text form)",
    )
    export.add_argument(
        "--format",
        choices=FORMATS,
        default=None,
        help="output form (default: from the suffix of --out: .txt, .py, .json)",
    )
    export.add_argument("--out", type=Path, required=True, metavar="FILE")
    export.add_argument(
        "--simplify",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="apply the exact simplifications (default: yes for text and python, no for json)",
    )
    export.set_defaults(func=run_export)

    show = subparsers.add_parser(
        "show", help="print a program's readable form, node counts, depths and the conspicuity maps its EFI uses"
    )
    show.add_argument("source", type=Path, metavar="RUN_DIR|PROGRAM")
    show.set_defaults(func=run_show)


def load_source(source: Path) -> LoadedProgram:
    """The program of a run folder (its best.json) or of a program file."""
    if source.is_dir():
        if not (source / RUN_PROGRAM).is_file():
            raise ProgramError(f"{source}: a folder without {RUN_PROGRAM}, not a run folder")
        source = source / RUN_PROGRAM
    return load_program_file(source)


def output_format(requested: str | None, out: Path) -> str:
    """The requested format, else the one the suffix of ``out`` names."""
    if requested is not None:
        return requested
    by_suffix = {suffix: fmt for fmt, suffix in SUFFIXES.items()}
    if out.suffix.lower() not in by_suffix:
        raise ProgramError(f"{out}: cannot tell the format from the suffix; give --format {'|'.join(FORMATS)}")
    return by_suffix[out.suffix.lower()]


def run_export(args) -> int:
    loaded = load_source(args.source)
    fmt = output_format(args.format, args.out)
    try:
        path = export_program(loaded.program, loaded.params, fmt, args.out, loaded.meta, simplify=args.simplify)
    except OSError as exc:
        raise ProgramError(f"{args.out}: cannot write ({exc.strerror or exc.__class__.__name__})") from None
    print(f"wrote {path} ({fmt})")
    return 0


def run_show(args) -> int:
    loaded = load_source(args.source)
    sys.stdout.write(program_text(loaded.program, loaded.params, loaded.meta))
    return 0
