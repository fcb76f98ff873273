"""Reproduce a committed results folder (``mjchain reproduce``): rerun the scenarios it was made
from into a fresh folder, then compare.

The scenarios are the ones the committed folder's run summaries name (``scenario.file``, a path
relative to the checkout, and its ``sha256``), so a folder is reproduced from exactly what made
it; a scenario file that changed since is reported, not rerun silently. A results folder may
come from anyone: only its own files and mjchain's own ``scenarios/`` are run
(`scenario_files`), and what they name is under the rules of any scenario file
(docs/controllers.md, "What a scenario file can make mjchain do"). The rerun is compared
figure by figure with `mjchain.diff.diff_folders` (with the same library versions: the
`mjchain.diff.Reproduction` tolerances of docs/reproducibility.md) and, for a paper suite, the
claims table's verdicts (`mjchain.studies.claims`) are compared too. Nothing is written
outside ``out``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
from dataclasses import dataclass, field
from pathlib import Path

from .diff import Diff, ResultsError, diff_folders, summary_paths
from .studies.claims import MODES, claims_table

__all__ = [
    "MARK",
    "MSG_MODEL",
    "MSG_NOT_SCENARIO",
    "MSG_OUTSIDE",
    "Verdict",
    "reproduce",
    "scenario_files",
]

MARK = "reproduce.md"  # the verdict, written into the rerun folder (and marking it as one)


@dataclass(frozen=True)
class Verdict:
    """The rerun of ``against`` in ``out``, and what agrees."""

    against: Path
    out: Path
    diff: Diff
    changed: list[str] = field(default_factory=list)  # scenario files edited since
    claims: list[tuple[str, str, bool, bool]] = field(default_factory=list)  # verdicts moved

    @property
    def reproduced(self) -> bool:
        return self.diff.agree and not self.changed and not self.claims

    def report(self) -> str:
        lines = [self.diff.report(), ""]
        for path in self.changed:
            lines.append(f"changed since {self.against} was made: {path}")
        for claim, mode, was, now in self.claims:
            lines.append(f"claim verdict moved ({mode}): {claim}: {_holds(was)} → {_holds(now)}")
        verdict = "reproduced" if self.reproduced else "NOT reproduced"
        lines.append(
            f"{verdict}: {self.out} against {self.against}, {self.diff.compared} figures "
            f"compared, {sum(not c.agrees for c in self.diff.changes)} beyond tolerance"
            + (", claims verdicts identical" if self._has_claims() and not self.claims else "")
        )
        return "\n".join(lines)

    def _has_claims(self) -> bool:
        return (self.against / "claims.md").exists()


def _holds(v: bool) -> str:
    return "holds" if v else "fails"


MSG_OUTSIDE = (
    "{summary}: scenario.file {name}: expected a scenario file inside {against} or one of "
    "mjchain's scenarios/ ({root}), found by its name or its sha256, got none: not run "
    "(reproduce runs only a results folder's own scenarios)"
)
MSG_NOT_SCENARIO = (
    "{file}: not a scenario file mjchain can run ({why}; its content is not shown: "
    "`mjchain validate {file}` says more): not run"
)
MSG_MODEL = (
    "{file}: mujoco.model: expected a bundled robot or an MJCF file inside {against}, got a "
    "model outside it: not run"
)
MAX_SCAN = 10_000  # files looked at for a sha256 in one folder


def _regular_inside(base: Path, name: str | Path) -> Path | None:
    """``base / name`` resolved, if it is a regular file inside ``base`` (no absolute name, no
    ``..`` or link out of it, no FIFO or device); else None."""
    rel = Path(name)
    if rel.is_absolute():
        return None
    try:
        found = (base / rel).resolve()
        found.relative_to(base.resolve())
        return found if stat.S_ISREG(os.stat(found).st_mode) else None
    except (OSError, ValueError, RuntimeError):
        return None


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _by_sha(base: Path, sha: str, cache: dict) -> Path | None:
    """A regular ``*.yaml``/``*.yml`` file inside ``base`` whose sha256 is ``sha``."""
    key = str(base)
    if key not in cache:
        table: dict[str, Path] = {}
        for i, p in enumerate(sorted([*base.rglob("*.yaml"), *base.rglob("*.yml")])):
            if i >= MAX_SCAN:
                break
            found = _regular_inside(base, p.relative_to(base))
            if found is not None:
                table.setdefault(_sha256(found), found)
        cache[key] = table
    return cache[key].get(sha)


def scenario_files(against: Path | str) -> tuple[list[Path], list[str]]:
    """The scenario files the run summaries of ``against`` name, and those whose content
    changed since (their sha256 differs).

    Only two places are looked in, never a path a summary names outside them: ``against``
    itself (its own scenarios: ``scenario.file`` relative to it, or any of its files with the
    recorded sha256) and mjchain's own ``scenarios/`` (the checkout's, or the installed
    package's: ``scenario.file`` ``scenarios/...`` as a checkout's summaries record it, or its
    sha256). Each is a regular file inside its folder (no link out, no FIFO). A summary that
    names anything else is a `ResultsError` (`MSG_OUTSIDE`) naming the summary and the name it
    gives, never a file's content. Raises `ResultsError` for a folder without run summaries."""
    from .assets import bundled_scenarios

    against = Path(against)
    summaries = summary_paths(against)
    root = bundled_scenarios(".").resolve()
    files, changed = [], []
    cache: dict = {}
    for path in summaries:
        try:
            meta = json.loads(path.read_text())["scenario"]
            name, sha = meta["file"], meta["sha256"]
            if not isinstance(name, str) or not isinstance(sha, str):
                raise TypeError("scenario.file and scenario.sha256 must be strings")
        except (OSError, ValueError, KeyError, TypeError, RecursionError) as exc:
            raise ResultsError(
                f"{path}: expected a run summary with scenario.file and scenario.sha256, got "
                f"{type(exc).__name__}: {str(exc)[:200]}"
            ) from None
        parts = Path(name).parts
        packaged = Path(*parts[1:]) if len(parts) > 1 and parts[0] == "scenarios" else None
        found = _regular_inside(against, name)
        if found is None and packaged is not None:
            found = _regular_inside(root, packaged)
        if found is None or _sha256(found) != sha:
            exact = _by_sha(against, sha, cache) or _by_sha(root, sha, cache)
            found = exact or found
        if found is None:
            raise ResultsError(
                MSG_OUTSIDE.format(summary=path, name=repr(name[:200]), against=against, root=root)
            )
        if _sha256(found) != sha:
            changed.append(name)
        files.append(found)
    return files, changed


