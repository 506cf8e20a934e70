"""An exclusive lock on a results folder, so that two live runs never share one.

The lock is the file ``.lock`` holding the owner's PID and, where ``/proc`` tells it, the
owner's start time: a lock whose PID is dead, or alive but another process (a PID reused
after a crash), is stale and taken over.
"""

from __future__ import annotations

import os
from pathlib import Path

from brainprog.errors import RunDirError
from brainprog.safety import output_folder


class RunLock:
    """An exclusive lock on a results folder (a file holding the owner's PID and start time)."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / ".lock"

    def __enter__(self):
        output_folder(self.path.parent)
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            owner = self._owner()
            if owner is not None and _alive(*owner):
                raise RunDirError(f"{self.path.parent}: in use by a live run (pid {owner[0]})") from None
            self.path.unlink(missing_ok=True)
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        with os.fdopen(fd, "w") as handle:
            handle.write(f"{os.getpid()} {_start_time(os.getpid()) or ''}".strip())
        return self

    def __exit__(self, *exc):
        self.path.unlink(missing_ok=True)

    def _owner(self) -> tuple[int, str | None] | None:
        """``(pid, start time or None)`` from the lock file; None when it is unreadable."""
        try:
            fields = self.path.read_text(errors="replace").split()
            return int(fields[0]), (fields[1] if len(fields) > 1 else None)
        except (OSError, ValueError, IndexError):
            return None


def _start_time(pid: int) -> str | None:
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


def _alive(pid: int, started: str | None) -> bool:
    """Whether the lock's owner still runs: PID alive and, if recorded, the same start time."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    if started is not None:
        return _start_time(pid) in (None, started)
    return _is_brainprog(pid)
