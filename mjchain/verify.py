"""``mjchain verify``: a run's summary recomputed from its MCAP log alone, checked figure by
figure against every summary that stands for the run.

The summaries checked are ``--summary FILE`` if given; else both the summary stored in the log
and the run folder's ``summary.json`` beside it (the one tables, ``diff`` and the leaderboard
read): an edited ``summary.json`` is caught even though the log's own copy is intact. Every
figure is compared exactly (`mjchain.log.diff_summaries`, wall times aside) and each that
differs is listed as ``name: summary != recomputed``.

Reading a log imports no module (docs/controllers.md): a controller that is not mjchain's own
(`mjchain.scenario.Scenario.pending`) is not loaded, so what only its class can give is not
recomputed and is said so (`MSG_UNCHECKED`): its parameters' defaults (the parameters the
scenario sets are checked) and its own figures (``controller_figures``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .log import LOG_NAME, LogError, diff_summaries, read_run
from .summary import CONTROLLER_FIGURES
from .yamlsafe import ScenarioError

__all__ = ["MSG_STORED", "MSG_UNCHECKED", "Check", "Verification", "verify_run"]

MSG_STORED = "the summary stored in the log"
MSG_UNCHECKED = (
    "not recomputed: {what} of controller '{kind}' (not mjchain's own: reading a log imports "
    "no module)"
)
SUMMARY_NAME = "summary.json"


@dataclass(frozen=True)
class Check:
    """One summary against the recomputed one: ``against`` names it; ``differences`` are
    ``name: summary != recomputed`` lines (empty: it matches)."""

    against: str
    differences: list[str]


@dataclass(frozen=True)
class Verification:
    """The recomputed summary, each summary checked, and what could not be recomputed."""

    path: Path
    recomputed: dict[str, Any]
    complete: bool
    error: str
    checks: list[Check] = field(default_factory=list)
    unchecked: list[str] = field(default_factory=list)

    @property
    def matches(self) -> bool:
        """Whether there was a summary to check and every one matches."""
        return bool(self.checks) and not any(c.differences for c in self.checks)


def _read_summary(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError) as exc:
        raise LogError(f"{path}: cannot be read as a summary: {type(exc).__name__}") from None
    if not isinstance(data, dict):
        raise LogError(f"{path}: expected a run summary (a JSON object), got {type(data).__name__}")
    return data


def _without_file(summary: dict) -> dict:
    """``summary`` without ``scenario.file``: where the scenario was, relative to the folder
    the run was made in (not a figure: the scenario itself is its ``sha256``, compared)."""
    out = dict(summary)
    if isinstance(out.get("scenario"), dict):
        out["scenario"] = {k: v for k, v in out["scenario"].items() if k != "file"}
    return out


def _compare(stored: dict, recomputed: dict, pending: bool) -> list[str]:
    """``stored`` against ``recomputed``, every figure (wall times and ``scenario.file``
    aside); for a controller not loaded, its parameters as the scenario sets them and not its
    own figures."""
    stored, recomputed = _without_file(stored), _without_file(recomputed)
    if not pending:
        return diff_summaries(stored, recomputed)
    ours = recomputed.pop("controller", {})
    theirs = stored.pop("controller", None)
    theirs = theirs if isinstance(theirs, dict) else {"(not an object)": theirs}
    out = diff_summaries(stored, recomputed, ignore=("wall_time", CONTROLLER_FIGURES))
    out += diff_summaries(
        {k: theirs.get(k) for k in ours}, ours, where="controller", ignore=("wall_time",)
    )
    return out


def verify_run(
    log: Path | str, summary: Path | str | None = None, allow_import: tuple[str, ...] = ()
) -> Verification:
    """Recompute the run of ``log`` (``RUN.mcap`` or a run folder) and check it against
    ``summary`` (a summary.json) if given, else against the log's stored summary and the
    ``summary.json`` beside the log. Raises `mjchain.log.LogError` for a file that cannot be
    read, `mjchain.ScenarioError` for a logged scenario whose controller kind the rule refuses
    (``allow_import``: modules allowed besides; nothing is imported either way)."""
    log = Path(log)
    path = log / LOG_NAME if log.is_dir() else log
    run = read_run(path)
    try:
        scenario = run.scenario(allow_import)
    except ScenarioError as exc:  # the log's scenario: named by the log too
        raise ScenarioError(f"{path}: its scenario: {exc}") from None
    recomputed = json.loads(json.dumps(run.recompute_summary(scenario)))  # JSON: lists
    against: list[tuple[str, dict[str, Any]]] = []
    if summary is not None:
        against.append((str(summary), _read_summary(Path(summary))))
    else:
        if run.summary is not None:
            against.append((MSG_STORED, run.summary))
        beside = path.with_name(SUMMARY_NAME)
        if beside.is_file():
            against.append((str(beside), _read_summary(beside)))
    checks = [Check(name, _compare(s, recomputed, scenario.pending)) for name, s in against]
    unchecked = []
    if scenario.pending:
        kind = scenario.spec.controller.kind
        for what in ("the defaults of its parameters", f"its own figures ({CONTROLLER_FIGURES})"):
            unchecked.append(MSG_UNCHECKED.format(what=what, kind=kind))
    return Verification(path, recomputed, run.complete, run.error, checks, unchecked)
