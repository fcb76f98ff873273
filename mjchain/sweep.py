"""Running sweeps: thousands of runs of a sweep file's grid points × seeds (design §9).

The file, its validation and its expansion into runs are `mjchain.sweepfile` (`load_sweep`,
`Sweep`, re-exported here). `run_sweep` runs every grid point × seed in every mode: the
``sampled`` and ``mujoco`` runs advance together in batches (`mjchain.batch`), the ``ideal``
runs (and any run the batched engines do not implement, `mjchain.batch.not_batched`) one per
worker process, and with ``dask`` the chunks go to a `dask.distributed` scheduler. It writes
``DIR/runs.csv`` (one row per run and mode), ``DIR/sweep.json`` (the sweep, versions, counts,
wall times) and ``DIR/figure.png``. SIGINT/SIGTERM stop it as they stop a suite: the runs going end
``interrupted``, the rest are not started, the tables are written, and ``resume=True`` runs
only the rows that are missing or interrupted. The pool, the signal path, the progress display
and the resume rule are those of a suite (`mjchain.jobs`).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import MSG_ARGUMENT, ArgumentError, check_int, check_modules, check_path
from .jobs import (
    CHUNK_RUNS,
    Chunk,
    Progress,
    keeps,
    not_run,
    run_chunk,
    run_chunks,
    stopping,
    with_seed,
)
from .jobs import plan_chunks as plan_jobs
from .outputs import append_csv, csv_cell, write_csv, write_json
from .scenario import Scenario
from .summary import FLAT_FIGURES
from .sweepfile import MAX_RUNS, Sweep, SweepError, SweepFile, SweepPoint, load_sweep

__all__ = [
    "CHUNK_RUNS",
    "DASK_TIMEOUT",
    "MAX_RUNS",
    "RUN_COLUMNS",
    "Sweep",
    "SweepError",
    "SweepFile",
    "SweepResult",
    "check_dask_address",
    "load_sweep",
    "run_chunk",
    "run_sweep",
]

SWEEP_FORMAT = 1

# a row's columns: the run, its point (the axes' columns go after it), seed and mode, how it
# ended, the figures every run gets (`mjchain.summary.FLAT_FIGURES`), its message
RUN_COLUMNS = ("run", "point", "seed", "mode", "status", "end_time", *FLAT_FIGURES, "message")


_INT_COLUMNS = ("saturated_ticks", "over_limit_ticks")


# --------------------------------------------------------------------------- running


def plan_chunks(
    sweep: Sweep, todo: set[tuple[int, str]], chunk_runs: dict[str, int] | None = None
) -> list[Chunk]:
    """The runs ``todo`` ((run, mode) pairs) grouped into batches of one key, in run order
    (`mjchain.jobs.plan_chunks`; a chunk's items are ``(run, point, seed)``)."""
    entries = [
        (item, mode, item[1].scenario, item[2])
        for mode in sweep.modes
        for item in sweep.runs()
        if (item[0], mode) in todo
    ]
    return plan_jobs(entries, chunk_runs or CHUNK_RUNS)


@dataclass
class SweepResult:
    rows: list[dict[str, Any]] = field(default_factory=list)
    interrupted: bool = False
    wall_time: float = 0.0
    batch_wall_time: dict[str, float] = field(default_factory=dict)
    kept: int = 0
    info: dict[str, Any] = field(default_factory=dict)


def _read_rows(out_dir: Path, sweep: Sweep) -> dict[tuple[int, str], dict[str, Any]]:
    """The rows of a previous run of the same sweep that finished (``ok``, ``diverged``,
    ``stalled``), from ``runs.csv``: what is on disk counts, however the run ended.

    ``sweep.json`` (written when a sweep starts, rewritten when it ends) names the sweep file
    and base scenario the rows came from (their hashes): another sweep's rows are not kept
    (the resume rule, `mjchain.jobs.keeps`). Without it (a folder of an older mjchain killed
    before its end), the rows are kept if ``runs.csv`` has this sweep's columns and each row
    this run's point, seed and axis values. A last line cut off by a kill mid-write is left out.
    """
    try:
        info = json.loads((out_dir / "sweep.json").read_text())
    except FileNotFoundError:
        info = None
    except (OSError, ValueError):
        return {}
    identity = {"format": SWEEP_FORMAT, "sha256": sweep.sha256, "base_sha256": _base_sha(sweep)}
    if info is not None and not isinstance(info, dict):
        return {}
    on_disk = info if info is not None else identity  # (without it: the rows' own values tell)
    try:
        text = (out_dir / "runs.csv").read_text()
    except (OSError, ValueError):
        return {}
    if not text.endswith("\n"):  # a row cut off mid-write
        text = text[: text.rfind("\n") + 1]
    reader = csv.DictReader(io.StringIO(text))
    columns = _columns(sweep)
    if info is None and reader.fieldnames != columns:
        return {}
    runs = {run: (point, seed) for run, point, seed in sweep.runs()}
    kept = {}
    for r in reader:
        try:
            run, mode = int(r["run"]), r["mode"]
            point, seed = runs[run]
            if not keeps(on_disk, identity, [r["status"]]) or mode not in sweep.modes:
                continue
            if int(r["point"]) != point.index or int(r["seed"]) != seed:
                continue
            if info is None and any(r[a] != str(csv_cell(v)) for a, v in point.values.items()):
                continue
            outcome: dict[str, Any] = {
                "status": r["status"],
                "end_time": float(r["end_time"]),
                "message": r.get("message", ""),
            }
            for k in FLAT_FIGURES:
                v = r[k]  # (a row of an older runs.csv without the column runs again)
                outcome[k] = None if v == "" else int(v) if k in _INT_COLUMNS else float(v)
        except (KeyError, ValueError, TypeError, AttributeError):
            continue
        kept[(run, mode)] = _row(sweep, run, point, seed, mode, outcome)
    return kept


def _base_sha(sweep: Sweep) -> str:
    return hashlib.sha256(sweep.base_path.read_bytes()).hexdigest()


def _columns(sweep: Sweep) -> list[str]:
    return [*RUN_COLUMNS[:2], *sweep.axes, *RUN_COLUMNS[2:]]


def _row(sweep: Sweep, run: int, point: SweepPoint, seed: int, mode: str, outcome) -> dict:
    row: dict[str, Any] = {"run": run, "point": point.index, "seed": seed, "mode": mode}
    row.update(point.values)
    row.update(outcome)
    return row


def run_sweep(
    sweep: Sweep,
    out_dir: Path | str,
    *,
    jobs: int | None = None,
    dask: str | None = None,
    resume: bool = False,
    progress: bool = True,
    chunk_runs: dict[str, int] | None = None,
    log_runs: int = 0,
    allow_import: Iterable[str] = (),
) -> SweepResult:
    """Run ``sweep`` into ``out_dir`` (see the module docstring). ``jobs``: threads of the mujoco
    physics and processes of the single runs (default: cores); ``dask``: a scheduler address or
    ``"local"`` (a `LocalCluster` of ``jobs`` single-threaded workers); ``log_runs``: keep the
    full logs (``logs/``) of that many runs per mode, the worst by final position error.

    The folder is locked while the sweep runs (`mjchain.outputs.output_lock`); ``runs.csv``
    gets each chunk's rows appended as they finish and is sorted once at the end; a sweep
    killed at any point resumes (``resume=True``) from the rows on disk. ``allow_import``: the
    modules whose controllers the runs may import beyond the rule of docs/controllers.md
    (`mjchain.sweepfile.Sweep.bind`, before the folder is touched)."""
    out_dir = check_path("out_dir", out_dir)
    sweep = sweep.bind(check_modules("allow_import", allow_import) or None)
    if jobs is not None:
        check_int("jobs", jobs, minimum=1)
    check_int("log_runs", log_runs, minimum=0)
    if dask is not None and not isinstance(dask, str):
        raise ArgumentError(
            MSG_ARGUMENT.format(
                name="dask", expected="a scheduler address or 'local'", got=repr(dask)
            )
        )
    if dask is not None:
        check_dask_address(dask)
    from .outputs import output_lock

    with output_lock(out_dir):
        # connected before the folder is touched: a scheduler that does not answer loses nothing
        client = _dask_client(dask, jobs or os.cpu_count() or 1) if dask is not None else None
        try:
            return _run_sweep(
                sweep, out_dir, jobs, dask, client, resume, progress, chunk_runs, log_runs
            )
        finally:
            if client is not None:
                client.close()
                if client.cluster is not None:
                    client.cluster.close()


def _run_sweep(
    sweep, out_dir, jobs, dask, client, resume, progress, chunk_runs, log_runs
) -> SweepResult:
    """`run_sweep`, its folder locked (and its Dask client connected, if any)."""
    from .runner import versions

    out_dir.mkdir(parents=True, exist_ok=True)
    if not resume:  # a fresh sweep: nothing of an earlier one stays
        import shutil

        for old in ("runs.csv", "sweep.json", "figure.png"):
            (out_dir / old).unlink(missing_ok=True)
        shutil.rmtree(out_dir / "logs", ignore_errors=True)
    jobs = jobs or os.cpu_count() or 1
    columns = _columns(sweep)
    runs = sweep.runs()
    kept = _read_rows(out_dir, sweep) if resume else {}
    todo = {(r, m) for r, _, _ in runs for m in sweep.modes} - set(kept)
    chunks = plan_chunks(sweep, todo, chunk_runs)
    if dask is not None:
        chunks = _split_for_dask(chunks)
    result = SweepResult(kept=len(kept))
    done_rows: dict[tuple[int, str], dict[str, Any]] = dict(kept)
    bar = Progress(len(todo), "runs") if progress else None
    if bar:
        if resume:
            bar.note(f"resuming: {len(kept)} finished row(s) kept")
        bar.note(f"{sweep.spec.name}: {len(todo)} row(s) to run in {len(chunks)} chunk(s)")
    t0 = time.perf_counter()
    walls: dict[str, float] = {}
    finished = [0]
    # on disk before the first chunk: what the rows are of (sweep.json) and the rows kept
    started = {**_identity(sweep), "complete": False, "interrupted": True}
    write_json(out_dir / "sweep.json", started)
    write_csv(out_dir / "runs.csv", columns, _ordered(sweep, done_rows, final=False))

    def record(chunk: Chunk, outcomes, wall: float) -> None:
        walls[chunk.mode] = walls.get(chunk.mode, 0.0) + wall
        new = []
        for (run, point, seed), o in zip(chunk.items, outcomes, strict=True):
            row = _row(sweep, run, point, seed, chunk.mode, o)
            done_rows[(run, chunk.mode)] = row
            new.append(row)
        finished[0] += len(chunk.items)
        if bar:
            bar.show(finished[0], force=True)
        append_csv(out_dir / "runs.csv", columns, new)

    with stopping() as stop:  # SIGINT/SIGTERM: the runs going end interrupted, rows are kept
        try:
            if client is not None:
                _run_dask(client, chunks, record, result, stop)
            else:
                _run_local(chunks, jobs, record, bar, finished, stop)
        except KeyboardInterrupt:  # a run's escape hatch: a second signal while it was written
            pass
        finally:
            if bar:
                bar.close()
    result.interrupted = stop.received is not None
    result.wall_time = time.perf_counter() - t0
    result.batch_wall_time = walls
    result.rows = _ordered(sweep, done_rows, final=True)
    result.interrupted = result.interrupted or any(
        r["status"] == "interrupted" for r in result.rows
    )
    write_csv(out_dir / "runs.csv", columns, result.rows)
    counts: dict[str, dict[str, int]] = {}
    for r in result.rows:
        c = counts.setdefault(r["mode"], {})
        c[r["status"]] = c.get(r["status"], 0) + 1
    ran = len(todo)
    batch = sum(walls.values())
    info = {
        **_identity(sweep),
        "points": len(sweep.points),
        "runs": len(runs),
        "rows": len(result.rows),
        "rows_run": ran,
        "rows_kept": len(kept),
        "counts": counts,
        "interrupted": result.interrupted,
        "wall_time": result.wall_time,
        "batch_wall_time": walls,
        "batch_rows_per_second": ran / batch if batch > 0 else None,
        "jobs": jobs,
        "dask": dask,
        "dask_workers": result.info.get("dask_workers"),
        # from the first chunk sent to the last result (the cluster's start-up excluded)
        "dask_wall_time": result.info.get("dask_wall_time"),
        "chunk_runs": chunk_runs or CHUNK_RUNS,
        "versions": versions(),
    }
    result.info = info
    write_json(out_dir / "sweep.json", info)
    if not result.interrupted and result.rows:
        from .plots_sweep import plot_sweep

        plot_sweep(sweep, result.rows, out_dir / "figure.png")
        if log_runs:
            info["logs"] = write_logs(sweep, result.rows, out_dir, log_runs)
            write_json(out_dir / "sweep.json", info)
    return result


def _identity(sweep: Sweep) -> dict[str, Any]:
    """What ``sweep.json`` says its rows are of: the sweep file and base scenario (hashes)."""
    return {
        "format": SWEEP_FORMAT,
        "name": sweep.spec.name,
        "file": str(sweep.path),
        "sha256": sweep.sha256,
        "base": os.path.relpath(sweep.base_path),  # from the current folder
        "base_sha256": _base_sha(sweep),
        "sweep": sweep.spec.model_dump(mode="json"),
        "axes": list(sweep.axes),
        "modes": list(sweep.modes),
    }


def _ordered(sweep: Sweep, rows: dict, final: bool) -> list[dict[str, Any]]:
    out = []
    for run, point, seed in sweep.runs():
        for mode in sweep.modes:
            r = rows.get((run, mode))
            if r is None:
                if not final:
                    continue
                r = _row(sweep, run, point, seed, mode, not_run())
            out.append(r)
    return out


def _run_local(chunks, jobs, record, bar, finished, stop) -> None:
    """The chunks here and in a pool of ``jobs`` processes (`mjchain.jobs.run_chunks`)."""
    run_chunks(chunks, record, jobs=jobs, stop=stop, bar=bar, finished=finished)


def _split_for_dask(chunks: list[Chunk], parts: int = 8) -> list[Chunk]:
    """Batched chunks cut into at least ``parts`` pieces overall (for the workers to share)."""
    total = sum(len(c.items) for c in chunks if not c.single)
    if total == 0:
        return chunks
    size = max(1, math.ceil(total / parts))
    out = []
    for c in chunks:
        if c.single:
            out.append(c)
            continue
        for i in range(0, len(c.items), size):
            out.append(Chunk(c.mode, c.items[i : i + size], c.runs[i : i + size]))
    return out


def _warm_up() -> None:
    import importlib

    for name in ("mjchain.batch", "mjchain.modes.mujoco_mode", "mjchain.runner"):
        importlib.import_module(name)


DASK_TIMEOUT = 10.0  # s: connecting to a scheduler, before a one-line error
_DASK_SCHEMES = ("tcp", "tls", "ucx", "ws", "wss", "inproc")
MSG_DASK = "--dask: expected 'local' or a scheduler address such as tcp://HOST:PORT, got {got!r}"


def check_dask_address(address: Any) -> str:
    """``address`` if it is ``"local"`` or a scheduler address (``tcp://host:port``,
    ``host:port``); else `SweepError` (before anything runs)."""
    import re

    if address == "local":
        return address
    ok = isinstance(address, str) and re.fullmatch(
        rf"(?:(?:{'|'.join(_DASK_SCHEMES)})://)?\[?[A-Za-z0-9_.:-]+?\]?:[0-9]{{1,5}}/?", address
    )
    if not ok:
        raise SweepError(MSG_DASK.format(got=address))
    return address


def _dask_client(address: str, jobs: int):
    """A connected `dask.distributed.Client` (``local``: of a new LocalCluster of ``jobs``
    single-threaded workers). A scheduler that does not answer within `DASK_TIMEOUT` s is a
    `SweepError`."""
    check_dask_address(address)
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SweepError("--dask needs dask.distributed: pip install 'mjchain[dask]'") from None
    if address == "local":
        cluster = LocalCluster(
            n_workers=jobs,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        return Client(cluster)
    try:
        return Client(address, timeout=DASK_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        why = " ".join(str(exc).split()) or type(exc).__name__
        if len(why) > 160:
            why = why[:157] + "..."
        raise SweepError(
            f"--dask {address}: no scheduler answered within {DASK_TIMEOUT:g} s ({why})"
        ) from None


def _run_dask(client, chunks, record, result, stop) -> None:
    """Send the chunks to a connected dask.distributed ``client``, until done or ``stop``
    receives a signal (the chunks sent are cancelled)."""
    from dask.distributed import as_completed

    result.info["dask_workers"] = len(client.scheduler_info()["workers"])
    client.run(_warm_up)  # the workers' imports: start-up, not the sweep's time
    futures = []
    t0 = time.perf_counter()
    try:
        futures = [client.submit(run_chunk, c.mode, c.payload(), 1, pure=False) for c in chunks]
        index = {f.key: c for f, c in zip(futures, chunks, strict=True)}
        finished = as_completed(futures)
        while True:
            with stop.interruptible():  # not while a chunk's rows are written
                f = next(finished, None)
            if f is None:
                break
            outcomes, wall = f.result()
            record(index[f.key], outcomes, wall)
        result.info["dask_wall_time"] = time.perf_counter() - t0
    except KeyboardInterrupt:
        client.cancel(futures)


# --------------------------------------------------------------------------- logs


def write_logs(sweep: Sweep, rows: list[dict], out_dir: Path, n: int) -> list[str]:
    """Run again, as single runs with their MCAP logs (``logs/<run>-<mode>/``), the ``n`` rows
    of each mode with the largest final position error (runs without one first)."""
    from .runner import execute

    written = []
    points = {p.index: p for p in sweep.points}
    for mode in sweep.modes:
        mine = [r for r in rows if r["mode"] == mode]

        def badness(r):
            e = r.get("final_position_error")
            return (r["status"] != "diverged", -(e if e not in (None, "") else math.inf))

        for r in sorted(mine, key=badness)[:n]:
            s = with_seed(points[int(r["point"])].scenario, int(r["seed"]))
            run_dir = out_dir / "logs" / f"run{int(r['run']):05d}-{mode}"
            execute(s, (mode,), run_dir, force=True)
            written.append(str(run_dir.relative_to(out_dir)))
    return written


def scenario_of(sweep: Sweep, run: int) -> Scenario:
    """The single-run scenario of sweep run ``run`` (its point's scenario with its seed)."""
    _, point, seed = sweep.runs()[run]
    return with_seed(point.scenario, seed)
