"""The command-line reference as Markdown, walked from ``brainprog.cli``'s argparse parsers."""

from __future__ import annotations

import argparse
import html

from brainprog.cli.main import build_parser

WIDTH = 100
"""Columns of the usage lines, fixed so that the page does not depend on the terminal."""


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The verbs of ``parser`` by name, in the order ``--help`` lists them."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _usage(parser: argparse.ArgumentParser) -> str:
    parser.formatter_class = lambda prog: argparse.HelpFormatter(prog, width=WIDTH)
    return parser.format_usage().removeprefix("usage: ").strip()


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _code(text: str) -> str:
    """``text`` as inline code that a table cell can hold (its ``|`` as an entity)."""
    return "<code>" + html.escape(text).replace("|", "&#124;") + "</code>"


def _option_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction | argparse._SubParsersAction) or action.help == argparse.SUPPRESS:
            continue
        formatter = argparse.HelpFormatter(parser.prog)
        names = formatter._format_action_invocation(action)
        help_text = formatter._expand_help(action) if action.help else ""
        notes = []
        if action.required and action.option_strings:
            notes.append("required")
        stated = "default" in help_text
        if action.default not in (None, False, argparse.SUPPRESS) and action.option_strings and not stated:
            notes.append(f"default `{action.default}`")
        rows.append(f"| {_code(names)} | {_cell(help_text)} | {', '.join(notes)} |")
    return rows


def markdown() -> str:
    """The whole reference page: the top-level options, then one section per verb."""
    parser = build_parser()
    verbs = _subparsers(parser)
    lines = [
        "# Command-line reference",
        "",
        "Generated from the argparse parsers of `brainprog.cli` each time the site is built, so it says",
        "exactly what `brainprog VERB --help` says. A bad input prints one line and exits with code 2",
        "([Troubleshooting](../troubleshooting.md)).",
        "",
        "```text",
        _usage(parser),
        "```",
        "",
        "| option | what | |",
        "|---|---|---|",
        *_option_rows(parser),
        "",
        "| verb | what it does |",
        "|---|---|",
    ]
    choices = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {action.dest: action.help for action in choices._choices_actions}
    lines += [f"| [`{name}`](#{name}) | {_cell(helps.get(name) or '')} |" for name in verbs]
    for name, sub in verbs.items():
        lines += ["", f"## {name}", "", sub.description or helps.get(name) or "", ""]
        lines += ["```text", _usage(sub), "```", ""]
        lines += ["| option | what | |", "|---|---|---|", *_option_rows(sub)]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
