"""Command-line interface: ``brainprog VERB ...`` (also ``python -m brainprog``).

Each verb lives in a module of ``brainprog.cli`` that exposes ``register(subparsers)``;
the parser it adds sets ``func(args) -> int``. Verb modules import the heavy libraries
inside ``func``, so ``brainprog --help`` is fast. User errors
(:class:`~brainprog.errors.BrainprogError`) print one line and exit 2; ``--debug`` shows
the traceback instead. A closed output pipe (``| head``) ends the command quietly. An operating-system
failure (disk full, read-only folder) is one line and exit 2 too; SIGTERM ends the command
like Ctrl-C (locks released; an evolution resumes from its last per-generation checkpoint) with
exit 143. Warnings are one line each, and OpenCV's own log is silenced.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import warnings

from brainprog import __version__
from brainprog.errors import BrainprogError

__all__ = ["VERB_MODULES", "build_parser", "Terminated", "main"]

VERB_MODULES = (
    "detect",
    "score",
    "evolve",
    "chain",
    "export",
    "show",
    "track",
    "bench",
    "teach",
    "fit_baseline",
    "compare",
    "fixations",
    "report",
    "pick",
    "demo",
)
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


class Terminated(BaseException):
    """SIGTERM arrived; raised in the main thread so that ``with`` blocks (locks) are left cleanly."""


def _on_sigterm(signum, frame):
    raise Terminated


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"brainprog: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    os.environ.setdefault("OPENCV_LOG_LEVEL", "OFF")
    previous_handler = signal.signal(signal.SIGTERM, _on_sigterm)
    previous_format, warnings.formatwarning = warnings.formatwarning, _one_line_warning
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
    except OSError as exc:
        if args.debug:
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"brainprog: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except MemoryError:
        if args.debug:
            raise
        print("brainprog: error: out of memory", file=sys.stderr)
        return 2
    except Terminated:
        print("brainprog: terminated (SIGTERM); an evolution continues with --resume", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print("brainprog: interrupted", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous_handler)
        warnings.formatwarning = previous_format


if __name__ == "__main__":
    sys.exit(main())
