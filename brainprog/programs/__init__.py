"""Programs: trees, running them in the stream, program files, text form, export, simplification."""

__all__ = ["cpp_export", "export", "files", "json_form", "run", "simplify", "text_form", "trees"]
