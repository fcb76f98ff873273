"""Shared test helpers: the bundled scenarios and short variants of them."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mjchain.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").rglob("*.yaml"))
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
