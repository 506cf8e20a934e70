"""Limits on what brainprog reads, and writes kept inside the output folder; standard library only.

Every size a user can ask for has a limit here, checked before any work starts; every file
brainprog reads as text is checked to be a regular file of bounded size first (a FIFO or
``/dev/zero`` is refused instead of hanging), and every output folder is checked to be a
folder without symbolic links inside, so that nothing outside it is ever written. Every file
read back later is written by :func:`write_atomic`, so it is never seen half written.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import sys
import threading
from pathlib import Path

from brainprog.errors import BrainprogError, RunDirError

__all__ = [
    "MAX_IMAGE_SIDE",
    "MAX_IMAGE_PIXELS",
    "MIN_IMAGE_SIDE",
    "MAX_RESOLUTION_SIDE",
    "MAX_LEVELS",
    "MAX_INIT_DEPTH",
    "MAX_TREE_DEPTH",
    "MAX_POPULATION",
    "MAX_GENERATIONS",
    "MAX_FOLDS",
    "MAX_RUNS",
    "MAX_SEED",
    "MAX_CACHE_MB",
    "MAX_TEXT_BYTES",
    "MAX_NAME_LENGTH",
    "check_at_least",
    "check_at_most",
    "check_choice",
    "check_regular_file",
    "read_text",
    "read_json_document",
    "check_name",
    "plain_name",
    "output_folder",
    "refuse_links",
    "write_atomic",
    "output_file",
    "process_start_time",
    "process_alive",
    "quiet_stderr",
    "STALL_SECONDS",
]

MAX_IMAGE_SIDE = 16_384
"""Widest or tallest image or mask read, from its header before decoding."""
MAX_IMAGE_PIXELS = 40_000_000
"""Most pixels of an image or mask read (40 Mpixel, 120 MB as RGB), from its header before decoding."""
MIN_IMAGE_SIDE = 8
"""Narrowest image, mask or evaluation resolution (the centre-surround pyramid needs a few levels)."""
MAX_RESOLUTION_SIDE = 4_096
"""Widest or tallest evaluation resolution (``--resolution``, ``data.resolution``, a program's meta)."""
MAX_LEVELS = 16
"""Most pyramid levels (and centres or deltas) of the dorsal stream, in a config or a program file."""
MAX_INIT_DEPTH = 8
"""Largest ``gp.init_max_depth`` and ``gp.subtree_mutation_depth`` (a full tree of depth 8 has 511 nodes)."""
MAX_TREE_DEPTH = 64
"""Largest ``gp.max_depth``: the deepest tree a program file may hold."""
MAX_POPULATION = 100_000
"""Largest ``gp.population``."""
MAX_GENERATIONS = 100_000
"""Largest ``gp.generations``."""
MAX_FOLDS = 1_000
"""Largest ``data.folds``."""
MAX_RUNS = 10_000
"""Largest ``protocol.runs_per_fold`` and ``protocol.final_runs``."""
MAX_SEED = 2**63 - 1
"""Largest master seed (seeds are non-negative)."""
MAX_CACHE_MB = 1_048_576
"""Largest ``cache_mb`` / ``map_cache_mb`` (1 TiB)."""
MAX_TEXT_BYTES = 16 * 1024 * 1024
"""Largest config, box or ground-truth file read (16 MB)."""
MAX_NAME_LENGTH = 100
"""Longest experiment ``name`` (it becomes a folder name)."""
STALL_SECONDS = 5.0
"""Default longest wait for a live source's next frame before it counts as stalled (``track --timeout``)."""


def check_at_least(name: str, value, low) -> None:
    """ValueError naming the setting ``name`` unless ``value >= low``."""
    if value < low:
        raise ValueError(f"{name} must be >= {low}, got {value}")


def check_at_most(name: str, value, high) -> None:
    """ValueError naming the setting ``name`` unless ``value <= high``."""
    if value > high:
        raise ValueError(f"{name} must be <= {high}, got {value}")


def check_choice(name: str, value, options) -> None:
    """ValueError naming the setting ``name`` unless ``value`` is one of ``options``."""
    if value not in options:
        raise ValueError(f"{name} must be one of {list(options)}, got {value!r}")


def check_regular_file(path: Path, *, what: str, error: type[BrainprogError], limit: int = MAX_TEXT_BYTES) -> None:
    """Raise ``error`` naming ``path`` unless it is an existing regular file of at most ``limit`` bytes."""
    try:
        status = os.stat(path)
    except FileNotFoundError:
        raise error(f"{path}: no such {what}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    if not stat.S_ISREG(status.st_mode):
        kind = "a folder" if stat.S_ISDIR(status.st_mode) else "not a regular file (a device, FIFO or socket)"
        raise error(f"{path}: is {kind}; a {what} must be a regular file")
    if status.st_size > limit:
        raise error(f"{path}: {status.st_size} bytes, larger than the {limit // 2**20} MB limit of a {what}")


def read_text(path: Path, *, what: str, error: type[BrainprogError], limit: int = MAX_TEXT_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes; any problem is one ``error`` line."""
    path = Path(path)
    check_regular_file(path, what=what, error=error, limit=limit)
    try:
        data = path.read_bytes()[: limit + 1]
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (bad byte at offset {exc.start})") from None


def read_json_document(path: Path, *, what: str, error: type[BrainprogError], limit: int = MAX_TEXT_BYTES):
    """The JSON document of a regular UTF-8 file of at most ``limit`` bytes; any problem is one ``error`` line."""
    text = read_text(path, what=what, error=error, limit=limit)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except (ValueError, RecursionError) as exc:
        raise error(f"{path}: cannot read {what} ({exc.__class__.__name__})") from None


def check_name(name: str, *, key: str = "name") -> str:
    """``name`` if it is a plain folder name (no separator, not ``.``/``..``, not hidden), else an error."""
    if (
        not name
        or len(name) > MAX_NAME_LENGTH
        or name.startswith(".")
        or any(c in name for c in "/\\\0")
        or not name.isprintable()
    ):
        raise ValueError(
            f"{key} must be a plain folder name (1 to {MAX_NAME_LENGTH} printable characters, "
            f"no '/' or '\\', not starting with '.'), got {name!r}"
        )
    return name


def plain_name(label: str) -> str:
    """``label`` as a file name no shell needs quoted: letters, digits, ``-+._`` (``oracle: truth box`` ->
    ``oracle_truth_box``, ``fitness.peak_weight=0.5`` -> ``fitness.peak_weight_0.5``)."""
    return "_".join("".join(c if c.isascii() and c.isalnum() or c in "-+." else " " for c in label).split())


def output_folder(path: Path, *, option: str = "--out") -> Path:
    """Create the output folder ``path`` if needed and return it; refuse what would write elsewhere.

    Raises
    ------
    RunDirError
        ``path`` is empty, exists and is not a folder, cannot be created or written, or holds a
        symbolic link (brainprog writes only inside the folder and never follows links there).
    """
    if not str(path) or str(path) == ".":
        raise RunDirError(f"{option} {str(path)!r}: give a folder for the outputs (not the working directory)")
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise RunDirError(f"{path}: exists and is not a folder; {option} must be a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunDirError(f"{path}: cannot create the output folder ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise RunDirError(f"{path}: the output folder is not writable")
    refuse_links(path)
    return path


def refuse_links(folder: Path) -> None:
    """Raise RunDirError if anything inside ``folder`` is a symbolic link."""
    for top, dirs, files in os.walk(folder):
        for name in dirs + files:
            entry = Path(top) / name
            if entry.is_symlink():
                raise RunDirError(
                    f"{entry}: a symbolic link inside the output folder {folder}; brainprog writes only inside "
                    "it and never follows links there (remove the link or choose another folder)"
                )


def write_atomic(path: str | Path, data: str | bytes | memoryview, *, fsync: bool = False) -> Path:
    """Write ``data`` (text as UTF-8, or bytes) to ``path`` atomically: a temporary file beside it, then a rename.

    The temporary file's name holds the process and the thread, so writers running at once never share
    it, and it is removed when the write fails; ``fsync`` flushes it to the disk before the rename (for
    checkpoints). The folder of ``path`` is created if needed. Returns ``path``; an OSError (a full disk)
    names ``path``, so that its one line says which file could not be written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}-{threading.get_ident()}.tmp")
    try:
        with open(tmp, "wb") as handle:
            handle.write(data.encode("utf-8") if isinstance(data, str) else data)
            if fsync:
                handle.flush()
                os.fsync(handle.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if exc.filename in (None, str(tmp)):
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def output_file(path: Path, *, option: str) -> Path:
    """Check that the file ``path`` can be written: its folder is created, it is not a folder or device."""
    path = Path(path)
    if not path.name:
        raise RunDirError(f"{option} {str(path)!r}: give a file name")
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise RunDirError(f"{path}: exists and is not a regular file; {option} must name a file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunDirError(f"{path}: cannot create its folder ({exc.strerror or exc})") from None
    return path


def process_start_time(pid: int) -> str | None:
    """The start time of process ``pid`` in clock ticks since boot (``/proc``), None where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[-1].split()[19]


def _is_brainprog(pid: int) -> bool:
    """Whether process ``pid`` runs brainprog (True where ``/proc`` cannot tell)."""
    try:
        command = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return True
    return b"brainprog" in command


def process_alive(pid: int, started: str | None) -> bool:
    """Whether the process that recorded ``pid`` (and ``started``, its start time) still runs.

    A PID alive but started at another time is another process (the PID reused); without a start
    time, a live PID counts when it runs brainprog.
    """
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    if started is not None:
        return process_start_time(pid) in (None, started)
    return _is_brainprog(pid)


_QUIET_LOCK = threading.Lock()
_quiet = {"depth": 0, "saved": None}


@contextlib.contextmanager
def quiet_stderr():
    """Point file descriptor 2 at the null device while the block runs.

    A C library that prints its own line on a bad file (libpng's ``libpng error: ...``) then
    never reaches standard error, where brainprog's one line about that file follows. Blocks
    nested or running at once in threads share one redirection, undone when the last ends.
    """
    with _QUIET_LOCK:
        if _quiet["depth"] == 0:
            sys.stderr.flush()
            _quiet["saved"] = os.dup(2)
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, 2)
            os.close(null)
        _quiet["depth"] += 1
    try:
        yield
    finally:
        with _QUIET_LOCK:
            _quiet["depth"] -= 1
            if _quiet["depth"] == 0:
                os.dup2(_quiet["saved"], 2)
                os.close(_quiet["saved"])
