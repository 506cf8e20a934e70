"""Command-line interface: ``brainprog VERB ...``, one module per verb."""

from brainprog.cli.main import main

__all__ = ["main"]
