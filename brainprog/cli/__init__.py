"""Command-line interface: ``brainprog VERB ...``, one module per verb."""

from brainprog.cli.main import main

__all__ = [
    "bench",
    "chain",
    "compare",
    "demo",
    "detect",
    "evolve",
    "export",
    "fit_baseline",
    "fixations",
    "main",
    "options",
    "pick",
    "report",
    "score",
    "show",
    "teach",
    "track",
]
