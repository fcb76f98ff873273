"""What moved between two results folders (``mjchain diff A B``).

A results folder is what ``mjchain suite`` (or ``mjchain peaking``) writes: ``versions.json``
and ``runs/<scenario>/summary.json``. Every figure of every (scenario, mode) found in both is
compared; the versions the two were made with are shown side by side.

Two sets of tolerances (docs/reproducibility.md gives the measurements behind them):

- `Reproduction`, the default when both folders were made with the same mujoco, numpy and scipy:
  what a rerun with the locked versions must meet on any x86-64 CPU. The sampled and mujoco
  modes are bit-exact (but for least-squares fits, relative 1e-12); the ideal mode, whose
  integrator's step control goes through OpenBLAS's CPU-specific kernels, within
  ``solver_factor`` times its solver tolerances; an ideal run that ends at its work bound or
  diverges by status, onsets and end time (within 5 s) only.
- `Tolerances`, uniform over every figure, the default across versions (the check to run when
  MuJoCo, numpy or scipy is upgraded: the science tests' 0.5 s for onsets and end times,
  relative 1e-6 for the rest), or as given (``--time-tol``, ``--rtol``, ``--atol``).

A leaderboard board (``submission.json`` and ``instances.csv``, `mjchain.studies.board`) is
compared row by row (each robot/task/controller/instance a scenario, its ``success`` and
``score`` figures too) with another board only, and only when both record the same score
version: scores of different versions are refused (`ResultsError`).

A mode's ``status`` and whether an onset exists must agree under both. Wall times, messages and
the mode's ``info`` (paths, warnings) are not figures and are not compared.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import MjchainError
from .summary import current_mode

__all__ = [
    "Change",
    "Diff",
    "Reproduction",
    "ResultsError",
    "RunFacts",
    "Tolerances",
    "default_tolerances",
    "diff_folders",
    "load_folder",
]

SKIPPED = ("wall_time", "message", "info")  # per mode: not figures


class ResultsError(MjchainError):
    """A folder that is not a results folder (exit code 2)."""


NUMERICAL = ("mujoco", "numpy", "scipy")  # the libraries a run's numbers depend on
# figures fitted by least squares over logarithms (`numpy.log` has CPU-specific SIMD kernels)
FITTED = ("decay_rate",)


@dataclass(frozen=True)
class RunFacts:
    """What a figure's tolerance depends on, for one (scenario, mode) of both folders."""

    mode: str
    ideal_ok: bool  # the scenario's ideal run ended ``ok`` in both folders (or has no ideal run)
    solver_rtol: float  # the ideal run's integrator tolerances (scenario ``ideal.rtol``, ``atol``)
    solver_atol: float
    control_period: float  # s


