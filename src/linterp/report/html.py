"""``report.html``: the report as one self-contained page, readable offline.

The Markdown report is rendered with markdown-it-py (CommonMark plus tables); every
figure is embedded as a ``data:`` URI and every table is sortable by a click on its
header, with a few lines of inline JavaScript — no network access, no external file.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

from .._files import atomic_path

__all__ = ["markdown_to_html", "superscripts", "write_html"]

_MIME = {".png": "image/png", ".svg": "image/svg+xml", ".pdf": "application/pdf"}

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto;
       padding: 0 1rem; line-height: 1.45; color: #222; }
table { border-collapse: collapse; margin: 1rem 0; font-size: 0.92rem; }
th, td { border: 1px solid #bbb; padding: 0.25rem 0.55rem; text-align: left; }
th { background: #eef2f6; cursor: pointer; user-select: none; }
th[aria-sort=ascending]::after { content: " \\25B2"; }
th[aria-sort=descending]::after { content: " \\25BC"; }
img { max-width: 100%; height: auto; border: 1px solid #ddd; }
code { background: #f3f3f3; padding: 0 0.2rem; }
"""

# sort a table by the clicked column: numbers as numbers (∞ last), else as text
_SCRIPT = """
document.querySelectorAll("table").forEach(function (table) {
  table.querySelectorAll("th").forEach(function (th, col) {
    th.title = "click to sort";
    th.addEventListener("click", function () {
      var body = table.tBodies[0], rows = Array.from(body.rows);
      var dir = th.getAttribute("aria-sort") === "ascending" ? -1 : 1;
      table.querySelectorAll("th").forEach(function (h) { h.removeAttribute("aria-sort"); });
      th.setAttribute("aria-sort", dir === 1 ? "ascending" : "descending");
      function key(row) {
        var text = row.cells[col].textContent.trim();
        if (text.startsWith("\\u221e")) { return Infinity; }
        var num = parseFloat(text.replace("\\u2212", "-"));
        return isNaN(num) ? text : num;
      }
      rows.sort(function (a, b) {
        var x = key(a), y = key(b);
        if (typeof x === "number" && typeof y === "number") { return dir * (x - y); }
        return dir * String(x).localeCompare(String(y));
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""


def _embed(match: re.Match, base: Path) -> str:
    src = html.unescape(match.group(2))
    path = base / src
    if "://" in src or not path.is_file():
        return match.group(0)
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
    return f'{match.group(1)}"data:{mime};base64,{data}"'


# a caret between a letter and a short exponent (C^Φ, s^−j, m^2): typeset as superscript
_CARET = re.compile(r"(?<=[^\W_])\^([−-]?[^\W_]{1,3})(?![^\W_])")
_TAG = re.compile(r"(<[^>]*>)")


def superscripts(body: str) -> str:
    """``C^Φ`` → ``C<sup>Φ</sup>`` in the text of an HTML fragment; tags, attributes and
    ``<code>``/``<pre>`` contents are left as they are (a command line keeps its caret)."""
    parts, literal = _TAG.split(body), 0
    for i, part in enumerate(parts):
        if i % 2:  # a tag
            name = re.match(r"</?\s*(\w+)", part)
            if name and name.group(1).lower() in ("code", "pre"):
                literal += -1 if part.startswith("</") else 1
        elif not literal:
            parts[i] = _CARET.sub(r"<sup>\1</sup>", part)
    return "".join(parts)


def markdown_to_html(text: str, base: Path, title: str = "linterp report") -> str:
    """A complete HTML page of Markdown ``text``; images relative to ``base`` embedded."""
    from markdown_it import MarkdownIt

    body = superscripts(MarkdownIt("commonmark").enable("table").render(text))
    body = re.sub(r'(<img src=)"([^"]+)"', lambda m: _embed(m, base), body)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        f"{body}\n<script>{_SCRIPT}</script>\n</body>\n</html>\n"
    )


def write_html(markdown_path: str | Path, target: str | Path | None = None) -> Path:
    """Write ``report.html`` beside ``report.md`` (or at ``target``), atomically."""
    src = Path(markdown_path)
    target = Path(target) if target is not None else src.with_suffix(".html")
    text = src.read_text(encoding="utf-8")
    first = next((ln[2:] for ln in text.splitlines() if ln.startswith("# ")), "linterp report")
    page = markdown_to_html(text, src.parent, first)
    with atomic_path(target) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return target
