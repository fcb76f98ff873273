"""Output folders and files: checked before any work, and used by one process at a time.

`output_lock` holds an exclusive lock (``fcntl.flock`` on `LOCK_NAME` inside the folder) for as
long as a suite, a leaderboard, a study or a sweep writes its folder: a second process given
the same folder is refused at once (`OutputError`, exit code 2) instead of overwriting the
first one's work. The lock is the kernel's: it is released when its holder exits, however it
exits (SIGKILL included), so a folder is never left locked.

`check_output_file` and `check_output_folder` refuse an output that cannot be written (a
missing folder, a file where a folder is expected, no permission) before anything runs.

`write_atomic` (and `atomic_path`, for a writer that wants a file name, e.g. a figure's
``savefig``) writes a file whole or not at all: to ``NAME.part`` beside it, then renamed over
it, so a reader, or a kill mid-write, sees the old file or the new one, never half of one.
`write_csv` and `append_csv` are the tables' writers (`csv_cell`: one cell's text; `md_cell`:
one cell of a Markdown table).

`clean_stale` removes what a killed mjchain left beside an output (a run folder's
``.NAME.tmp-PID-N`` being built, a replaced one's ``.NAME.old-PID-N``, a video's
``.NAME.tmp-PID.mp4``): only those names, only for a PID that is no longer a live process
(a folder locked by `output_lock` is cleaned whole by its holder).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .errors import MjchainError

__all__ = [
    "LOCK_NAME",
    "PART_SUFFIX",
    "OutputError",
    "append_csv",
    "atomic_path",
    "check_output_file",
    "check_output_folder",
    "clean_stale",
    "csv_cell",
    "csv_text",
    "md_cell",
    "output_lock",
    "write_atomic",
    "write_csv",
    "write_json",
]

LOCK_NAME = ".mjchain.lock"
PART_SUFFIX = ".part"  # a file being written: renamed to its name when whole

MSG_LOCKED = (
    "{path}: output folder in use by another mjchain process{who}; wait for it to finish, "
    "or give another --out"
)
MSG_UNWRITABLE = "{path}: cannot be written: {reason}"


class OutputError(MjchainError):
    """An output cannot be used: exists without --force, cannot be written, or is in use."""


_TEMPORARY = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>\d+)(?:-\d+)?$")


def _alive(pid: int) -> bool:
    """Whether ``pid`` is a live process (one of another user's included)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True
    return True


def clean_stale(path: Path | str) -> list[Path]:
    """Remove the temporaries a killed mjchain process left beside the output ``path`` (a run
    folder, or a video file): ``.NAME.tmp-PID-N`` (a run folder it was building),
    ``.STEM.tmp-PIDSUFFIX`` (a video it was encoding) and ``.NAME.old-PID-N`` (a run folder
    it was replacing: put back as ``path`` if ``path`` is missing, the kill having come
    between its two renames), of a PID no live process has. The paths removed."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    removed = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for p in entries:
        name, suffix = p.name, ""
        if path.suffix and name.endswith(path.suffix) and p.is_file():  # a video's
            name, suffix = name[: -len(path.suffix)], path.suffix
        m = _TEMPORARY.match(name)
        if m is None or _alive(int(m["pid"])):
            continue
        if m["name"] != (path.stem if suffix else path.name):
            continue
        try:
            if m["kind"] == "old" and not path.exists() and p.is_dir():
                p.rename(path)
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
            removed.append(p)
        except OSError:
            pass
    return removed


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def check_output_folder(path: Path | str) -> Path:
    """``path`` if it is a folder, or can be made one, that this process can write in.

    Nothing is created: the nearest existing ancestor must be a writable folder (a file there,
    e.g. ``--out results.csv/sub``, is refused)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(MSG_UNWRITABLE.format(path=path, reason="expected a folder, got a file"))
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise OutputError(
            MSG_UNWRITABLE.format(path=path, reason=f"expected a folder, got a file ({probe})")
        )
    _probe_write(probe, path)
    return path


def check_output_file(path: Path | str) -> Path:
    """``path`` if a file can be written there: its folder exists and is writable, and it is
    not a folder itself."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(MSG_UNWRITABLE.format(path=path, reason="expected a file, got a folder"))
    parent = path.parent
    if not parent.is_dir():
        reason = "expected an existing folder, got none"
        if parent.exists():
            reason = f"expected a folder, got a file ({parent})"
        raise OutputError(MSG_UNWRITABLE.format(path=path, reason=reason))
    _probe_write(parent, path)
    return path


def _probe_write(folder: Path, target: Path) -> None:
    """Create and remove a file in ``folder`` (permission bits do not tell for root, a read-only
    file system or a full quota)."""
    probe = folder / f".mjchain-probe-{os.getpid()}-{time.monotonic_ns()}"
    try:
        probe.touch(exist_ok=False)
        probe.unlink()
    except OSError as exc:
        raise OutputError(MSG_UNWRITABLE.format(path=target, reason=_reason(exc))) from None


_HELD: dict[str, list] = {}  # realpath → [fd, depth]: a process may re-enter its own lock


@contextmanager
def output_lock(folder: Path | str) -> Iterator[Path]:
    """Hold ``folder`` (created if missing) exclusively while the block runs.

    Raises `OutputError` at once if another process holds it, or if it cannot be created. A
    folder this call created and that holds only the lock file at the end is removed (a run
    refused after the lock, e.g. for a bad scenario, leaves nothing behind). Re-entrant within
    a process (a command that locks, then calls a library function that locks).
    """
    import fcntl

    folder = check_output_folder(folder)
    key = os.path.realpath(folder)
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield folder
        finally:
            _HELD[key][1] -= 1
        return
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(MSG_UNWRITABLE.format(path=folder, reason=_reason(exc))) from None
    lock = folder / LOCK_NAME
    fd = _acquire(lock, folder, fcntl)
    _HELD[key] = [fd, 1]
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield folder
    finally:
        del _HELD[key]
        try:
            if created and [p.name for p in folder.iterdir()] == [LOCK_NAME]:
                lock.unlink()
                folder.rmdir()
        except OSError:
            pass
        os.close(fd)  # releases the lock


def _acquire(lock: Path, folder: Path, fcntl) -> int:
    """An fd holding the exclusive lock of ``lock`` (the file the name points to now)."""
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OutputError(MSG_UNWRITABLE.format(path=folder, reason=_reason(exc))) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            who = _holder(fd)
            os.close(fd)
            raise OutputError(MSG_LOCKED.format(path=folder, who=who)) from None
        try:  # the holder before us may have removed the file: lock the one in the folder
            if os.stat(lock).st_ino == os.fstat(fd).st_ino:
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)
    raise OutputError(MSG_LOCKED.format(path=folder, who=""))


def _holder(fd: int) -> str:
    try:
        pid = int(os.pread(fd, 32, 0).decode().strip() or 0)
    except (OSError, ValueError):
        pid = 0
    return f" (pid {pid})" if pid else ""


# --------------------------------------------------------------------------- writing


@contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """A temporary name beside ``path`` (``NAME.part``) for the block to write; renamed to
    ``path`` when the block ends, removed if it raises. The name does not end in the file's
    own suffix: a writer that picks the format by it must be told (``savefig(format=...)``)."""
    path = Path(path)
    tmp = path.with_name(path.name + PART_SUFFIX)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: Path | str, data: str | bytes) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` whole or not at all (`atomic_path`)."""
    with atomic_path(path) as tmp:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data, encoding="utf-8")
    return Path(path)


