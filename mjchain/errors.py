"""mjchain's one family of errors: every mistake a user can make is an `MjchainError`.

Each module names its own kind (`mjchain.ScenarioError`, `mjchain.log.LogError`, …),
and every kind derives from `MjchainError`, whose ``exit_code`` is what the command line exits
with (2: bad input, refused before anything runs; nothing already written is touched).
``str(err)`` is the one-line message the CLI prints, without a traceback::

    try:
        mjchain.run("my-scenario.yaml", modes=["sampled"])
    except mjchain.MjchainError as err:
        print(err)

`ArgumentError` is what an API call or a command's option given a value of the wrong type or
out of range raises (it is also a `TypeError` and a `ValueError`, which such a call raised
before).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = [
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "ArgumentError",
    "MjchainError",
    "check_int",
    "check_modules",
    "check_path",
]

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130  # the CLI's exit codes

# Message template, reused by the tests.
MSG_ARGUMENT = "{name}: expected {expected}, got {got}"


class MjchainError(Exception):
    """The root of mjchain's errors: a user's mistake, with the CLI's exit code."""

    exit_code: int = EXIT_USAGE


class ArgumentError(MjchainError, TypeError, ValueError):
    """An argument of an API call or a command's option: of the wrong type or out of range."""


def _got(value: Any) -> str:
    if isinstance(value, bool | int | float | str | None):
        text = repr(value)
        return text if len(text) <= 60 else text[:57] + "..."
    return f"a {type(value).__name__}"


def check_int(name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None):
    """``value`` if it is an int (not a bool) within [minimum, maximum]; else `ArgumentError`."""
    ok = isinstance(value, int) and not isinstance(value, bool)
    ok = ok and (minimum is None or value >= minimum) and (maximum is None or value <= maximum)
    if not ok:
        bounds = [
            f"≥ {minimum}" if minimum is not None else "",
            f"≤ {maximum}" if maximum is not None else "",
        ]
        expected = "an integer " + " and ".join(b for b in bounds if b)
        expected = expected.strip()
        raise ArgumentError(MSG_ARGUMENT.format(name=name, expected=expected, got=_got(value)))
    return value


def check_path(name: str, value: Any) -> Path:
    """``value`` as a `Path` if it is a path (``str`` or ``os.PathLike``, not empty)."""
    if isinstance(value, str | os.PathLike) and os.fspath(value) not in ("", b""):
        return Path(value)
    expected = "a file or folder path (str or pathlib.Path)"
    raise ArgumentError(MSG_ARGUMENT.format(name=name, expected=expected, got=_got(value)))


def check_modules(name: str, value: Any) -> tuple[str, ...]:
    """``value`` as a tuple of module names (an iterable of ``str`` like ``pkg.mod``, not a
    single string); else `ArgumentError`."""
    import re

    ok = not isinstance(value, str | bytes) and hasattr(value, "__iter__")
    names = tuple(value) if ok else ()
    good = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")
    if not ok or not all(isinstance(n, str) and good.match(n) for n in names):
        expected = "a list of module names (e.g. ['mypkg'])"
        raise ArgumentError(MSG_ARGUMENT.format(name=name, expected=expected, got=_got(value)))
    return names
