"""``brainprog show``: a program's readable form, node counts, depths and the maps its EFI reads."""

from __future__ import annotations

from pathlib import Path

from brainprog.cli.options import ITTI, add_program_source

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "show", help="print a program's readable form, node counts, depths and the conspicuity maps its EFI uses"
    )
    add_program_source(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    import sys

    from brainprog.ads.itti import itti_text
    from brainprog.programs.export import loaded_text
    from brainprog.tracking.detectors import load_program_source

    if args.source == ITTI:
        sys.stdout.write(itti_text())
        return 0
    loaded = load_program_source(Path(args.source))
    sys.stdout.write(loaded_text(loaded))
    return 0
