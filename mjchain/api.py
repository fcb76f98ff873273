"""Run a scenario, or load a logged run, from Python: numpy arrays and the summary.

For notebooks::

    import mjchain

    run = mjchain.run("scenarios/paper/fig2-circle-kexp.yaml", modes=["sampled", "mujoco"])
    s = run["mujoco"]  # one numpy array per channel, one row per control tick
    s.t, s.x, s.y, s.rate  # s, m, m, rad/s
    run.summary["modes"]["mujoco"]["peaking_onset"]  # s, or None

    logged = mjchain.load_run("results/runs/paper-fig2-circle-kexp")  # folder or run.mcap

Both return a `mjchain.RunResult` (`mjchain.run_result`), the type the runner returns too.
`run` writes nothing unless ``log_dir`` is given; then it writes the run folder ``mjchain run
--out`` writes (``summary.json`` and ``run.mcap``). mujoco and mcap are imported by the calls,
not by ``import mjchain``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import MSG_ARGUMENT, ArgumentError, check_modules, check_path
from .run_result import RunResult
from .scenario import MODE_NAMES, Scenario, load_scenario

if TYPE_CHECKING:
    from .live import Live

__all__ = ["RunResult", "load_run", "run"]


def _modes(modes: Iterable[str] | str | None, scenario: Scenario) -> tuple[str, ...]:
    if modes is None:
        return scenario.modes
    expected = f"one or more of {', '.join(MODE_NAMES)}"
    if isinstance(modes, str):
        names: tuple = (modes,)
    elif isinstance(modes, Iterable) and not isinstance(modes, bytes | Mapping):
        names = tuple(modes)
    else:
        raise ArgumentError(MSG_ARGUMENT.format(name="modes", expected=expected, got=repr(modes)))
    bad = [m for m in names if not isinstance(m, str) or m not in MODE_NAMES]
    if bad or not names:
        raise ArgumentError(
            MSG_ARGUMENT.format(name="modes", expected=expected, got=repr(list(names)))
        )
    return tuple(dict.fromkeys(names))


def run(
    scenario_or_path: Scenario | Path | str,
    modes: Iterable[str] | str | None = None,
    log_dir: Path | str | None = None,
    *,
    force: bool = False,
    robot: str | Path | None = None,
    controller: str | None = None,
    sets: Mapping[str, Any] | None = None,
    live: Live | bool | None = None,
    allow_import: Iterable[str] = (),
) -> RunResult:
    """Run a scenario in its modes and return its `RunResult`: the arrays (``run["mujoco"]``),
    the modes' results and the summary.

    Args:
        scenario_or_path: a `Scenario`, or the path of a scenario YAML file.
        modes: the modes to run, in order (``"ideal"``, ``"sampled"``, ``"mujoco"``; default:
            the scenario's own list).
        log_dir: if given, the run folder to write (``summary.json`` and ``run.mcap``, as
            ``mjchain run --out log_dir``); otherwise nothing is written.
        force: replace an existing ``log_dir`` (only a folder mjchain made, or an empty one).
        robot, controller, sets: the scenario changed for this run, as ``mjchain run``'s
            ``--robot``, ``--controller`` and ``--set`` (`mjchain.overrides.with_overrides`):
            a robot's name or MJCF file, a controller kind, dotted field paths to values
            (``{"duration": 10, "controller.k1": 0.3}``).
        live: show the run in Foxglove as it runs (``mjchain run --live``): True (on
            ``ws://127.0.0.1:8765``, at real time) or a `mjchain.live.Live` (``host``, ``port``,
            ``speed``: simulated seconds per real second, 0 as fast as it runs). The server is
            started before any work and stopped when the call returns.
        allow_import: modules whose controllers this run may import although the rule of
            docs/controllers.md refuses them ("What a scenario file can make mjchain do":
            a module of the working folder or the scenario's, say), as ``--allow-import``.

    Raises:
        ScenarioError: a bad scenario file (or a mujoco model it names).
        OutputError: ``log_dir`` exists (without ``force``) or cannot be written.
        LiveError: the live view cannot listen (its port is in use).
        ArgumentError: an argument of the wrong type, an unknown mode (also a `TypeError` and
            a `ValueError`).

    Every error is an `mjchain.MjchainError`.
    """
    if isinstance(scenario_or_path, Scenario):
        scenario = scenario_or_path
    elif isinstance(scenario_or_path, str | Path):
        scenario = load_scenario(scenario_or_path, check_modules("allow_import", allow_import))
    else:
        raise ArgumentError(
            "scenario_or_path: expected a Scenario or a scenario file path, got "
            f"{type(scenario_or_path).__name__}"
        )
    if not isinstance(force, bool):
        raise ArgumentError(MSG_ARGUMENT.format(name="force", expected="a bool", got=repr(force)))
    log_dir = check_path("log_dir", log_dir) if log_dir is not None else None
    shown = None
    if live is not None and live is not False:  # foxglove's server imported only then
        from .live import Live

        shown = Live.of(live)
    if robot is not None or controller is not None or sets:
        from .overrides import with_overrides

        scenario = with_overrides(scenario, robot=robot, controller=controller, sets=sets)
    names = _modes(modes, scenario)
    scenario = scenario.bind(check_modules("allow_import", allow_import) or None)
    scenario.check_mujoco(names)
    # the runner's two entry points: in memory, or the run folder (the CLI's `run`)
    from .runner import execute, run_scenario

    if shown is None:
        if log_dir is None:
            return run_scenario(scenario, names)
        return execute(scenario, names, Path(log_dir), force=force)
    from .live import LiveView

    with LiveView(scenario, shown) as view:
        if log_dir is None:  # a signal stops the run as it stops one with log_dir
            from .signals import InterruptGate

            with InterruptGate() as gate:
                return run_scenario(scenario, names, live=view, gate=gate)
        return execute(scenario, names, Path(log_dir), force=force, live=view)


def load_run(path: Path | str) -> RunResult:
    """A logged run, as its `RunResult`: a run folder (its ``run.mcap``) or an MCAP log file.

    A log cut off mid-write is read up to the cut; its ``summary`` is then None, and a mode
    cut off before its record reads as ``interrupted``.

    Raises:
        LogError: the file is missing, or not an mjchain run log.
        ArgumentError: ``path`` is not a path.
    """
    from .log import LOG_NAME, read_run

    path = check_path("path", path)
    logged = read_run(path / LOG_NAME if path.is_dir() else path)
    # reading imports no module (the rule is a run's: `Scenario.bind` applies it)
    scenario = Scenario.from_text(logged.scenario_text, allow_import=None)
    return RunResult(scenario, logged.results(), logged.summary, logged.path)
