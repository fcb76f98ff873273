"""The files an MJCF robot model makes MuJoCo read, checked before MuJoCo opens any.

A robot model may come with a downloaded scenario, so what it can make mjchain read is bounded
(docs/controllers.md, "What a scenario file can make mjchain do"): the model is a regular file,
and every file it names (``<include file>``, and the ``file`` of an asset: mesh, texture,
height field, skin) is a regular file inside the model's folder, named by a relative path
(no absolute path, no ``..`` or link out of the folder, no FIFO or device, which MuJoCo would
block on). `file_problem` says what breaks the rule, or None; `mjchain.robot.DiffDriveRobot`
refuses such a model (`mjchain.robot.RobotModelError`) before MuJoCo is called.
"""

from __future__ import annotations

import os
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = [
    "MAX_BYTES",
    "MSG_NOT_REGULAR",
    "MSG_OUTSIDE",
    "file_problem",
]

MAX_BYTES = 64 * 1024 * 1024  # an MJCF file read to look for the files it names
MAX_INCLUDES = 256
MSG_NOT_REGULAR = "{what} {name!r}: expected a regular file, got {kind}"
MSG_OUTSIDE = (
    "{what} {name!r}: expected a file inside the model's folder {folder} (a relative path), "
    "got {why}"
)
_DIRS = ("meshdir", "texturedir", "assetdir")


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _inside(folder: Path, name: str, what: str) -> tuple[Path | None, str | None]:
    """``folder / name`` resolved if inside ``folder``; else the problem."""
    if os.path.isabs(name):
        why = "an absolute path"
        return None, MSG_OUTSIDE.format(what=what, name=name, folder=folder, why=why)
    try:
        target = (folder / name).resolve()
        target.relative_to(folder)
    except (OSError, ValueError, RuntimeError):
        why = "a path out of it"
        return None, MSG_OUTSIDE.format(what=what, name=name, folder=folder, why=why)
    return target, None


def _regular(path: Path, name: str, what: str, missing_ok: bool) -> str | None:
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return None if missing_ok else f"{what} {name!r}: no such file"
    except OSError as exc:
        return f"{what} {name!r}: cannot be read ({exc.strerror})"
    if not stat.S_ISREG(mode):
        return MSG_NOT_REGULAR.format(what=what, name=name, kind=_kind(mode))
    return None


def _parse(path: Path) -> ET.Element | None:
    try:
        with open(path, "rb") as f:
            return ET.fromstring(f.read(MAX_BYTES))
    except (OSError, ET.ParseError, ValueError):
        return None  # MuJoCo reports a file it cannot parse, with its line


def file_problem(model: Path | str) -> str | None:
    """What breaks the rule of this module in MJCF ``model`` and the files it includes, or
    None (a model that does not parse is left to MuJoCo, which says where)."""
    model = Path(model)
    problem = _regular(model, str(model), "model", missing_ok=True)
    if problem is not None or not model.exists():
        return problem
    folder = model.resolve().parent
    todo, seen = [model.resolve()], set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        if len(seen) > MAX_INCLUDES:
            return f"model: more than {MAX_INCLUDES} included files"
        root = _parse(path)
        if root is None:
            continue
        dirs = [""]
        for compiler in root.iter("compiler"):
            for d in _DIRS:
                if compiler.get(d):
                    _, problem = _inside(folder, compiler.get(d), f"<compiler {d}>")
                    if problem is not None:
                        return problem
                    dirs.append(compiler.get(d))
        for element in root.iter():
            name = element.get("file")
            if name is None:
                continue
            include = element.tag == "include"
            what = "<include file>" if include else f"<{element.tag} file>"
            for d in [""] if include else dirs:
                target, problem = _inside(folder, os.path.join(d, name), what)
                if problem is None:
                    problem = _regular(target, name, what, missing_ok=not include)
                if problem is not None:
                    return problem
                if include:
                    todo.append(target)
    return None
