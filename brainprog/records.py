"""Writing JSON records (summaries, scores): standard JSON, written atomically; standard library only."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

from brainprog.errors import RunDirError
from brainprog.safety import write_atomic

__all__ = ["json_ready", "json_text", "read_json", "check_complete_csv", "write_json", "check_header", "show_value"]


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


def read_json(path: str | Path, *, what: str) -> dict:
    """A JSON object from a results folder; a missing, truncated or malformed file is one RunDirError line."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunDirError(f"{path}: {what} not found") from None
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        reason = "empty file" if path.is_file() and path.stat().st_size == 0 else exc.__class__.__name__
        raise RunDirError(
            f"{path}: unreadable {what} ({reason}: truncated or damaged); delete it to redo that step"
        ) from None
    if not isinstance(data, dict):
        raise RunDirError(f"{path}: unreadable {what} (not a JSON object); delete it to redo that step")
    return data


def check_complete_csv(text: str, path: Path, *, what: str, error: type) -> None:
    """Raise ``error`` naming ``path`` unless the CSV ``text`` is whole: a header, every row as wide, a final newline.

    A table cut short by a killed writer or a full disk loses its last line's end or fields; it is
    refused rather than reported as if it were complete.
    """
    rows = csv.reader(io.StringIO(text))
    header = next(rows, None)
    if not header:
        raise error(f"{path}: an empty {what}")
    if not text.endswith("\n"):
        raise error(f"{path}: a {what} cut short (its last line does not end; truncated or damaged)")
    for number, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise error(
                f"{path}: line {number} has {len(row)} fields, the header {len(header)} (a truncated or damaged {what})"
            )


def write_json(path: str | Path, data) -> Path:
    """Write a record as JSON atomically (:func:`~brainprog.safety.write_atomic`); return the path."""
    return write_atomic(path, json_text(data))


def check_header(
    data, *, label: str, what: str, fmt: str, version: int, keys: set, optional: set = frozenset()
) -> None:
    """Check a versioned JSON document: an object (``label`` names its file, e.g. "an appearance model")
    that is ``what`` (format ``fmt``, ``version``), with every key of ``keys`` but ``optional`` and no
    other; ValueError naming the first problem."""
    if not isinstance(data, dict):
        raise ValueError(f"{label} file must hold a JSON object")
    if data.get("format") != fmt:
        raise ValueError(f"not {what} (format must be {fmt!r}, got {data.get('format')!r})")
    if data.get("version") != version:
        noun = label.split(" ", 1)[1]
        raise ValueError(f"unsupported {noun} version {data.get('version')!r} (expected {version})")
    unknown = sorted(set(data) - keys)
    if unknown:
        raise ValueError(f"unknown key {unknown[0]!r} (known: {', '.join(sorted(keys))})")
    missing = sorted(keys - optional - set(data))
    if missing:
        raise ValueError(f"missing key {missing[0]!r}")


def show_value(item, limit: int = 40) -> str:
    """A short one-line ASCII rendering of a JSON value for messages (bounded depth)."""
    if isinstance(item, list):
        text = "[" + ", ".join(show_value(x, 12) for x in item[:3]) + (", ...]" if len(item) > 3 else "]")
    elif isinstance(item, dict):
        text = "an object"
    elif isinstance(item, str) or item is None or isinstance(item, (bool, float)):
        text = json.dumps(item)
    elif isinstance(item, int):
        text = str(item) if abs(item) < 10**limit else "a huge integer"
    else:
        text = type(item).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."
