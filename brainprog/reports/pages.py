"""A report page as a list of blocks, written as one self-contained HTML page and its Markdown twin.

Figures are PNG files beside the page (``figures/``); both forms reference them by relative
path. The HTML page has no external resource; a small script marks a figure that fails to
load (``class="missing"``, a visible warning) and records ``data-images="loaded/total"`` on
the body, which the tests read in headless Chromium.
"""

from __future__ import annotations

import html
import json
from dataclasses import dataclass, field
from pathlib import Path

from brainprog.safety import write_atomic

__all__ = ["STYLE", "SCRIPT", "Page", "key_value_rows"]

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #222; }
h1 { border-bottom: 2px solid #444; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; } caption { text-align: left; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td:first-child, th:first-child { text-align: left; white-space: nowrap; }
figure { margin: 1em 0; } figure img, figure video { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; margin-top: 0.3em; }
pre { background: #f6f6f6; padding: 0.8em; white-space: pre-wrap; overflow-wrap: anywhere; font-size: 0.85em; }
.note { background: #fff4d6; border-left: 4px solid #e0a800; padding: 0.5em 0.8em; }
.missing { outline: 3px solid #d00; } .wide { overflow-x: auto; }
"""

SCRIPT = """
window.addEventListener("load", function () {
  var images = Array.from(document.images), loaded = 0;
  images.forEach(function (img) {
    if (img.complete && img.naturalWidth > 0) { loaded += 1; return; }
    img.classList.add("missing");
    var warning = document.createElement("p");
    warning.className = "note";
    warning.textContent = "figure missing: " + img.getAttribute("src");
    img.after(warning);
  });
  document.body.dataset.images = loaded + "/" + images.length;
});
"""


@dataclass
class Page:
    """The blocks of one report; :meth:`write` renders them."""

    title: str
    blocks: list = field(default_factory=list)

    def heading(self, text: str, *, level: int = 2) -> None:
        self.blocks.append(("heading", level, text))

    def text(self, text: str) -> None:
        """A paragraph of plain text."""
        self.blocks.append(("text", text))

    def note(self, text: str) -> None:
        """A highlighted paragraph: something the reader should know is missing or odd."""
        self.blocks.append(("note", text))

    def figure(self, source: str, caption: str) -> None:
        """A PNG at ``source`` (relative to the page)."""
        self.blocks.append(("figure", source, caption))

    def video(self, source: str, caption: str) -> None:
        self.blocks.append(("video", source, caption))

    def table(self, header: list[str], rows: list[list], *, caption: str = "") -> None:
        """A table; cells are shown as given (format numbers before)."""
        self.blocks.append(("table", header, rows, caption))

    def code(self, text: str) -> None:
        """Preformatted text (a program, a config)."""
        self.blocks.append(("code", text))

    def figures(self) -> list[str]:
        """The sources of every figure on the page."""
        return [block[1] for block in self.blocks if block[0] == "figure"]

    def html(self) -> str:
        """The page as one HTML document."""
        parts = [f"<h1>{html.escape(self.title)}</h1>"]
        for block in self.blocks:
            kind = block[0]
            if kind == "heading":
                parts.append(f"<h{block[1]}>{html.escape(block[2])}</h{block[1]}>")
            elif kind == "text":
                parts.append(f"<p>{html.escape(block[1])}</p>")
            elif kind == "note":
                parts.append(f'<p class="note">{html.escape(block[1])}</p>')
            elif kind == "figure":
                source, caption = html.escape(block[1]), html.escape(block[2])
                parts.append(f'<figure><img src="{source}" alt="{caption}"><figcaption>{caption}</figcaption></figure>')
            elif kind == "video":
                source, caption = html.escape(block[1]), html.escape(block[2])
                parts.append(
                    f'<figure><video src="{source}" controls loop muted></video>'
                    f'<figcaption>{caption} (<a href="{source}">file</a>)</figcaption></figure>'
                )
            elif kind == "table":
                _, header, rows, caption = block
                head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
                body = "".join(
                    "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
                )
                title = f"<caption>{html.escape(caption)}</caption>" if caption else ""
                parts.append(
                    f'<div class="wide"><table>{title}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'
                )
            elif kind == "code":
                parts.append(f"<pre>{html.escape(block[1])}</pre>")
        body = "\n".join(parts)
        return (
            f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f"<title>{html.escape(self.title)}</title>\n<style>{STYLE}</style>\n<script>{SCRIPT}</script>\n</head>\n"
            f"<body>\n{body}\n</body>\n</html>\n"
        )

    def markdown(self) -> str:
        """The same page in Markdown; text is escaped as in :meth:`html` (Markdown passes HTML through)."""
        parts = [f"# {_md(self.title)}"]
        for block in self.blocks:
            kind = block[0]
            if kind == "heading":
                parts.append("#" * block[1] + " " + _md(block[2]))
            elif kind == "text":
                parts.append(_md(block[1]))
            elif kind == "note":
                parts.append(f"> **Note:** {_md(block[1])}")
            elif kind == "figure":
                parts.append(f"![{_md(block[2])}]({_md(block[1])})\n\n*{_md(block[2])}*")
            elif kind == "video":
                parts.append(f"[{_md(block[2])}]({_md(block[1])})")
            elif kind == "table":
                _, header, rows, caption = block
                lines = ([f"*{_md(caption)}*", ""] if caption else []) + [
                    "| " + " | ".join(_md(h) for h in header) + " |",
                    "|" + "---|" * len(header),
                ]
                lines += ["| " + " | ".join(_md(c).replace("|", "\\|") for c in row) + " |" for row in rows]
                parts.append("\n".join(lines))
            elif kind == "code":
                parts.append(f"```\n{block[1]}\n```")
        return "\n\n".join(parts) + "\n"

    def write(self, out: Path) -> tuple[Path, Path]:
        """Write ``out/report.html`` and ``out/report.md``; return both paths."""
        page, twin = out / "report.html", out / "report.md"
        write_atomic(page, self.html())
        write_atomic(twin, self.markdown())
        return page, twin


def key_value_rows(
    data: dict, *, depth: int | None = None, width: int | None = None, prefix: str = ""
) -> list[list[str]]:
    """The rows ``[dotted key, value]`` of a nested dict (lists as JSON) for a two-column table; below
    ``depth`` levels a dict is one JSON value, and a value longer than ``width`` characters is cut."""
    rows = []
    for key, value in data.items():
        if isinstance(value, dict) and (depth is None or depth > 1):
            rows += key_value_rows(
                value, depth=None if depth is None else depth - 1, width=width, prefix=f"{prefix}{key}."
            )
            continue
        text = json.dumps(value) if isinstance(value, list | tuple | dict) else str(value)
        if width is not None and len(text) > width:
            text = f"{text[: width - 1]}… ({len(text)} characters)"
        rows.append([f"{prefix}{key}", text])
    return rows


def _md(value) -> str:
    """``value`` as Markdown text: ``&``, ``<`` and ``>`` escaped, so that a name never becomes HTML."""
    return html.escape(str(value), quote=False)
