"""Command-line interface: ``brainprog VERB ...`` (also ``python -m brainprog``).

Each verb lives in a module of ``brainprog.cli`` that exposes
``register(subparsers)``; the parser it adds sets ``func(args) -> int``.
User errors (:class:`~brainprog.errors.BrainprogError`) print one line and exit 2;
``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from brainprog.errors import BrainprogError

COMMAND_MODULES = (
    "brainprog.cli.detect",
    "brainprog.cli.evolve",
    "brainprog.cli.programs",
    "brainprog.cli.track",
    "brainprog.cli.teach",
    "brainprog.cli.demo",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered verb."""
    parser = argparse.ArgumentParser(prog="brainprog", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="VERB")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BrainprogError as exc:
        if args.debug:
            raise
        print(f"brainprog: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("brainprog: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
