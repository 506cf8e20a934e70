"""Reports: one HTML page (figures beside it) and its Markdown twin for a results folder."""

__all__ = ["build", "detection", "evolution", "figures", "pages", "tracks"]