@dataclass(frozen=True)
class Tolerances:
    """Uniform tolerances: every figure of every mode alike."""

    time: float = 0.5  # s, for onsets and end times
    rtol: float = 1e-6
    atol: float = 1e-9

    def __post_init__(self):
        for name in ("time", "rtol", "atol"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ResultsError(f"tolerance {name}: expected a finite number ≥ 0, got {value}")

    def describe(self) -> str:
        return (
            "status and the presence of each onset must agree; onsets and end times within "
            f"{self.time:g} s; every other figure within rtol {self.rtol:g} (atol {self.atol:g})"
        )

    def compares(self, figure: str, facts: RunFacts | None = None) -> bool:
        return True

    def agree(self, figure: str, a: Any, b: Any, facts: RunFacts | None = None) -> bool:
        if not (_number(a) and _number(b)):  # status, None, a figure in one folder only
            return a == b
        if is_time(figure):
            return abs(a - b) <= self.time
        return math.isclose(a, b, rel_tol=self.rtol, abs_tol=self.atol)


@dataclass(frozen=True)
class Reproduction:
    """The tolerances of a rerun with the same library versions on another x86-64 CPU.

    Measured over OpenBLAS's Haswell, Sandybridge, Nehalem and Prescott kernels, numpy held to
    its baseline SIMD level, and an AVX-512 machine (docs/reproducibility.md):

    - sampled and mujoco figures are bit-exact, but least-squares fits (`FITTED`), fitted to
      ``numpy.log`` of a series (whose SIMD kernel is chosen for the CPU), within relative
      ``fit_rtol``;
    - the ideal mode's figures, and every comparison with it (``*_vs_ideal``), within
      ``solver_factor`` × (atol + rtol·|figure|) of the ideal run's solver tolerances, and its
      onsets within one control period: scipy's integrators sum their stages with ``numpy.dot``,
      whose OpenBLAS kernel is chosen for the CPU, and the last bits of an error estimate move
      the step sizes;
    - an ideal run that ends ``stalled`` (at its work bound) or ``diverged`` by its status,
      whether each onset exists, and its onsets and end time within ``bound_time``: once the
      oscillator's ``z`` is down to rounding, when it peaks and where the work bound stops it
      are set by rounding (measured spreads 1.52 s and 0.51 s), and its other figures are taken
      at that time, so they are not compared.
    """

    solver_factor: float = 1e5  # the largest measured is 2.0e4
    fit_rtol: float = 1e-12  # the largest measured is 3.4e-16
    bound_time: float = 5.0  # s; the largest measured is 1.52 s

    def describe(self) -> str:
        return (
            "reproduction with the same versions: status and the presence of each onset must "
            "agree; sampled and mujoco figures bit-exact (least-squares fits within rtol "
            f"{self.fit_rtol:g}); ideal figures and comparisons with ideal within "
            f"{self.solver_factor:g} × the solver's tolerances, ideal onsets within one control "
            "period; an ideal run that stalls or diverges by status and its onsets and end time "
            f"(within {self.bound_time:g} s) only"
        )

    def compares(self, figure: str, facts: RunFacts) -> bool:
        on_ideal = facts.mode == "ideal" or "_vs_ideal." in figure
        return facts.ideal_ok or not on_ideal or figure == "status" or is_time(figure)

    def agree(self, figure: str, a: Any, b: Any, facts: RunFacts) -> bool:
        if not (_number(a) and _number(b)):
            return a == b
        if facts.mode == "ideal" or "_vs_ideal." in figure:
            if not facts.ideal_ok:  # an onset or end time of a run stopped by rounding
                return abs(a - b) <= self.bound_time
            if is_time(figure):
                return abs(a - b) <= facts.control_period
            bound = facts.solver_atol + facts.solver_rtol * max(abs(a), abs(b))
            return abs(a - b) <= self.solver_factor * bound
        if figure.rsplit(".", 1)[-1] in FITTED:
            return math.isclose(a, b, rel_tol=self.fit_rtol, abs_tol=0.0)
        return a == b


def default_tolerances(
    versions_a: dict[str, str], versions_b: dict[str, str]
) -> Tolerances | Reproduction:
    """`Reproduction` when both folders were made with the same mujoco, numpy and scipy (and
    both say so), the uniform `Tolerances` otherwise."""
    same = all(
        versions_a.get(lib) is not None and versions_a.get(lib) == versions_b.get(lib)
        for lib in NUMERICAL
    )
    return Reproduction() if same else Tolerances()


@dataclass(frozen=True)
class Change:
    """One figure that differs between the folders (``a`` and ``b`` are None where absent)."""

    scenario: str
    mode: str
    figure: str
    a: Any
    b: Any
    agrees: bool  # within the tolerances


@dataclass(frozen=True)
class Diff:
    """The comparison of two results folders."""

    a: Path
    b: Path
    versions_a: dict[str, str]
    versions_b: dict[str, str]
    compared: int  # figures present in both
    changes: list[Change]
    only_a: list[tuple[str, str]]  # (scenario, mode) runs in A only
    only_b: list[tuple[str, str]]
    tolerances: Tolerances | Reproduction
    not_compared: int = 0  # figures the tolerances leave out (an ideal run that stalls)

    @property
    def agree(self) -> bool:
        return not self.only_a and not self.only_b and all(c.agrees for c in self.changes)

    def report(self, full: bool = False) -> str:
        """The human-readable report (markdown): the versions side by side, the statuses,
        onsets and end times that moved, then per run how many other figures moved beyond
        tolerance and the largest of them; ``full`` lists every figure that moved."""
        lines = [f"# mjchain diff: A = {self.a}, B = {self.b}", "", "| package | A | B |"]
        lines.append("| --- | --- | --- |")
        for lib in sorted(set(self.versions_a) | set(self.versions_b)):
            va, vb = self.versions_a.get(lib, "—"), self.versions_b.get(lib, "—")
            mark = " **≠**" if va != vb else ""
            lines.append(f"| {lib}{mark} | {va} | {vb} |")
        beyond = [c for c in self.changes if not c.agrees]
        lines += [
            "",
            f"Tolerances: {self.tolerances.describe()}.",
            "",
            f"{self.compared} figures compared; {len(self.changes)} moved, "
            f"{len(beyond)} beyond tolerance."
            + (
                f" {self.not_compared} figures of ideal runs that stall or diverge not compared."
                if self.not_compared
                else ""
            ),
        ]
        for label, runs in (("A", self.only_a), ("B", self.only_b)):
            if runs:
                lines.append(f"Only in {label}: " + ", ".join(f"{s} ({m})" for s, m in runs))
        head = [c for c in self.changes if headline(c.figure)]
        if head:
            lines += ["", "## Statuses, onsets and end times that moved", ""]
            lines += _table(head)
        rest = {}
        for c in beyond:
            if not headline(c.figure):
                rest.setdefault((c.scenario, c.mode), []).append(c)
        if rest:
            lines += [
                "",
                "## Other figures beyond tolerance",
                "",
                "| scenario | mode | figures | largest relative change |",
                "| --- | --- | --- | --- |",
            ]
            for (scenario, mode), cs in rest.items():
                big = max(cs, key=_relative)
                lines.append(
                    f"| {scenario} | {mode} | {len(cs)} | {big.figure}: {_fmt(big.a)} → "
                    f"{_fmt(big.b)} ({_relative(big):.2g}) |"
                )
        if full and self.changes:
            lines += ["", "## Every figure that moved", ""]
            lines += _table(self.changes)
        lines += ["", "agree" if self.agree else "differ"]
        return "\n".join(lines)


def is_time(figure: str) -> bool:
    """Onsets and end times (s): compared within `Tolerances.time`."""
    return figure.endswith("_onset") or figure == "end_time"


def headline(figure: str) -> bool:
    """The figures the report shows first: a mode's status, its onsets and end time."""
    return figure == "status" or is_time(figure)


MISSING = "absent"  # a figure one folder has and the other has not


def _table(changes: list[Change]) -> list[str]:
    out = [
        "| scenario | mode | figure | A | B | B − A | within tolerance |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in changes:
        out.append(
            f"| {c.scenario} | {c.mode} | {c.figure} | {_fmt(c.a)} | {_fmt(c.b)} | "
            f"{_delta(c.a, c.b)} | {'yes' if c.agrees else '**no**'} |"
        )
    return out


def _relative(c: Change) -> float:
    """|B − A| / max(|A|, |B|); infinite where a figure appeared, vanished or is not a number."""
    a, b = c.a, c.b
    if not (_number(a) and _number(b)):
        return math.inf
    scale = max(abs(a), abs(b))
    return abs(b - a) / scale if scale else 0.0


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _fmt(value: Any) -> str:
    from .outputs import md_cell

    return md_cell(value, none="none")


def _delta(a: Any, b: Any) -> str:
    return f"{b - a:+.3g}" if _number(a) and _number(b) else ""


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _flatten(f"{prefix}[{i}]", v, out)
    else:
        out[prefix] = value


def load_folder(folder: Path | str) -> tuple[dict[str, str], dict[tuple[str, str], dict]]:
    """The versions and the figures per (scenario, mode) of a results folder.

    Raises `ResultsError` if ``folder`` holds no ``runs/*/summary.json``, or one that is not a
    run summary.
    """
    versions, runs, _ = _load(folder)
    return versions, runs


def summary_paths(folder: Path) -> list[Path]:
    """The run summaries of results folder ``folder``, sorted (raises `ResultsError` if none)."""
    summaries = sorted(folder.glob("runs/*/summary.json"))
    if not summaries:
        raise ResultsError(
            f"{folder}: expected a results folder (runs/<scenario>/summary.json, as written "
            f"by mjchain suite or mjchain peaking), got "
            f"{'no such folder' if not folder.is_dir() else 'none'}"
        )
    return summaries


BOARD_FILES = (
    "submission.json",
    "instances.csv",
)  # a leaderboard board's (`mjchain.studies.board`)


def is_board(folder: Path) -> bool:
    """Whether ``folder`` is a leaderboard board (its files, no run folders)."""
    return all((folder / f).is_file() for f in BOARD_FILES)


def score_version(folder: Path) -> Any:
    """A board's score version (from its ``submission.json``)."""
    sub = _read_json(folder / "submission.json", "a board's submission (submission.json)")
    try:
        return sub["benchmark"]["score_version"]
    except (KeyError, TypeError):
        raise ResultsError(
            f"{folder}/submission.json: expected benchmark.score_version, got none"
        ) from None


def _cell(v: str) -> Any:
    if v == "":
        return None
    if v in ("true", "false"):
        return v == "true"
    try:
        return int(v)
    except ValueError:
        pass
    try:
        return float(v)
    except ValueError:
        return v


def _load_board(folder: Path):
    """`_load` of a leaderboard board: one "scenario" per robot/task/controller/instance, its
    figures (``success`` and ``score`` among them) per mode from ``instances.csv``; the ideal
    mode's tolerances those of the solver's defaults."""
    import csv

    from .schema import IdealSpec

    sub = _read_json(folder / "submission.json", "a board's submission (submission.json)")
    versions = sub.get("versions", {}) if isinstance(sub, dict) else {}
    ideal = IdealSpec()
    runs: dict[tuple[str, str], dict] = {}
    meta: dict[str, dict] = {}
    with open(folder / "instances.csv", newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            name = f"{r['robot']}/{r['task']}/{r['controller']}/{r['instance']}"
            m = meta.setdefault(
                name, {"status": {}, "rtol": ideal.rtol, "atol": ideal.atol, "period": 0.01}
            )
            m["status"][r["mode"]] = r["status"]
            skip = {"task", "controller", "mode", "robot", "instance", "message"}
            runs[(name, r["mode"])] = {k: _cell(v) for k, v in r.items() if k not in skip}
    return versions, runs, meta


def _load(folder: Path | str):
    """`load_folder`, and per scenario what its tolerances depend on: ``{name: {"status":
    {mode: status}, "rtol", "atol", "period"}}``."""
    folder = Path(folder)
    if is_board(folder) and not any(folder.glob("runs/*/summary.json")):
        return _load_board(folder)
    summaries = summary_paths(folder)
    versions_path = folder / "versions.json"
    versions: dict[str, str] = {}
    if versions_path.exists():
        versions = _read_json(versions_path, "versions (a JSON object)")
        if not isinstance(versions, dict):
            raise ResultsError(f"{versions_path}: expected a JSON object, got {versions!r:.60}")
    runs: dict[tuple[str, str], dict] = {}
    meta: dict[str, dict] = {}
    for path in summaries:
        summary = _read_json(path, "a run summary (summary.json)")
        try:
            name = summary["scenario"]["name"]
            modes = summary["modes"]
            # an older summary's controller figures read where this format keeps them
            entries = [(mode, current_mode(dict(entry))) for mode, entry in modes.items()]
            ideal = dict(modes.get("ideal", {}).get("info", {}))
            meta[name] = {
                "status": {mode: entry.get("status") for mode, entry in entries},
                "rtol": float(ideal.get("rtol", 0.0)),
                "atol": float(ideal.get("atol", 0.0)),
                "period": 1.0 / float(summary["scenario"].get("control_rate", math.inf)),
            }
        except (KeyError, TypeError, AttributeError, ValueError, ZeroDivisionError) as exc:
            raise ResultsError(
                f"{path}: expected a run summary with scenario.name and modes (an object of "
                f"objects), got {type(exc).__name__}: {exc}"
            ) from None
        for mode, entry in entries:
            if (name, mode) in runs:
                raise ResultsError(
                    f"{path}: expected one run folder per scenario, got a second {name!r}"
                )
            figures: dict[str, Any] = {}
            _flatten("", {k: v for k, v in entry.items() if k not in SKIPPED}, figures)
            for key, cmp in summary.get("comparison", {}).items():
                if mode in key.split("_vs_")[:1]:  # mujoco_vs_sampled belongs to mujoco
                    _flatten(key, cmp, figures)
            runs[(name, mode)] = figures
        if not versions:
            versions = summary.get("versions", {})
    return versions, runs, meta


def _facts(mode: str, a: dict, b: dict) -> RunFacts:
    """A run's `RunFacts` from both folders' ``_load`` meta of its scenario."""
    ideal = (a["status"].get("ideal", "ok"), b["status"].get("ideal", "ok"))
    return RunFacts(
        mode=mode,
        ideal_ok=ideal == ("ok", "ok"),
        solver_rtol=max(a["rtol"], b["rtol"]),
        solver_atol=max(a["atol"], b["atol"]),
        control_period=max(a["period"], b["period"]),
    )


def _read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsError(f"{path}: expected {what}, got {type(exc).__name__}: {exc}") from None


def diff_folders(
    a: Path | str, b: Path | str, tolerances: Tolerances | Reproduction | None = None
) -> Diff:
    """Compare results folder ``b`` against ``a`` (tolerances: `default_tolerances` of their
    versions unless given)."""
    boards = [is_board(Path(f)) for f in (a, b)]
    if any(boards):
        if not all(boards):
            raise ResultsError(
                f"{a if not boards[0] else b}: expected a leaderboard board (submission.json, "
                "instances.csv) like the other folder, got a results folder"
            )
        va, vb = score_version(Path(a)), score_version(Path(b))
        if va != vb:
            raise ResultsError(
                f"{a} has score version {va}, {b} score version {vb}: scores of different "
                "versions are not compared"
            )
    versions_a, runs_a, meta_a = _load(a)
    versions_b, runs_b, meta_b = _load(b)
    tol = tolerances or default_tolerances(versions_a, versions_b)
    changes, compared, skipped = [], 0, 0
    for key in sorted(runs_a.keys() & runs_b.keys()):
        fa, fb = runs_a[key], runs_b[key]
        facts = _facts(key[1], meta_a[key[0]], meta_b[key[0]])
        for figure in sorted(fa.keys() | fb.keys(), key=lambda f: (f != "status", f)):
            va, vb = fa.get(figure, MISSING), fb.get(figure, MISSING)
            if not tol.compares(figure, facts):
                skipped += 1
                continue
            compared += figure in fa and figure in fb
            if va == vb:
                continue
            changes.append(Change(*key, figure, va, vb, tol.agree(figure, va, vb, facts)))
    return Diff(
        a=Path(a),
        b=Path(b),
        versions_a=versions_a,
        versions_b=versions_b,
        compared=compared,
        changes=changes,
        only_a=sorted(runs_a.keys() - runs_b.keys()),
        only_b=sorted(runs_b.keys() - runs_a.keys()),
        tolerances=tol,
        not_compared=skipped,
    )
