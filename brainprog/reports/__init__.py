"""Reports: one HTML page (figures beside it) and its Markdown twin for a results folder."""
