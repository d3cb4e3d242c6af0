"""Markdown tables that render: escaped cells and a column-count check.

A GitHub-flavoured Markdown table is read as raw text as soon as one of its rows has a
different number of cells from its separator line, and an unescaped ``|`` inside a cell
(``|e|``) starts a new cell. :func:`cell` escapes what a cell holds; :func:`table_problems`
lists every table of a text whose rows disagree with its header, the check the tests run
over each generator's output and over the committed Markdown files.
"""

from __future__ import annotations

import re

__all__ = ["cell", "split_row", "table_problems"]

_SEPARATOR = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$")


def cell(text: object) -> str:
    """``text`` as one table cell: every ``|`` not yet escaped becomes ``\\|``."""
    return re.sub(r"(?<!\\)\|", r"\\|", str(text))


def split_row(line: str) -> list[str]:
    """The cells of one table line: split on ``|`` not preceded by a backslash, the
    optional outer pipes dropped (GFM counts an escaped pipe inside a code span as text)."""
    body = line.strip()
    body = body[1:] if body.startswith("|") else body
    body = body[:-1] if body.endswith("|") and not body.endswith("\\|") else body
    return re.split(r"(?<!\\)\|", body)


def table_problems(text: str) -> list[str]:
    """One line per table row of ``text`` whose cell count differs from its table's
    separator line (``line N: 10 cells, separator has 8``); empty when every table renders.
    Fenced code blocks are skipped."""
    problems, lines, fenced = [], text.splitlines(), False
    for i, line in enumerate(lines):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if fenced or i == 0 or not _SEPARATOR.match(line.strip()) or "|" not in line:
            continue
        want = len(split_row(line))
        j = i - 1
        rows = [(j, lines[j])]
        j = i + 1
        while j < len(lines) and lines[j].strip().startswith("|"):
            rows.append((j, lines[j]))
            j += 1
        for k, row in rows:
            got = len(split_row(row))
            if got != want:
                problems.append(f"line {k + 1}: {got} cells, separator has {want}")
    return problems
