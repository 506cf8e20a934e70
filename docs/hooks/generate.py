"""MkDocs hook: the pages generated at build time, so that none of them can drift from its source.

* ``reference/cli.md`` from the argparse parsers of ``brainprog.cli`` (:mod:`cli_reference`);
* ``results/current.md`` from the checked-in ``results/`` folders (:mod:`results_page`);
* ``results/archive.md``: ``benchmarks/RESULTS.md`` as it is;
* in ``concepts/dorsal-stream.md``, the table of the primitive sets from the registry, named as the
  papers name them (:mod:`brainprog.primitives.names`).
"""

from __future__ import annotations

from pathlib import Path

import cli_reference
import primitive_table
import results_page
from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]
ARCHIVE_NOTE = (
    "*The dated archive: `benchmarks/RESULTS.md` as checked in, in the order the work was done. "
    "The numbers in force are on [Current results](current.md).*\n"
)


def archive() -> str:
    """``benchmarks/RESULTS.md`` with a note under its title."""
    title, body = (ROOT / "benchmarks" / "RESULTS.md").read_text(encoding="utf-8").split("\n", 1)
    return f"{title}\n\n{ARCHIVE_NOTE}{body}"


def on_files(files, config):
    """Add the generated pages to the site."""
    pages = {
        "reference/cli.md": cli_reference.markdown(),
        "results/current.md": results_page.markdown(ROOT / "results"),
        "results/archive.md": archive(),
    }
    for uri, content in pages.items():
        files.append(File.generated(config, uri, content=content))
    return files


def on_page_markdown(markdown, page, config, files):
    """Put the generated table of the primitive sets where a page asks for it."""
    return markdown.replace(primitive_table.MARKER, primitive_table.markdown())
