"""Reproduce a committed results folder (``mjchain reproduce``): rerun the scenarios it was made
from into a fresh folder, then compare.

The scenarios are the ones the committed folder's run summaries name (``scenario.file``, a path
relative to the checkout, and its ``sha256``), so a folder is reproduced from exactly what made
it; a scenario file that changed since is reported, not rerun silently. The rerun is compared
figure by figure with `mjchain.diff.diff_folders` (with the same library versions: the
`mjchain.diff.Reproduction` tolerances of docs/reproducibility.md) and, for a paper suite, the
claims table's verdicts (`mjchain.studies.claims`) are compared too. Nothing is written
outside ``out``.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from .diff import Diff, ResultsError, diff_folders, summary_paths
from .limits import DEFAULT_RUN_TIMEOUT
from .studies.claims import MODES, claims_table

__all__ = ["MARK", "Verdict", "reproduce", "scenario_files"]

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


def scenario_files(against: Path | str) -> tuple[list[Path], list[str]]:
    """The scenario files the run summaries of ``against`` name, and those whose content
    changed since (their sha256 differs). A file is looked for relative to the checkout
    ``against`` lies in (``results/<name>`` → ``.``: summaries record it relative to the folder
    the suite ran in, the checkout for the committed results), then to the working folder.

    Raises `ResultsError` for a folder without run summaries or a scenario file not found."""
    against = Path(against)
    summaries = summary_paths(against)
    bases = [against.resolve().parent.parent, Path.cwd()]
    files, changed = [], []
    for path in summaries:
        try:
            meta = json.loads(path.read_text())["scenario"]
            name, sha = meta["file"], meta["sha256"]
        except (OSError, ValueError, KeyError, TypeError, RecursionError) as exc:
            raise ResultsError(
                f"{path}: expected a run summary with scenario.file and scenario.sha256, got "
                f"{type(exc).__name__}: {exc}"
            ) from None
        found = next((b / name for b in bases if (b / name).is_file()), None)
        if found is None:
            raise ResultsError(f"{path}: scenario.file {name!r}: no such file")
        if hashlib.sha256(found.read_bytes()).hexdigest() != sha:
            changed.append(name)
        files.append(found)
    return files, changed


def reproduce(
    against: Path | str,
    out: Path | str,
    *,
    jobs: int | None = None,
    peaking: Path | str | None = None,
    progress: bool = True,
    run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
) -> Verdict:
    """Rerun the scenarios of results folder ``against`` into ``out`` (replaced if it is a
    previous rerun, refused if it holds anything else) and compare. ``peaking``: the peaking
    study the claims table reads for its peaking claim (the same for both sides)."""
    from .outputs import LOCK_NAME, OutputError, output_lock
    from .suite import run_suite

    against, out = Path(against), Path(out)
    files, changed = scenario_files(against)
    from .diff import load_folder

    load_folder(against)  # its summaries read as the diff reads them: before any rerun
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
            run_timeout=run_timeout,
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
