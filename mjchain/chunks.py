"""A sweep's piece of work, its chunk: runs of one batch key run together (`mjchain.batch`),
or one single run (`mjchain.runner.run_scenario`), each within its wall-clock limit
(`mjchain.limits.run_limit`), and whatever a plugin raises turned into its runs' rows.

`run_chunk` is what a sweep's own process, a worker process or a Dask worker executes
(picklable; `mjchain.sweep` re-exports it).
"""

from __future__ import annotations

import time
from typing import Any

from .jobs import stop_requested
from .limits import DEFAULT_RUN_TIMEOUT, run_limit
from .scenario import Scenario
from .summary import flat_figures
from .yamlsafe import load_yaml

__all__ = ["failed_rows", "run_chunk", "with_seed"]


def run_chunk(
    mode: str,
    runs: list[tuple[Scenario, int]],
    nthread: int = 1,
    run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
    progress=None,
) -> tuple[list[dict[str, Any]], float]:
    """Run one chunk of a sweep (runs of one batch key, or one single run): the outcomes and
    the chunk's own wall time (s). Picklable: what a process or a Dask worker executes.

    ``progress(done, total)``: a batch's ticks so far. ``run_timeout`` (s): a single run's
    wall-clock limit, a batch's is that many times its runs (`mjchain.limits`); past it the
    chunk's runs end ``timeout``. Whatever a plugin raises
    out of a batch (``SystemExit`` included) ends the batch's runs ``error``."""
    from .batch import not_batched

    if any(not_batched(s, mode) for s, _ in runs):
        return _run_single(mode, runs, run_timeout)
    return _batch(mode, runs, nthread, run_timeout, progress)


def _batch(mode: str, runs, nthread: int, run_timeout, progress=None):
    """`run_batch` within the batch's wall-clock limit (``run_timeout`` times its runs),
    whatever its plugin raises (``SystemExit`` included) being its runs' ``error``."""
    from .batch import run_batch
    from .jobs import describe_error, status_of
    from .limits import RunTimeout

    t0 = time.perf_counter()
    try:
        with run_limit(None if run_timeout is None else run_timeout * len(runs)):
            return run_batch(mode, runs, nthread=nthread, progress=progress)
    except KeyboardInterrupt:
        raise
    except RunTimeout:
        why = (
            f"timeout: its batch of {len(runs)} run(s) still running after {len(runs)} × "
            f"{run_timeout:g} s (--run-timeout)"
        )
        return failed_rows(len(runs), "timeout", why), time.perf_counter() - t0
    except Exception as exc:
        if not isinstance(exc, ArithmeticError | ValueError):  # mjchain's own error
            raise
        rows = failed_rows(len(runs), "error", describe_error(exc))
        return rows, time.perf_counter() - t0
    except BaseException as exc:  # a plugin's: the chunk's rows say it, the sweep goes on
        rows = failed_rows(len(runs), status_of(exc), describe_error(exc))
        return rows, time.perf_counter() - t0


def failed_rows(n: int, status: str, message: str) -> list[dict[str, Any]]:
    """The outcomes of ``n`` runs that ended ``status`` before any figure (None each)."""
    row = {"status": status, "end_time": 0.0, "message": message, **flat_figures({})}
    return [dict(row) for _ in range(n)]


def with_seed(scenario: Scenario, seed: int) -> Scenario:
    """``scenario`` with its seed ``seed`` (itself if it has it)."""
    if scenario.spec.seed == seed:
        return scenario
    data = load_yaml(scenario.text, str(scenario.path))
    data["seed"] = seed
    return Scenario.from_data(data, scenario.path, str(scenario.path))


def _run_single(mode: str, runs, run_timeout=DEFAULT_RUN_TIMEOUT) -> tuple[list, float]:
    """``runs`` one by one as single runs (`run_scenario`) in ``mode``: their rows. A signal
    (or a stop of the orchestration, `mjchain.jobs.stop_requested`) ends the run going and the
    rest ``interrupted``."""
    from .runner import run_scenario
    from .signals import InterruptGate

    t0 = time.perf_counter()
    out = []
    with InterruptGate() as gate:
        results = []
        for scenario, seed in runs:
            s = with_seed(scenario, seed)
            stop = lambda: gate.received is not None or stop_requested()  # noqa: E731
            results.append(
                run_scenario(s, (mode,), gate=gate, should_stop=stop, run_timeout=run_timeout)
            )
    for res in results:
        m = res.summary["modes"][mode]
        out.append(
            {
                "status": m["status"],
                "end_time": m["end_time"],
                "message": m.get("message", ""),
                **flat_figures(m),
            }
        )
    return out, time.perf_counter() - t0
