"""Cost of the MCAP log: run time with logging / without, and file size per simulated minute.

    python benchmarks/bench_log.py [--reps 7] [--compression lz4|zstd|none] [SCENARIO]

For each mode (``sampled``; ``mujoco`` when `mjchain.modes.mujoco_mode` exists) it times
`mjchain.runner.execute` on the scenario (default: the paper's Fig. 2, 30 s at 100 Hz) with
``log=True`` and ``log=False``, alternating, and prints the medians, their ratio, the time spent
writing the log alone (`RunLog.add_mode` + finish, median), and the log's size per
simulated minute. Then the two MCAP writers on the same messages (the mode's, encoded once by
`mjchain.topics.ModeTopics`), alternating: the `mcap` package's pure-Python `Writer` (what
wrote the logs until 0.2.0) against foxglove-sdk's (Rust, what `RunLog` writes with), and the
encoding alone. Timings are wall-clock medians of ``--reps`` (≥ 5) repetitions: run it on a
quiet machine.
"""

from __future__ import annotations

import argparse
import importlib.util
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mjchain import log as mlog  # noqa: E402
from mjchain.modes import get_mode  # noqa: E402
from mjchain.runner import execute, versions  # noqa: E402
from mjchain.scenario import load_scenario  # noqa: E402
from mjchain.topics import SCHEMAS, ModeTopics, schema_data  # noqa: E402

DEFAULT = ROOT / "scenarios" / "paper" / "fig2-circle-kexp.yaml"


def cpu_seconds() -> float:
    """User + system CPU time of this process and of its waited-for children (s)."""
    own, kids = (resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def median_time(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_mode(scenario, mode: str, reps: int, workdir: Path, compression: str) -> None:
    mlog.COMPRESSION = compression  # the runner's writer uses the module default
    with_log, without = [], []
    out = workdir / mode
    for _ in range(reps):  # alternate, so that drifts in machine load hit both
        for flag, acc in ((True, with_log), (False, without)):
            t0 = time.perf_counter()
            execute(scenario, (mode,), out / str(flag), force=True, log=flag)
            acc.append(time.perf_counter() - t0)
    on, off = statistics.median(with_log), statistics.median(without)
    paired = statistics.median(a / b for a, b in zip(with_log, without, strict=True))
    lowest = min(with_log) / min(without)
    cpu = {}  # CPU seconds per run, with and without the log
    for flag in (True, False):
        c0 = cpu_seconds()
        for _ in range(reps):
            execute(scenario, (mode,), out / str(flag), force=True, log=flag)
        cpu[flag] = (cpu_seconds() - c0) / reps
    size = (out / "True" / mlog.LOG_NAME).stat().st_size
    minutes = scenario.spec.duration / 60.0

    result = get_mode(mode)(scenario)
    vers = versions()

    def write_only():
        w = mlog.RunLog(out / "write-only.mcap", scenario, vers, (mode,), compression=compression)
        w.add_mode(result)
        w.finish({})

    write = median_time(write_only, reps)
    writers = compare_writers(scenario, result, reps, out, compression)
    print(
        f"{mode:8s} {scenario.spec.duration:g} s, {result.series.n} ticks, "
        f"{len(result.series)} channels, {compression}: "
        f"with log {on:.3f} s, without {off:.3f} s, ratio {on / off:.3f} (of alternating "
        f"pairs {paired:.3f}, of minima {lowest:.3f}); CPU per run {cpu[True]:.3f} s against "
        f"{cpu[False]:.3f} s ({cpu[True] / cpu[False]:.2f}x); "
        f"writing the log {write * 1000:.1f} ms; "
        f"{size / 1e6:.2f} MB = {size / 1e6 / minutes:.2f} MB per simulated minute"
    )
    print(f"         {writers}")


def compare_writers(scenario, result, reps: int, out: Path, compression: str) -> str:
    """The two MCAP writers on the same encoded messages (alternating medians), and the
    encoding alone."""
    import foxglove
    from mcap.writer import CompressionType, Writer

    series, mode = result.series, result.mode

    def encode():
        return ModeTopics(scenario, mode, list(series)).encode(series.data, last=True)

    messages = encode()

    def python_writer():
        with open(out / "python-writer.mcap", "wb") as f:
            w = Writer(
                f,
                chunk_size=mlog.CHUNK_SIZE,
                compression=CompressionType[compression.upper()],
                enable_data_crcs=True,
            )
            w.start(profile=mlog.PROFILE, library="mcap python")
            ids = {}
            for key, name in SCHEMAS.items():
                sid = w.register_schema(name, "jsonschema", schema_data(name))
                ids[key] = w.register_channel(f"/{mode}/{key}", "json", sid)
            for i, (key, log_time, data) in enumerate(messages):
                w.add_message(ids[key], log_time, data, log_time, i)
            w.finish()

    def foxglove_writer():
        context = foxglove.Context()
        options = foxglove.mcap.MCAPWriteOptions(
            compression=mlog.COMPRESSIONS[compression],
            profile=mlog.PROFILE,
            chunk_size=mlog.CHUNK_SIZE,
            compression_threads=0,
        )
        path = out / "foxglove-writer.mcap"
        with foxglove.open_mcap(
            path, allow_overwrite=True, context=context, writer_options=options
        ):
            channels = mlog.open_channels(context, ModeTopics(scenario, mode, list(series)))
            for key, log_time, data in messages:
                channels[key].log(data, log_time=log_time)

    times: dict[str, list[float]] = {"python": [], "foxglove": []}
    for _ in range(reps):
        for name, fn in (("python", python_writer), ("foxglove", foxglove_writer)):
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    py, fox = (statistics.median(times[k]) for k in ("python", "foxglove"))
    sizes = [(out / f"{k}-writer.mcap").stat().st_size / 1e6 for k in ("python", "foxglove")]
    return (
        f"{len(messages)} messages: mcap Writer {py * 1000:.1f} ms ({sizes[0]:.2f} MB), "
        f"foxglove-sdk {fox * 1000:.1f} ms ({sizes[1]:.2f} MB), {py / fox:.2f}x faster; "
        f"encoding them {median_time(encode, reps) * 1000:.1f} ms"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("scenario", nargs="?", type=Path, default=DEFAULT)
    p.add_argument("--reps", type=int, default=7, help="repetitions (≥ 5), medians reported")
    p.add_argument("--compression", choices=("lz4", "zstd", "none"), default=mlog.COMPRESSION)
    args = p.parse_args(argv)
    if args.reps < 5:
        p.error("--reps must be at least 5")
    scenario = load_scenario(args.scenario)
    print(f"{args.scenario.name}: medians of {args.reps} runs (with / without the MCAP log)")
    with tempfile.TemporaryDirectory() as tmp:
        bench_mode(scenario, "sampled", args.reps, Path(tmp), args.compression)
        if importlib.util.find_spec("mjchain.modes.mujoco_mode") is None:
            print("mujoco   skipped: mjchain.modes.mujoco_mode does not exist yet")
        else:
            bench_mode(scenario, "mujoco", args.reps, Path(tmp), args.compression)
    return 0


if __name__ == "__main__":
    sys.exit(main())
