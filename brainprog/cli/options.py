"""Options and outputs shared by the verbs; only the standard library is imported here."""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

from brainprog.records import json_text, write_json
from brainprog.safety import MAX_RESOLUTION_SIDE, MAX_SEED, MIN_IMAGE_SIDE, output_file

__all__ = [
    "STDOUT",
    "parse_resolution",
    "parse_seed",
    "parse_jobs",
    "parse_numbers",
    "parse_folds",
    "parse_out",
    "parse_positive",
    "parse_unit_interval",
    "add_program",
    "ITTI",
    "add_program_source",
    "add_resolution",
    "add_json",
    "add_experiment_options",
    "add_skip_bad",
    "on_error",
    "human_output",
    "write_json_output",
    "check_json_destination",
    "default_out",
]

STDOUT = "-"
"""``--json -`` writes to standard output."""


def parse_resolution(text: str) -> tuple[int, int]:
    """argparse type: 'WIDTHxHEIGHT' (x, X or ×), each in [8, MAX_RESOLUTION_SIDE] -> (width, height)."""
    match = re.fullmatch(r"\s*(\d{1,9})\s*[xX×]\s*(\d{1,9})\s*", text)
    if not match:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 320x240, got {text[:40]!r}")
    width, height = int(match[1]), int(match[2])
    if not MIN_IMAGE_SIDE <= min(width, height) <= max(width, height) <= MAX_RESOLUTION_SIDE:
        raise argparse.ArgumentTypeError(
            f"each side of a resolution must lie in [{MIN_IMAGE_SIDE}, {MAX_RESOLUTION_SIDE}], got {text!r}"
        )
    return width, height


def parse_seed(text: str) -> int:
    """argparse type: a seed, an integer in [0, MAX_SEED]."""
    if not re.fullmatch(r"\s*\d{1,19}\s*", text) or int(text) > MAX_SEED:
        raise argparse.ArgumentTypeError(f"a seed is an integer in [0, 2**63 - 1], got {text[:40]!r}")
    return int(text)


def parse_jobs(text: str) -> int:
    """argparse type: a number of worker processes in [0, 256] (0: one per core)."""
    if not re.fullmatch(r"\s*\d{1,3}\s*", text) or int(text) > 256:
        raise argparse.ArgumentTypeError(f"--jobs is an integer in [0, 256] (0: one per core), got {text[:40]!r}")
    return int(text)


def parse_numbers(text: str) -> tuple[int, ...]:
    """argparse type: '3', '0,2' or '0-4,7' -> sorted distinct non-negative integers."""
    numbers = set()
    for part in text.split(","):
        match = re.fullmatch(r"\s*(\d{1,5})\s*(?:-\s*(\d{1,5})\s*)?", part)
        if not match or (match[2] is not None and int(match[2]) < int(match[1])):
            raise argparse.ArgumentTypeError(f"expected numbers like 3, 0,2 or 0-4; got {text[:40]!r}")
        numbers.update(range(int(match[1]), int(match[2] or match[1]) + 1))
    return tuple(sorted(numbers))


def parse_folds(text: str) -> tuple:
    """argparse type: fold numbers as :func:`parse_numbers`, or 'all' (the final runs, trained on every item)."""
    return ("all",) if text.strip() == "all" else parse_numbers(text)


def parse_out(text: str) -> Path:
    """argparse type: an output folder; the empty string (the working directory) is refused."""
    if not text.strip():
        raise argparse.ArgumentTypeError("give a folder (an empty name would write into the working directory)")
    return Path(text)


def parse_positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text[:40]!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text[:40]!r}")
    return value


def parse_unit_interval(text: str) -> float:
    """argparse type: a number in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}")
    return value


def add_program(parser: argparse.ArgumentParser, *, default: str | None = "itti") -> None:
    """``--program``: ``itti`` (the hand-designed baseline), ``itti-topdown:FILE`` or a program file."""
    parser.add_argument(
        "--program",
        default=default,
        required=default is None,
        metavar="itti|itti-topdown:FILE|table7|PROGRAM",
        help="'itti' (the hand-designed Itti-Koch stream), 'itti-topdown:FILE' (its top-down weights, "
        "brainprog fit-baseline), 'table7' (papers/001 Table 7), a program file (.json or .txt) or a run folder"
        + (f" (default: {default})" if default else ""),
    )


ITTI = "itti"
"""The name of the hand-designed Itti-Koch stream wherever a program is asked for."""


def add_program_source(parser: argparse.ArgumentParser) -> None:
    """The positional ``source`` of ``show`` and ``export``: ``itti``, a built-in name, a file or a run folder."""
    parser.add_argument(
        "source",
        metavar="itti|table7|PROGRAM|RUN_DIR",
        help="'itti', 'table7' (papers/001 Table 7), a program file (.json, or the .txt text form) "
        "or a run folder (its best.json)",
    )


def add_resolution(parser: argparse.ArgumentParser) -> None:
    """``--resolution WxH``: the evaluation resolution of the detector."""
    parser.add_argument(
        "--resolution",
        type=parse_resolution,
        default=None,
        metavar="WxH",
        help="evaluation resolution (default: the one the program was evolved at, else each image's own size)",
    )


def add_experiment_options(parser: argparse.ArgumentParser, *, config_help: str, resume_help: str) -> None:
    """The options of a verb that runs a config's protocol (``evolve``, ``chain``): the config, ``--out``,
    ``--seed``, ``--jobs`` and ``--resume``."""
    parser.add_argument("config", type=Path, help=config_help)
    parser.add_argument(
        "--out", type=parse_out, default=None, help="results folder (default: results/<name> in the working directory)"
    )
    parser.add_argument("--seed", type=parse_seed, default=None, help="master seed (overrides the config's)")
    parser.add_argument(
        "--jobs", type=parse_jobs, default=1, help="worker processes for fitness evaluation (0: one per core)"
    )
    parser.add_argument("--resume", action="store_true", help=resume_help)


def add_json(parser: argparse.ArgumentParser) -> None:
    """``--json FILE|-``: the verb's numbers as JSON (``-``: standard output)."""
    parser.add_argument(
        "--json", default=None, metavar="FILE|-", help="also write the numbers as JSON to FILE ('-': standard output)"
    )


def add_skip_bad(parser: argparse.ArgumentParser) -> None:
    """``--skip-bad``: skip bad items (and count them) instead of stopping at the first."""
    parser.add_argument(
        "--skip-bad", action="store_true", help="skip unreadable or badly annotated items (counted) instead of stopping"
    )


def on_error(args) -> str:
    """The data layer's ``on_error`` for ``--skip-bad``."""
    return "skip" if args.skip_bad else "raise"


def human_output(args):
    """Where a verb prints its readable report: standard error when ``--json -`` takes standard output."""
    return sys.stderr if getattr(args, "json", None) == STDOUT else sys.stdout


def write_json_output(destination: str | None, data: dict) -> None:
    """Write ``data`` as JSON to ``destination`` (a path, ``-`` for standard output, None for nowhere)."""
    if destination is None:
        return
    if destination == STDOUT:
        sys.stdout.write(json_text(data))
    else:
        write_json(output_file(Path(destination), option="--json"), data)


def check_json_destination(destination: str | None) -> None:
    """Refuse a ``--json`` file that cannot be written, before the verb does its work."""
    if destination not in (None, STDOUT):
        output_file(Path(destination), option="--json")


def default_out(*parts: str) -> Path:
    """A default output folder: ``results/...`` under the working directory."""
    return Path.cwd().joinpath("results", *parts)
