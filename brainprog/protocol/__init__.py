"""Experiments: configs, the protocol, tables and baselines."""
