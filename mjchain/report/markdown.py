"""A results folder's Markdown notes (``summary.md``, ``README.md``, ``claims.md``) as page
blocks: headings and paragraphs as text, tables as sortable `Table`s, pictures embedded.

Only what mjchain's own notes use is read: ``#`` headings, ``|``-tables, ``- `` list items,
``![alt](file)`` lines and paragraphs. Inline markup is dropped (``**``, backticks; a link
keeps its text): the template escapes every text, so a note cannot inject markup.
"""

from __future__ import annotations

import re
from pathlib import Path

from .page import PICTURE_TYPES, Cell, Table, Text, image_file

__all__ = ["leading_number", "markdown_blocks", "plain"]

_IMAGE = re.compile(r"^!\[([^\]]*)\]\(([^)\s]+)\)\s*$")
_LINK = re.compile(r"!?\[([^\]]*)\]\([^)]*\)")
_NUMBER = re.compile(r"^[^\d+\-.]{0,3}([+\-]?(?:\d+\.?\d*|\.\d+)(?:e[+\-]?\d+)?)", re.I)


def plain(text: str) -> str:
    """``text`` without Markdown's inline markup (a link keeps its text)."""
    return _LINK.sub(r"\1", text).replace("**", "").replace("`", "").replace("\\|", "|")


def leading_number(text: str) -> float | None:
    """The number a table cell starts with (``"25.32 s"``, ``"14.2 (diverged 42.34 s)"``,
    after at most three other characters: ``"≤ 0.1"``), None for a cell that starts with
    none (``"none"``, ``"—"``)."""
    m = _NUMBER.match(text.strip())
    return float(m.group(1)) if m else None


def _split(line: str) -> list[str]:
    inner = line.strip().strip("|")
    cells = re.split(r"(?<!\\)\|", inner)
    return [plain(c.strip()) for c in cells]


def _table(lines: list[str], tid: str, caption: str) -> Table:
    headers = _split(lines[0])
    body = [_split(x) for x in lines[2:]]
    body = [(r + [""] * len(headers))[: len(headers)] for r in body]
    numeric = tuple(
        sum(leading_number(r[i]) is not None for r in body) > len(body) / 2
        for i in range(len(headers))
    )
    rows = tuple(
        tuple(Cell(t, leading_number(t) if n else t) for t, n in zip(r, numeric, strict=True))
        for r in body
    )
    return Table(tid, caption, tuple(headers), rows, numeric)


def markdown_blocks(path: Path, prefix: str) -> tuple[list, set[str]]:
    """The blocks of the note at ``path`` and the names (relative to its folder) of the
    pictures it embeds."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list = []
    pictures: set[str] = set()
    para: list[str] = []
    heading = path.name

    def flush() -> None:
        if para:
            blocks.append(Text(plain(" ".join(para))))
            para.clear()

    i = 0
    while i < len(lines):
        line = lines[i]
        s = line.strip()
        if s.startswith("|") and i + 1 < len(lines) and set(lines[i + 1].strip()) <= set("|-: "):
            flush()
            j = i
            while j < len(lines) and lines[j].strip().startswith("|"):
                j += 1
            blocks.append(_table(lines[i:j], f"{prefix}-t{len(blocks)}", heading))
            i = j
            continue
        m = _IMAGE.match(s)
        if m:
            flush()
            target = (path.parent / m.group(2)).resolve()
            inside = target.is_relative_to(path.parent.resolve())
            if inside and target.is_file() and target.suffix.lower() in PICTURE_TYPES:
                blocks.append(image_file(target, m.group(1) or target.name, m.group(2)))
                pictures.add(Path(m.group(2)).as_posix())
            else:
                blocks.append(Text(f"[picture {m.group(2)}: not in this folder]"))
        elif s.startswith("#"):
            flush()
            heading = plain(s.lstrip("#").strip())
            blocks.append(Text(heading, heading=True))
        elif s.startswith("- ") or s.startswith("* "):
            flush()
            para.append(s[2:])
            flush()
        elif s.startswith("```"):
            flush()
            j = i + 1
            while j < len(lines) and not lines[j].strip().startswith("```"):
                j += 1
            blocks.append(Text("\n".join(lines[i + 1 : j]), pre=True))
            i = j + 1
            continue
        elif not s:
            flush()
        else:
            para.append(s)
        i += 1
    flush()
    return blocks, pictures
