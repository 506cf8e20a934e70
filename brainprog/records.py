"""Writing JSON records (summaries, scores): standard JSON, written atomically; standard library only."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path


def json_ready(value):
    """``value`` with NaN and infinities as None and tuples as lists, so that it is standard JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value


def json_text(data) -> str:
    """The JSON text of a record (indented, one trailing newline)."""
    return json.dumps(json_ready(data), indent=2) + "\n"


def write_json(path: str | Path, data) -> Path:
    """Write a record as JSON atomically (a temporary file, then a rename); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json_text(data))
    os.replace(tmp, path)
    return path
