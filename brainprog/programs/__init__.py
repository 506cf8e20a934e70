"""Programs: trees, running them in the stream, program and committee files, text form, export, simplification."""

__all__ = ["committee", "cpp_export", "export", "files", "json_form", "run", "simplify", "text_form", "trees"]
