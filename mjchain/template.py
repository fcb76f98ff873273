"""A controller plugin package to start from (``mjchain new-controller NAME [DIR]``).

`write_template` writes a pip-installable package, ``DIR/mjchain-NAME/``: its
``pyproject.toml`` declaring the entry point ``NAME`` in group ``mjchain.controllers``, one
module with a vectorized plugin-API-2 controller (Kanayama's tracking law, a dataclass
``Params`` with units) and a test that runs it through `mjchain.run` and the conformance check.
``pip install ./mjchain-NAME`` makes ``controller: {kind: NAME}`` find it (docs/controllers.md).
"""

from __future__ import annotations

import json
import keyword
import re
from pathlib import Path

from .errors import ArgumentError
from .outputs import OutputError

__all__ = ["MSG_NAME", "write_template"]

NAME = re.compile(r"^[a-z][a-z0-9_]*$")
MSG_NAME = (
    "new-controller: NAME: expected a controller name of lower-case letters, digits and _ "
    "(starting with a letter, not a Python keyword), got {got!r}"
)

PYPROJECT = """\
[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "{dist}"
version = "0.1.0"
description = "The {name} controller, an mjchain controller plugin"
readme = "README.md"
requires-python = ">=3.11"
# mjchain itself is not a dependency: a plugin needs nothing from it (docs/controllers.md)
dependencies = ["numpy>=1.26"]

[project.optional-dependencies]
test = ["pytest>=8", "mjchain"]

# what makes `controller: {{kind: {name}}}` find it
[project.entry-points."mjchain.controllers"]
{name} = "{module}:{cls}"

[tool.setuptools.packages.find]
where = ["src"]
"""

README = """\
# {dist}

The `{name}` controller for [mjchain](https://pypi.org/project/mjchain/), written to plugin
API 2 (mjchain's docs/controllers.md is the contract).

    pip install -e .                      # registers the entry point `{name}`
    mjchain check-controller {name}       # the conformance check: exit 0 when it conforms
    mjchain run SCENARIO.yaml --controller {name} --set controller.k_x=2.0
    mjchain leaderboard --controller {name} --out results/leaderboard-{name}
    pytest tests/                         # this package's own test

Edit `src/{module}/__init__.py`: `Params` (the scenario's `controller:` block, validated into
it) and `command` (the law).
"""

MODULE = '''\
"""The {name} controller (an mjchain controller plugin, plugin API 2).

As written by ``mjchain new-controller``: Kanayama's tracking law (Kanayama et al. 1990) on the
tracking error in the robot frame, ``e = R(θ)ᵀ (ref − pose)``:

    v = vr cos(eθ) + k_x ex,   ω = ωr + vr (k_y ey + k_theta sin eθ).

Every operation is numpy's, so the class is ``vectorized``: floats or arrays of shape (n,).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = {names}


@dataclass(frozen=True)
class Params:
    """The law's parameters (the scenario's ``controller:`` block; SI units)."""

    k_x: float = field(default=1.0, metadata={{"description": "1/s, along-track gain"}})
    k_y: float = field(default=4.0, metadata={{"description": "1/m², cross-track gain"}})
    k_theta: float = field(default=2.0, metadata={{"description": "1/m, heading gain"}})

    def __post_init__(self) -> None:
        for name in ("k_x", "k_y", "k_theta"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{{name}} > 0 (got {{getattr(self, name)}})")


class {cls}:
    """Kanayama's tracking law (see the module); ``records``: its Lyapunov value ``V``."""

    Params = Params
    plugin_api = 2
    vectorized = True
    records = ("V",)

    def __init__(self, params: Params, *, robot, reference, dt: float) -> None:
        self.p = params

    def command(self, t, pose, ref):
        """``(v m/s, ω rad/s, internals)`` at pose ``(x, y, θ)`` and time ``t`` (s)."""
        p = self.p
        c, s = np.cos(pose.theta), np.sin(pose.theta)
        dx, dy = ref.x - pose.x, ref.y - pose.y
        ex, ey = c * dx + s * dy, -s * dx + c * dy
        et = np.arctan2(np.sin(ref.theta - pose.theta), np.cos(ref.theta - pose.theta))
        v = ref.v * np.cos(et) + p.k_x * ex
        omega = ref.omega + ref.v * (p.k_y * ey + p.k_theta * np.sin(et))
        lyapunov = 0.5 * (ex * ex + ey * ey) + (1.0 - np.cos(et)) / p.k_y
        return v, omega, (lyapunov,)
'''

TEST = '''\
"""{name}: it conforms to mjchain's plugin API and tracks a circle (run with ``pytest``)."""

import mjchain
from mjchain.check import check_controller

SCENARIO = """
name: {name}-circle
duration: 20.0
control_rate: 100.0
modes: [sampled]
robot: {{start: {{x: -0.5, y: -0.4, theta: 0.3}}}}
reference: {{kind: circle, start: {{x: 0.0, y: 0.0, theta: 0.0}}, speed: 0.5, radius: 1.0}}
controller: {{kind: {name}}}
"""


def test_it_conforms_to_the_plugin_api():
    failed = [f for f in check_controller("{name}") if not f.passed]
    assert failed == []


def test_it_tracks_a_circle():
    run = mjchain.run(mjchain.Scenario.from_text(SCENARIO))
    sampled = run.summary["modes"]["sampled"]
    assert sampled["status"] == "ok"
    assert sampled["final_position_error"] < 0.01  # m, after 20 s
'''


def _class_name(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_") if part) or "Controller"


def write_template(name: str, folder: Path | str = ".") -> Path:
    """Write the package of controller ``name`` into ``folder/mjchain-NAME/`` (with ``_`` as
    ``-``); its path. Raises `ArgumentError` for a name that is not a lower-case identifier,
    `OutputError` if the package folder exists (nothing is overwritten) or cannot be written."""
    if not isinstance(name, str) or not NAME.match(name) or keyword.iskeyword(name):
        raise ArgumentError(MSG_NAME.format(got=name))
    dist = "mjchain-" + name.replace("_", "-")
    module = "mjchain_" + name
    cls = _class_name(name)
    root = Path(folder) / dist
    if root.exists():
        raise OutputError(f"{root}: exists; new-controller writes a new folder only")
    files = {
        "pyproject.toml": PYPROJECT,
        "README.md": README,
        f"src/{module}/__init__.py": MODULE,
        f"tests/test_{name}.py": TEST,
    }
    names = json.dumps(sorted(["Params", cls]))  # as ruff sorts __all__
    fields = {"name": name, "dist": dist, "module": module, "cls": cls, "names": names}
    try:
        for rel, text in files.items():
            path = root / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text.format(**fields), encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"{root}: cannot be written: {exc.strerror}") from None
    return root
