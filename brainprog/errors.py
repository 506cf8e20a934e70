"""The project's exceptions. The CLI turns each into one line and exit code 2."""

__all__ = ["BrainprogError", "DataError", "ConfigError", "ProgramError", "RunDirError", "WorkerError", "ClusterError"]


class BrainprogError(Exception):
    """Base class of every error brainprog reports to the user."""


class DataError(BrainprogError):
    """An image, mask, video or annotation file is missing, unreadable or inconsistent."""


class ConfigError(BrainprogError):
    """A configuration file is malformed or holds an unknown or invalid key."""


class ProgramError(BrainprogError):
    """A program file is malformed, unknown to the primitive registry or ill typed."""


class RunDirError(BrainprogError):
    """A results folder cannot be used (locked by a live run, or inconsistent)."""


class WorkerError(BrainprogError, RuntimeError):
    """An evaluation worker process died (killed, or out of memory); ``--resume`` continues the run."""


class ClusterError(BrainprogError, RuntimeError):
    """The Dask scheduler cannot be reached or was lost; ``--resume`` continues from the last checkpoints."""
