"""An exclusive lock on a results folder, so that two live runs never share one.

The lock is the file ``.lock`` holding the owner's PID and, where ``/proc`` tells it, the
owner's start time: a lock whose PID is dead, or alive but another process (a PID reused
after a crash), is stale and taken over.
"""

from __future__ import annotations

import os
from pathlib import Path

from brainprog.errors import RunDirError
from brainprog.safety import output_folder, process_alive, process_start_time

__all__ = ["RunLock"]


class RunLock:
    """An exclusive lock on a results folder (a file holding the owner's PID and start time).

    A folder the lock made is removed again when the run inside fails before writing anything into it.
    """

    def __init__(self, folder: Path):
        self.path = Path(folder) / ".lock"
        self.made = False

    def __enter__(self):
        self.made = not self.path.parent.exists()
        output_folder(self.path.parent)
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            owner = self._owner()
            if owner is not None and process_alive(*owner):
                raise RunDirError(f"{self.path.parent}: in use by a live run (pid {owner[0]})") from None
            self.path.unlink(missing_ok=True)
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        try:
            with os.fdopen(fd, "w") as handle:
                handle.write(f"{os.getpid()} {process_start_time(os.getpid()) or ''}".strip())
        except OSError as exc:
            self.path.unlink(missing_ok=True)
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None
        return self

    def __exit__(self, kind, *exc):
        self.path.unlink(missing_ok=True)
        if kind is not None and self.made and not any(self.path.parent.iterdir()):
            self.path.parent.rmdir()  # a run refused before it wrote anything leaves no empty folder it made

    def _owner(self) -> tuple[int, str | None] | None:
        """``(pid, start time or None)`` from the lock file; None when it is unreadable."""
        try:
            fields = self.path.read_text(errors="replace").split()
            return int(fields[0]), (fields[1] if len(fields) > 1 else None)
        except (OSError, ValueError, IndexError):
            return None
