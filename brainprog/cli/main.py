"""Command-line interface: ``brainprog VERB ...`` (also ``python -m brainprog``).

Each verb lives in a module of ``brainprog.cli`` that exposes ``register(subparsers)``;
the parser it adds sets ``func(args) -> int``. Verb modules import the heavy libraries
inside ``func``, so ``brainprog --help`` is fast. User errors
(:class:`~brainprog.errors.BrainprogError`) print one line and exit 2; ``--debug`` shows
the traceback instead. A closed output pipe (``| head``) ends the command quietly.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from brainprog import __version__
from brainprog.errors import BrainprogError

VERB_MODULES = ("detect", "score", "evolve", "export", "show", "track", "bench", "report", "demo")
"""Modules of ``brainprog.cli``, one per verb, in the order ``--help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered verb."""
    parser = argparse.ArgumentParser(
        prog="brainprog", description="Brain programming: evolved artificial dorsal streams for attention and tracking."
    )
    parser.add_argument("--version", action="version", version=f"brainprog {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="VERB")
    for name in VERB_MODULES:
        importlib.import_module(f"brainprog.cli.{name}").register(subparsers)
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
    except BrokenPipeError:
        # The reader went away (``| head``): stop quietly, and keep Python from complaining at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("brainprog: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
