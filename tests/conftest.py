"""Shared test helpers: the bundled scenarios and short variants of them."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from mjchain.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted(p for p in (ROOT / "scenarios").rglob("*.yaml") if p.parent.name != "sweeps")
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
