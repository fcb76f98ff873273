"""One run of a scenario: what each mode produced, the summary, and where it was written.

`RunResult` is the one type of a run's result. The runner returns it (`mjchain.runner.
run_scenario` in memory, `mjchain.runner.execute` with its run folder), the suite and the
renderer read it, and the notebook API hands it to the user (`mjchain.run`, `mjchain.load_run`)::

    run = mjchain.run("scenarios/paper/fig2-circle-kexp.yaml", modes=["sampled", "mujoco"])
    run["mujoco"].t, run["mujoco"].rate     # the mode's TimeSeries: numpy arrays per channel
    run.results["mujoco"].status            # its ModeResult: status, end time, info, message
    run.summary["modes"]["mujoco"]          # the content of summary.json

Nothing here runs or reads anything (no mujoco, no mcap): `import mjchain` stays light.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .result import ModeResult, TimeSeries

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["RunResult"]


@dataclass(frozen=True)
class RunResult:
    """A scenario's run: one `ModeResult` per mode that ran, in the order they ran.

    Attributes:
        scenario: the `Scenario` that ran.
        results: mode name → `ModeResult` (``status``, ``end_time``, ``series``, ``info``,
            ``message``, ``wall_time``). A mode cut off in a log without its record reads as
            ``interrupted`` (`mjchain.log.LoggedRun.results`).
        summary: the run's summary, the content of ``summary.json`` (per mode its status, end
            time, final errors, peaking onset, …; ``versions`` once a run folder is written).
            None for a loaded log that was cut off before its summary was written.
        path: the run folder written (`mjchain.runner.execute`, `mjchain.run` with
            ``log_dir``) or the log read (`mjchain.load_run`); None when nothing was written.

    ``run.modes`` is mode name → `TimeSeries` (one numpy array per channel, ``t`` in s, ``x``,
    ``y`` in m, ``theta`` in rad, ``rate`` in rad/s, …; units in
    `mjchain.result.CHANNEL_UNITS`; one row per control tick), and ``run["mujoco"]`` is
    ``run.modes["mujoco"]``.
    """

    scenario: Scenario
    results: Mapping[str, ModeResult]
    summary: dict[str, Any] | None = None
    path: Path | None = None

    @property
    def modes(self) -> dict[str, TimeSeries]:
        """Mode name → its `TimeSeries`, in the order the modes ran."""
        return {m: r.series for m, r in self.results.items()}

    def __getitem__(self, mode: str) -> TimeSeries:
        return self.results[mode].series

    @property
    def interrupted(self) -> bool:
        """Whether a mode ended ``interrupted`` (a signal, or a stop request, cut it short)."""
        return any(r.status == "interrupted" for r in self.results.values())