def _check_loads(files: list[Path], against: Path, allow_import: tuple[str, ...]) -> None:
    """Every file loads as a scenario whose robot model is a bundled one or a regular file
    inside ``against``; else a `ResultsError` naming it (`MSG_NOT_SCENARIO`, `MSG_MODEL`:
    never its content, which a scenario error would quote)."""
    from .assets import bundled_robots
    from .scenario import load_scenario
    from .yamlsafe import ScenarioError

    robots = {p.resolve() for p in bundled_robots().values()}
    for f in files:
        try:
            s = load_scenario(f, allow_import)
        except ScenarioError as exc:
            why = "not a valid scenario" if "\n" not in str(exc) else "several errors"
            raise ResultsError(MSG_NOT_SCENARIO.format(file=f, why=why)) from None
        model = s.model_path()
        if model is None or model.resolve() in robots:
            continue
        try:
            rel = model.resolve().relative_to(against.resolve())
        except (OSError, ValueError):
            rel = None
        if rel is None or _regular_inside(against, rel) is None:
            raise ResultsError(MSG_MODEL.format(file=f, against=against))


def reproduce(
    against: Path | str,
    out: Path | str,
    *,
    jobs: int | None = None,
    peaking: Path | str | None = None,
    progress: bool = True,
    allow_import: tuple[str, ...] = (),
) -> Verdict:
    """Rerun the scenarios of results folder ``against`` into ``out`` (replaced if it is a
    previous rerun, refused if it holds anything else) and compare. ``peaking``: the peaking
    study the claims table reads for its peaking claim (the same for both sides)."""
    from .outputs import LOCK_NAME, OutputError, output_lock
    from .suite import run_suite

    against, out = Path(against), Path(out)
    files, changed = scenario_files(against)
    _check_loads(files, against, tuple(allow_import))
    if out.resolve() == against.resolve():
        raise OutputError(f"{out}: expected a folder other than the results it reproduces")
    with output_lock(out):  # one process at a time, from the clearing to the verdict
        held = [p for p in out.iterdir() if p.name != LOCK_NAME]
        if held and not (out / MARK).exists():
            raise OutputError(
                f"{out}: expected an empty folder or a previous rerun (with {MARK}), got a "
                "folder holding other files"
            )
        for p in held:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
        (out / MARK).write_text(f"rerun of {against} in progress\n")  # a rerun folder now
        result = run_suite(
            files,
            out,
            jobs=jobs,
            plot=False,
            progress=progress,
            strict=True,
            allow_import=allow_import,
        )
        if result.interrupted:
            raise KeyboardInterrupt
        diff = diff_folders(against, out)
        moved = []
        if (against / "claims.md").exists():
            runs = Path(peaking) if peaking is not None else None
            study = runs if runs is not None and (runs / "runs").is_dir() else None
            pairs = zip(claims_table(against, study), claims_table(out, study), strict=True)
            for was, now in pairs:
                for mode in MODES:
                    if was[mode][1] != now[mode][1]:
                        moved.append((was["claim"], mode, was[mode][1], now[mode][1]))
        verdict = Verdict(against, out, diff, changed, moved)
        (out / MARK).write_text(verdict.report() + "\n")
    return verdict
