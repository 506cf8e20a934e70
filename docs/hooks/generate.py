"""MkDocs hook: the pages generated at build time, so that none of them can drift from its source.

* ``reference/cli.md`` from the argparse parsers of ``brainprog.cli`` (:mod:`cli_reference`);
* ``results/current.md`` from the checked-in ``results/`` folders (:mod:`results_page`);
* ``results/archive.md``: ``benchmarks/RESULTS.md`` as it is;
* ``troubleshooting.md``: the README's "When something goes wrong" section.
"""

from __future__ import annotations

from pathlib import Path

import cli_reference
import results_page
from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]
ARCHIVE_NOTE = (
    "*The dated archive: `benchmarks/RESULTS.md` as checked in, in the order the work was done. "
    "The numbers in force are on [Current results](current.md).*\n"
)


def readme_section(title: str) -> str:
    """The README's ``## title`` section, up to the next ``## `` heading."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index(f"\n## {title}\n") + 1
    end = text.find("\n## ", start + 1)
    return text[start : end if end >= 0 else None]


def troubleshooting() -> str:
    """The troubleshooting page: the README's section, under the page's own title."""
    body = readme_section("When something goes wrong").split("\n", 1)[1]
    return f'# Troubleshooting\n\n*The same table as the README\'s "When something goes wrong".*\n{body}'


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
        "troubleshooting.md": troubleshooting(),
    }
    for uri, content in pages.items():
        files.append(File.generated(config, uri, content=content))
    return files
