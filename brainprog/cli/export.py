"""``brainprog export``: a program as readable text, a standalone Python module, JSON or a C++ source."""

from __future__ import annotations

import argparse
from pathlib import Path

from brainprog.cli.options import ITTI, add_program_source

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "export", help="write a program as readable text, a standalone Python module, JSON or a C++ source"
    )
    add_program_source(parser)
    parser.add_argument(
        "--format",
        choices=("text", "python", "json", "cpp"),
        default=None,
        help="output form (default: from the suffix of --out: .txt, .py, .json, .cpp; cpp also writes a "
        "CMakeLists.txt next to it)",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="FILE", help="the file to write")
    parser.add_argument(
        "--simplify",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="apply the exact simplifications (default: yes for text and python, no for json)",
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    from brainprog.ads.itti import itti_text
    from brainprog.errors import ProgramError
    from brainprog.programs.export import export_loaded, output_format
    from brainprog.safety import write_atomic
    from brainprog.tracking.detectors import load_program_source

    fmt = output_format(args.format, args.out)
    if fmt == "text" and args.out.suffix.lower() != ".txt":
        raise ProgramError(f"{args.out}: a text-form program file must end in .txt, or it will not load back")
    try:
        if args.source == ITTI:
            if fmt != "text":
                raise ProgramError(
                    "itti: the Itti-Koch stream is built in (Gabor filters are no primitives), so it has a text "
                    "form only; use --format text"
                )
            path = write_atomic(args.out, itti_text())
        else:
            path = export_loaded(load_program_source(Path(args.source)), fmt, args.out, simplify=args.simplify)
    except OSError as exc:
        raise ProgramError(f"{args.out}: cannot write ({exc.strerror or exc.__class__.__name__})") from None
    print(f"wrote {path} ({fmt})")
    return 0
