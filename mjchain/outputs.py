"""Output folders and files: checked before any work, and used by one process at a time.

`output_lock` holds an exclusive lock (``fcntl.flock`` on `LOCK_NAME` inside the folder) for as
long as a suite, a leaderboard, a study or a sweep writes its folder: a second process given
the same folder is refused at once (`OutputError`, exit code 2) instead of overwriting the
first one's work. The lock is the kernel's: it is released when its holder exits, however it
exits (SIGKILL included), so a folder is never left locked.

`check_output_file` and `check_output_folder` refuse an output that cannot be written (a
missing folder, a file where a folder is expected, no permission) before anything runs.
`check_replaceable` is the rule of ``--force`` (and ``--resume``): an existing folder is
replaced or added to only if it is empty or mjchain made it (`made_by_mjchain`: it holds
`LOCK_NAME`, which every suite, sweep, leaderboard, study and rerun leaves in its folder, or
a file only mjchain writes: a run's ``summary.json`` or ``run.mcap``, a suite's
``versions.json``, a sweep's ``sweep.json``, the robots study's ``gap.csv``); any other is
refused (`MSG_NOT_OURS`), whatever the option.

`write_atomic` (and `atomic_path`, for a writer that wants a file name, e.g. a figure's
``savefig``) writes a file whole or not at all: to ``NAME.part`` beside it, then renamed over
it, so a reader, or a kill mid-write, sees the old file or the new one, never half of one.
`write_csv` and `append_csv` are the tables' writers (`csv_cell`: one cell's text; `md_cell`:
one cell of a Markdown table).
"""

from __future__ import annotations

import csv
import io
import json
import os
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
    "check_replaceable",
    "csv_cell",
    "csv_text",
    "made_by_mjchain",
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
MSG_NOT_OURS = (
    "{path}: not replaced: expected an empty folder or one mjchain made (holding "
    + LOCK_NAME
    + ", or a run's summary.json or run.mcap, a suite's versions.json, a board's "
    "submission.json, a sweep's sweep.json or runs.csv), got a folder holding other files "
    "({example}); give another --out"
)
SUMMARY_NAME = "summary.json"
LOG_FILE = "run.mcap"  # `mjchain.log.LOG_NAME` (not imported: mcap is a heavy import)
LOG_PROFILE = b"mjchain"  # `mjchain.log.PROFILE`
MCAP_MAGIC = b"\x89MCAP0\r\n"
ROBOTS_GAP_HEADER = "robot,task,controller,gap_position_rms,"  # `mjchain.studies.robots`'
BOARD_ID = "mjchain-leaderboard:"  # a leaderboard's submission.json: its benchmark.id
# a sweep's runs.csv header (`mjchain.sweep.RUN_COLUMNS`, the grid's axes after "point")
SWEEP_ROWS_HEADER = ("run,point,", ",seed,mode,status,end_time,")


class OutputError(MjchainError):
    """An output cannot be used: exists without --force, cannot be written, or is in use."""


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


def _mjchain_log(path: Path) -> bool:
    """Whether ``path`` is a regular file that starts as an mjchain MCAP log does: the MCAP
    magic, then a header record whose profile is ``mjchain`` (`mjchain.log.PROFILE`)."""
    if not path.is_file() or path.is_symlink():
        return False
    try:
        with open(path, "rb") as f:
            head = f.read(8 + 1 + 8 + 4 + len(LOG_PROFILE))
    except OSError:
        return False
    profile = len(LOG_PROFILE).to_bytes(4, "little") + LOG_PROFILE
    return head[:9] == MCAP_MAGIC + b"\x01" and head[17:] == profile


def _json_object(path: Path) -> dict:
    """The JSON object in regular file ``path`` ({} if none, or not one)."""
    if not path.is_file() or path.is_symlink():
        return {}
    try:
        with open(path, "rb") as f:
            data = json.loads(f.read(64 * 1024 * 1024))
    except (OSError, ValueError, RecursionError):
        return {}
    return data if isinstance(data, dict) else {}


def _integer(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _first_line(path: Path) -> str:
    if not path.is_file() or path.is_symlink():
        return ""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return f.readline(4096)
    except OSError:
        return ""


def made_by_mjchain(folder: Path | str) -> bool:
    """Whether ``folder`` is one mjchain made, by what it holds (each a regular file):

    - `LOCK_NAME`, left by every command that writes a folder of runs or rows;
    - a run folder's ``summary.json`` (a JSON object with an integer ``format`` and a ``modes``
      object) or ``run.mcap`` (an mjchain log, `_mjchain_log`: a run whose summary was lost);
    - a suite's (peaking's, leaderboard's) ``versions.json`` (a JSON object with ``mjchain``);
    - a leaderboard's ``submission.json`` (its ``benchmark.id``, `BOARD_ID`...);
    - a sweep's ``sweep.json`` (a JSON object with an integer ``format``, ``sha256`` and
      ``base_sha256``);
    - a sweep's ``runs.csv`` (its header, `SWEEP_ROWS_HEADER`: a sweep killed before its
      ``sweep.json``, by an older version);
    - the robots study's ``gap.csv`` (its header, `ROBOTS_GAP_HEADER`)."""
    folder = Path(folder)
    lock = folder / LOCK_NAME
    if (lock.is_file() and not lock.is_symlink()) or _mjchain_log(folder / LOG_FILE):
        return True
    run = _json_object(folder / SUMMARY_NAME)
    if _integer(run.get("format")) and isinstance(run.get("modes"), dict):
        return True
    if isinstance(_json_object(folder / "versions.json").get("mjchain"), str):
        return True
    board = _json_object(folder / "submission.json").get("benchmark")
    if isinstance(board, dict) and str(board.get("id", "")).startswith(BOARD_ID):
        return True
    sweep = _json_object(folder / "sweep.json")
    if _integer(sweep.get("format")) and {"sha256", "base_sha256"} <= set(sweep):
        return True
    head, middle = SWEEP_ROWS_HEADER
    rows = _first_line(folder / "runs.csv")
    if rows.startswith(head) and middle in rows:
        return True
    return _first_line(folder / "gap.csv").startswith(ROBOTS_GAP_HEADER)


def check_replaceable(folder: Path | str) -> Path:
    """``folder`` if replacing it (or adding to it) loses nothing mjchain did not make: it does
    not exist, is empty (`LOCK_NAME` aside), or `made_by_mjchain`. Else `OutputError`
    (`MSG_NOT_OURS`, exit code 2), naming it and one file it holds."""
    folder = Path(folder)
    if not folder.is_dir():
        return folder
    try:
        held = sorted(p.name for p in folder.iterdir() if p.name != LOCK_NAME)
    except OSError as exc:
        raise OutputError(MSG_UNWRITABLE.format(path=folder, reason=_reason(exc))) from None
    if held and not made_by_mjchain(folder):
        raise OutputError(MSG_NOT_OURS.format(path=folder, example=held[0]))
    return folder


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
