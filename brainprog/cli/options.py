"""CLI verbs, one module each (see brainprog.cli), and the argument types they share."""

import argparse
import re


def parse_resolution(text: str) -> tuple[int, int]:
    """argparse type: 'WIDTHxHEIGHT' (x, X or ×), each at least 8 -> (width, height)."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not match:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 320x240, got {text!r}")
    width, height = int(match[1]), int(match[2])
    if width < 8 or height < 8:
        raise argparse.ArgumentTypeError(f"resolution must be at least 8x8, got {text!r}")
    return width, height
