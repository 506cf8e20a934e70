"""CLI verbs, one module each (see brainprog.cli)."""
