"""Files shipped inside the package: the bundled robot models, scenarios and Foxglove layout.

The project's top-level ``models/`` folder is installed as the data package ``mjchain.models``
(``pyproject.toml``), so the robots are found the same way from an editable install of a
checkout or from a wheel, whatever the working folder (mjchain must be installed: a bare
checkout on ``PYTHONPATH`` does not map ``models/`` into the package).

A bundled robot is named by its file's stem (``models/burger.xml`` is ``burger``): adding a
robot is adding its MJCF file, which follows the conventions of docs/robot.md as a user's does.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = [
    "DEFAULT_MODEL",
    "DEFAULT_ROBOT",
    "bundled_robots",
    "bundled_scenarios",
    "foxglove_layout",
    "model_label",
]

DEFAULT_ROBOT = "diffdrive"  # the Pioneer 3-DX class robot every scenario has by default
# MuJoCo reads models by file name, so the resource must be a real file (it is, for a source
# tree and for an installed wheel; a zipped install is not supported).
DEFAULT_MODEL = Path(str(files("mjchain.models").joinpath(f"{DEFAULT_ROBOT}.xml")))


def bundled_robots() -> dict[str, Path]:
    """The bundled robots, ``{name: MJCF path}``, sorted by name."""
    folder = files("mjchain.models")
    found = (Path(str(f)) for f in folder.iterdir() if f.name.endswith(".xml"))
    return {p.stem: p for p in sorted(found, key=lambda p: p.stem)}


def bundled_scenarios(folder: str) -> Path:
    """A folder of the bundled scenarios (``peaking``, ``paper``, ``leaderboard``, …), wherever
    mjchain is installed: the studies' default inputs."""
    return Path(str(files("mjchain.scenarios").joinpath(folder)))


def foxglove_layout() -> Path:
    """The Foxglove layout for a run's log (panels for the pose, the reference, the command and
    the peaking figures; docs/log.md), wherever mjchain is installed."""
    return Path(str(files("mjchain").joinpath("foxglove", "mjchain-layout.json")))


def model_label(path: Path | str, given: str | None = None) -> str:
    """How a run records the model it used: ``bundled:<file>`` for a model shipped in mjchain
    (wherever it is installed), else ``given`` (the scenario's ``mujoco.model``, relative to the
    scenario file) or the path, so that a summary holds no path of the machine that made it."""
    try:
        inside = Path(path).resolve().relative_to(DEFAULT_MODEL.parent.resolve())
    except ValueError:
        return given or str(path)
    return f"bundled:{inside.as_posix()}"
