"""Programs: trees, program files, text form, export, simplification."""
