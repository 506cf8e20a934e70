"""brainprog: brain programming of artificial dorsal streams for visual attention and tracking."""

__version__ = "0.1.0"
