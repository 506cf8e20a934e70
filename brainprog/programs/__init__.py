"""Programs: trees, running them in the stream, program files, text form, export, simplification."""
