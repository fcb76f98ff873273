"""What a report page holds, as data: sections of tables, figures, text and run cards.

The readers (`mjchain.report.folders`, `boards`, `studies`) fill these frozen records from a
results folder; the Jinja2 templates (``templates/``) are the only place that turns them into
HTML. A table cell carries its shown text and its sort key (a number where the column is
numeric), so the page's script sorts by value, never by text.
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "PICTURE_TYPES",
    "Cell",
    "Figure",
    "Image",
    "Page",
    "Provenance",
    "RunCard",
    "Section",
    "Table",
    "Text",
    "cell",
    "image_file",
    "number",
]


@dataclass(frozen=True)
class Cell:
    """One table cell: ``text`` as shown, ``sort`` its key (a float for a numeric column,
    else the text), ``strong`` marks a best value, ``note`` a title shown on hover."""

    text: str
    sort: float | str | None = None
    strong: bool = False
    note: str = ""

    @property
    def key(self) -> str:
        """The ``data-sort`` attribute: a number as repr text, '' for no value."""
        if self.sort is None:
            return ""
        if isinstance(self.sort, float):
            return "" if math.isnan(self.sort) else repr(self.sort)
        return str(self.sort)


@dataclass(frozen=True)
class Table:
    """A sortable table: ``headers`` (one per column), ``numeric`` the columns sorted as
    numbers, ``rows`` of `Cell`."""

    id: str
    caption: str
    headers: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    numeric: tuple[bool, ...] = ()
    kind: str = "table"

    def __post_init__(self) -> None:
        for r in self.rows:
            if len(r) != len(self.headers):
                raise ValueError(
                    f"table {self.id}: a row of {len(r)} cells, {len(self.headers)} headers"
                )
        if not self.numeric:
            object.__setattr__(self, "numeric", tuple(False for _ in self.headers))


@dataclass(frozen=True)
class Figure:
    """A matplotlib figure as inline SVG markup (``svg``, from `mjchain.report.figures`),
    with its ``alt`` text (the SVG's accessible name) and ``caption``."""

    svg: str
    alt: str
    caption: str = ""
    kind: str = "figure"


@dataclass(frozen=True)
class Image:
    """A picture file of the folder (PNG, GIF) embedded as a data URI."""

    src: str
    alt: str
    caption: str = ""
    kind: str = "image"


@dataclass(frozen=True)
class Text:
    """A paragraph (``pre``: preformatted); plain text, escaped by the template."""

    text: str
    pre: bool = False
    heading: bool = False
    kind: str = "text"


@dataclass(frozen=True)
class RunCard:
    """One run of a run or suite folder: per mode its status and message, its figures (a
    `Table`), the figure from its log or its committed picture, and its log."""

    name: str
    title: str
    modes: tuple[dict[str, str], ...]
    figures: Table
    log: str | None  # the log's path relative to the report, None when absent
    log_missing: str  # where it would be, when absent
    picture: Figure | Image | None = None
    warnings: tuple[str, ...] = ()
    kind: str = "run"


@dataclass(frozen=True)
class Section:
    id: str
    title: str
    blocks: tuple[Any, ...]
    intro: str = ""


@dataclass(frozen=True)
class Provenance:
    """Where the results come from: ``rows`` of (label, value) shown in a table."""

    rows: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class Page:
    title: str
    kind: str  # run, suite, leaderboard, sweep, study
    folder: str
    summary: str
    sections: tuple[Section, ...]
    provenance: Provenance
    foxglove: bool = False  # the page links run logs: say how to open one in Foxglove


def number(v: Any) -> float | None:
    """``v`` as a float when it is a number (bool excluded) or numeric text, else None."""
    if isinstance(v, bool) or v is None:
        return None
    if isinstance(v, int | float):
        return float(v)
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return None
    return None


def _fmt(v: float) -> str:
    if math.isinf(v):
        return "never" if v > 0 else "-inf"
    if v == int(v) and abs(v) < 1e6:
        return str(int(v))
    return f"{v:.3g}"


def cell(v: Any, *, strong: bool = False, suffix: str = "", none: str = "—") -> Cell:
    """A cell for a value: numbers shown to 3 significant digits and sorted by value,
    text as it is, None as ``none`` (sorted last)."""
    x = number(v) if not isinstance(v, str) else None
    if x is not None and not math.isnan(x):
        return Cell(_fmt(x) + suffix, x, strong)
    if v is None or (isinstance(v, float) and math.isnan(v)) or v == "":
        return Cell(none, None, strong)
    return Cell(str(v) + suffix, str(v), strong)


PICTURE_TYPES = (".png", ".gif", ".jpg", ".jpeg")
_MIME = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


def image_file(path: Path, alt: str, caption: str = "") -> Image:
    """The picture at ``path`` embedded (base64 data URI)."""
    mime = _MIME[path.suffix.lower()]
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return Image(f"data:{mime};base64,{data}", alt, caption)
