"""Shared test helpers: the bundled scenarios and short variants of them."""

from __future__ import annotations

import os

# headless offscreen rendering (tests/test_render.py): mujoco reads it when first imported
os.environ.setdefault("MUJOCO_GL", "egl")

import re
import time
from pathlib import Path

import pytest

from mjchain.scenario import Scenario, load_scenario
from mjchain.tracking import evaluate, row
from mjchain.transform import nearest_angle, unwrap_step

ROOT = Path(__file__).resolve().parent.parent
NOT_SCENARIOS = ("sweeps", "leaderboard")  # sweep files, the leaderboard's definition
SCENARIOS = sorted(
    p for p in (ROOT / "scenarios").rglob("*.yaml") if p.parent.name not in NOT_SCENARIOS
)
PAPER = {p.stem: p for p in sorted((ROOT / "scenarios" / "paper").glob("*.yaml"))}


def variant(name: str, **changes) -> Scenario:
    """Bundled paper scenario ``name`` with top-level scalar fields replaced (e.g. duration=5.0)."""
    path = PAPER[name]
    text = path.read_text()
    for key, value in changes.items():
        text, n = re.subn(rf"^{key}: .*$", f"{key}: {value}", text, flags=re.M)
        if n == 0:
            text += f"{key}: {value}\n"
    return Scenario.from_text(text, path)


LEADERBOARD = ROOT / "scenarios" / "leaderboard" / "leaderboard.yaml"


def leaderboard_data(task: str, controller: str) -> dict:
    """The leaderboard's scenario of ``task`` with ``controller`` as a mapping
    (``scenarios/leaderboard/leaderboard.yaml``, `mjchain.studies.leaderboard.load_leaderboard`)."""
    from mjchain.studies.leaderboard import load_leaderboard

    return load_leaderboard(LEADERBOARD).scenario_data(task, controller)


def leaderboard_scenario(task: str, controller: str) -> Scenario:
    """The leaderboard's `Scenario` of ``task`` with ``controller``."""
    from mjchain.studies.leaderboard import leaderboard_scenario

    return leaderboard_scenario(task, controller, LEADERBOARD)


def law(scenario):
    """The universal law (`mjchain.controllers.UniversalController`) of a scenario of one of
    the universal controllers (its plugin instance's ``law``)."""
    return scenario.make_controller().instance.law


class PlainController:
    """The digital controller written plainly, through `mjchain.tracking.evaluate` and
    `mjchain.tracking.row` (the ideal mode's evaluation) and `Reference.at` one tick at a time:
    the test oracle `mjchain.digital.DigitalController.tick` must equal bit for bit."""

    def __init__(self, controller, reference, dt: float) -> None:
        self.controller, self.reference, self.dt = controller, reference, dt
        self.x2d: float | None = None
        self.theta: float | None = None

    def unwrap(self, measured: float) -> float:
        """The continuous heading (rad): nearest θr(0) at the first tick, then continued."""
        if self.theta is None:
            self.theta = nearest_angle(measured, self.reference.at(0.0).theta)
        else:
            self.theta = unwrap_step(self.theta, measured)
        return self.theta

    def tick(self, t: float, x: float, y: float, theta: float):
        """``(evaluation, row)`` at time ``t``; ``x2d`` set by the rule, then advanced."""
        ref = self.reference.at(t)
        if self.x2d is None:
            ev0 = evaluate(self.controller, ref, x, y, theta, 0.0)
            self.x2d = self.controller.initial_x2d(theta - ref.x1, ev0.x2e, ev0.x3e)
        x2d = self.x2d
        ev = evaluate(self.controller, ref, x, y, theta, x2d)
        self.x2d = x2d + ev.law.x2d_dot * self.dt
        return ev, row(t, x, y, theta, x2d, ref, ev)


@pytest.fixture(scope="session")
def paper():
    """The paper scenarios, loaded, by file stem."""
    return {k: load_scenario(p) for k, p in PAPER.items()}


def signal_when(
    proc, ready, sig: int, *, timeout: float, settle: float, poll: float = 0.05
) -> tuple[str, str]:
    """Send ``sig`` to the subprocess ``proc`` once ``ready()`` holds (and ``settle`` s more),
    then wait for it to end: its (stdout, stderr). It is killed if anything goes wrong."""
    try:
        deadline = time.monotonic() + timeout
        while not ready():
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(poll)
        time.sleep(settle)
        proc.send_signal(sig)
        return proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()


# ----------------------------------------------------------------------- exact vs science
# Exact regression numbers (relative 1e-6, exact end times) hold only with the library versions
# the committed results were made with: the lock, constraints.txt. Science checks always run.
NUMERICAL = ("mujoco", "numpy", "scipy")


def _locked() -> tuple[dict[str, str], str]:
    """The lock's pins (lower-case names) and the platform it was made on."""
    pins, platform = {}, ""
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.startswith("# Generated by"):
            platform = line.rsplit(" on ", 1)[-1].rstrip(".")  # "CPython 3.11.7 Linux x86_64"
        name, sep, version = line.partition("==")
        if sep and not line.startswith("#"):
            pins[name.strip().lower()] = version.strip()
    return pins, platform


LOCKED, LOCKED_PLATFORM = _locked()


def _platform() -> str:
    import platform

    impl, (major, minor, _), system = (
        platform.python_implementation(),
        platform.python_version_tuple(),
        platform.system(),
    )
    return f"{impl} {major}.{minor} {system} {platform.machine()}"


def _version_mismatch() -> str | None:
    from importlib.metadata import version

    moved = [
        f"{lib} {version(lib)} installed, {LOCKED[lib]} locked"
        for lib in NUMERICAL
        if version(lib) != LOCKED[lib]
    ]
    impl, python, system, machine = LOCKED_PLATFORM.split()
    locked_platform = f"{impl} {'.'.join(python.split('.')[:2])} {system} {machine}"
    if _platform() != locked_platform:
        moved.append(f"this is {_platform()}, the lock was made on {locked_platform}")
    if not moved:
        return None
    return "exact regression numbers need the locked versions (constraints.txt): " + "; ".join(
        moved
    )


exact = pytest.mark.skipif(_version_mismatch() is not None, reason=_version_mismatch() or "")
