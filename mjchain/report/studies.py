"""A sweep (``sweep.json``, ``runs.csv``) and a study folder as pages.

A sweep: its counts, per parameter the figures against it (a dict-valued axis such as
``robot.start`` split into its numeric parts; a non-numeric one, such as ``controller``,
groups the runs instead), a summary table per group and mode, and every run when there are
few enough. A study: its notes and pictures (`mjchain.report.folders.other_files`), its CSV
tables, and each sweep of its subfolders as a section.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from . import figures as fg
from .folders import MAX_TABLE_ROWS, _csv_table, other_files, provenance, read_csv, read_json
from .page import Cell, Page, Section, Table, Text, cell, image_file

__all__ = ["SWEEP_FIGURES", "study_page", "sweep_page", "sweep_sections"]

SWEEP_FIGURES = (
    ("final_position_error", "final position error (m)", True),
    ("peaking_onset", "peaking onset (s)", False),
    ("rms_position_error", "RMS position error (m)", True),
    ("saturated_ticks", "saturated ticks", False),
)
_ORDER = ("run", "point", "seed", "mode", "status")


def _parse(v: Any) -> Any:
    if isinstance(v, str) and v[:1] in "{[":
        try:
            return json.loads(v)
        except ValueError:
            return v
    return v


def _axes(rows: list[dict[str, Any]], names: list[str]) -> tuple[list[str], list[str]]:
    """Split the sweep's axes: numeric ones (a dict value's numeric entries as
    ``axis.key``) are written into the rows as floats; the others become the row's
    ``group`` label (a dict by its ``kind`` where it has one)."""
    numeric: list[str] = []
    categorical: list[str] = []
    for a in names:
        values = [_parse(r.get(a)) for r in rows]
        if all(isinstance(v, float | int) and not isinstance(v, bool) for v in values):
            numeric.append(a)
        elif all(isinstance(v, dict) for v in values) and not any("kind" in v for v in values):
            keys = [k for k in values[0] if all(isinstance(v.get(k), int | float) for v in values)]
            for r, v in zip(rows, values, strict=True):
                for k in keys:
                    r[f"{a}.{k}"] = float(v[k])
            numeric += [f"{a}.{k}" for k in keys]
        else:
            categorical.append(a)
            for r, v in zip(rows, values, strict=True):
                r[f"{a}:label"] = str(v.get("kind", v)) if isinstance(v, dict) else str(v)
    for r in rows:
        r["group"] = ", ".join(r[f"{a}:label"] for a in categorical) or "all runs"
    return numeric, categorical


def _pct(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q))


def _summary_table(rows, groups, modes, figures, tid) -> Table:
    body = []
    for g in groups:
        for m in modes:
            sel = [r for r in rows if r["group"] == g and r["mode"] == m]
            if not sel:
                continue
            ok = sum(r.get("status") == "ok" for r in sel)
            cells = [cell(g), cell(m), cell(float(len(sel))), cell(float(ok))]
            for key, _, _ in figures:
                v = np.array(
                    [r[key] for r in sel if isinstance(r.get(key), float) and math.isfinite(r[key])]
                )
                if len(v):
                    text = f"{np.median(v):.3g} [{_pct(v, 5):.3g}, {_pct(v, 95):.3g}]"
                    cells.append(Cell(text, float(np.median(v))))
                else:
                    cells.append(Cell("—", None))
                cells.append(cell(float(len(v)), none="0"))
            body.append(tuple(cells))
    headers = ["group", "mode", "runs", "ended ok"]
    for _, label, _ in figures:
        headers += [f"{label}: median [5–95 %]", "runs with it"]
    numeric = (False, False, True, True) + (True,) * (2 * len(figures))
    return Table(
        tid,
        "per group and mode: the median and 5–95 % of each figure",
        tuple(headers),
        tuple(body),
        numeric,
    )


def sweep_sections(folder: Path, prefix: str, title: str | None = None) -> list[Section]:
    """The sections of the sweep in ``folder`` (ids prefixed with ``prefix``)."""
    meta = read_json(folder / "sweep.json")
    rows = read_csv(folder / "runs.csv")
    for r in rows:  # runs.csv holds the message and the axes as text: keep text columns text
        for k, v in list(r.items()):
            if k == "message" and v is not None:
                r[k] = str(v)
    axis_names = [str(a) for a in meta.get("axes") or []]
    numeric, categorical = _axes(rows, axis_names)
    modes = [m for m in ("ideal", "sampled", "mujoco") if any(r.get("mode") == m for r in rows)]
    modes += sorted({str(r.get("mode")) for r in rows} - set(modes))
    groups = list(dict.fromkeys(r["group"] for r in rows))
    figures = [f for f in SWEEP_FIGURES if any(isinstance(r.get(f[0]), float) for r in rows)]
    name = str(meta.get("name") or folder.name)
    counts = meta.get("counts") or {}
    text = (
        f"{meta.get('runs')} runs at {meta.get('points')} grid points"
        f" (axes: {', '.join(axis_names) or 'seeds only'}), modes {', '.join(modes)};"
        f" statuses: {json.dumps(counts)}; wall time {cell(meta.get('wall_time')).text} s."
        f" Made by: mjchain sweep {meta.get('file')}."
    )
    description = str((meta.get("sweep") or {}).get("description") or "")
    blocks: list[Any] = [Text(description)] if description else []
    blocks.append(Text(text))
    if figures and rows:
        blocks.append(_summary_table(rows, groups, modes, figures, f"{prefix}-summary"))
        group = "group" if categorical else None
        for j, x in enumerate(numeric):
            fig = fg.against(
                rows,
                x=x,
                x_label=x,
                group=group,
                groups=groups if group else ["all runs"],
                modes=modes,
                figures=figures,
                title=f"{name}: the figures against {x}",
            )
            blocks.append(
                fg.svg(
                    fig,
                    f"{prefix}-x{j}",
                    f"{name}: " + ", ".join(f[1] for f in figures) + f" against {x}, per mode",
                )
            )
        if not numeric:
            fig = fg.strip(
                rows,
                group="group",
                groups=groups,
                modes=modes,
                figures=figures,
                title=f"{name}: {len(rows)} runs",
            )
            blocks.append(
                fg.svg(
                    fig,
                    f"{prefix}-strip",
                    f"{name}: " + ", ".join(f[1] for f in figures) + " over the runs, per mode",
                )
            )
    if (folder / "figure.png").is_file():
        blocks.append(
            image_file(
                folder / "figure.png",
                f"{name}: the sweep's own figure",
                "figure.png, made by mjchain sweep",
            )
        )
    if len(rows) <= MAX_TABLE_ROWS:
        columns = [(k, k) for k in _ORDER if rows and k in rows[0]]
        columns += [(a, a) for a in numeric]
        columns += [(f"{a}:label", a) for a in categorical]
        columns += [(k, k) for k, _, _ in figures] + [("message", "message")]
        blocks.append(_csv_table(f"{prefix}-runs", f"{name}: every run (runs.csv)", rows, columns))
    else:
        blocks.append(
            Text(f"{len(rows)} rows: runs.csv holds every run; the table above summarises them.")
        )
    return [Section(prefix, title or f"Sweep: {name}", tuple(blocks))]


def sweep_page(folder: Path, out_dir: Path, command: str | None) -> Page:
    meta = read_json(folder / "sweep.json")
    sections = sweep_sections(folder, "sweep") + other_files(folder, out_dir, skip={"figure.png"})
    extra = [(f"versions.{k}", str(v)) for k, v in (meta.get("versions") or {}).items()]
    extra += [
        ("made by", f"mjchain sweep {meta.get('file')}"),
        ("sweep file", f"{meta.get('file')} (sha256 {meta.get('sha256')})"),
        ("jobs", str(meta.get("jobs"))),
        ("wall time (s)", cell(meta.get("wall_time")).text),
    ]
    return Page(
        title=f"mjchain sweep: {meta.get('name') or folder.name}",
        kind="sweep",
        folder=str(folder),
        summary=f"{meta.get('runs')} runs, {meta.get('rows')} rows.",
        sections=tuple(sections),
        provenance=provenance(folder, "sweep", command, extra),
    )


def study_page(folder: Path, out_dir: Path, command: str | None) -> Page:
    sections = other_files(folder, out_dir)
    for i, csv_path in enumerate(sorted(folder.glob("*.csv"))):
        rows = read_csv(csv_path)
        if rows and len(rows) <= MAX_TABLE_ROWS:
            columns = [(k, k) for k in rows[0]]
            sections.append(
                Section(
                    f"csv-{i}",
                    csv_path.name,
                    (_csv_table(f"csv{i}", csv_path.name, rows, columns),),
                )
            )
    subs = sorted(
        p for p in folder.iterdir() if (p / "sweep.json").is_file() and (p / "runs.csv").is_file()
    )
    for i, sub in enumerate(subs):
        sections += sweep_sections(sub, f"sweep{i}", f"Sweep: {sub.name}")
    versions: dict[str, Any] = defaultdict(set)
    for sub in subs:
        for k, v in (read_json(sub / "sweep.json").get("versions") or {}).items():
            versions[k].add(str(v))
    extra = [(f"versions.{k} (its sweeps)", ", ".join(sorted(v))) for k, v in versions.items()]
    return Page(
        title=f"mjchain study: {folder.name}",
        kind="study",
        folder=str(folder),
        summary=f"{len(sections)} sections" + (f", {len(subs)} sweeps" if subs else "") + ".",
        sections=tuple(sections),
        provenance=provenance(folder, "study", command, extra),
    )