def write_json(path: Path | str, data: Any) -> Path:
    """``data`` as strict JSON (no NaN), indented, whole or not at all."""
    return write_atomic(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def csv_cell(v: Any) -> Any:
    """One value as a CSV cell: None empty, a dict or list as JSON, a bool ``true``/``false``,
    numbers at full precision (their repr) and strings as they are."""
    if v is None:
        return ""
    if isinstance(v, dict | list):
        return json.dumps(v)
    if isinstance(v, bool):
        return str(v).lower()
    return v


def md_cell(v: Any, none: str = "") -> str:
    """One value as a Markdown table's cell: ``none`` for None, floats to 6 significant
    digits, anything else as ``str`` (a ``|`` escaped)."""
    if v is None:
        return none
    text = f"{v:.6g}" if isinstance(v, float) else str(v)
    return text.replace("|", "\\|")


def csv_text(columns: Sequence[str], rows: Iterable[dict[str, Any]], header: bool = True) -> str:
    """``rows`` as CSV text of ``columns`` (`csv_cell`; other keys left out)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n", extrasaction="ignore")
    if header:
        w.writeheader()
    for r in rows:
        w.writerow({k: csv_cell(r.get(k)) for k in columns})
    return buf.getvalue()


def write_csv(path: Path | str, columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> Path:
    """A CSV table with its header, whole or not at all."""
    return write_atomic(path, csv_text(columns, rows))


def append_csv(path: Path | str, columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> None:
    """Rows appended to the CSV table ``path`` in one write, without a header (a kill mid-write
    leaves at most its last line cut: a reader drops a line without its newline)."""
    with open(path, "a", newline="", encoding="utf-8") as f:
        f.write(csv_text(columns, rows, header=False))
        f.flush()
