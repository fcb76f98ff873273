"""The ``mjchain`` command line. Thin: parse, call the library, print.

A subcommand is its ``cmd_*`` function (a few lines: call the library, print) and its block
of `build_parser`, side by side, so a new command is an edit of one place. A family of
commands with options of its own lives with them in a module of its own: ``run`` and
``serve`` (a scenario changed for one run, the live view, the replay) in `mjchain.cli_run`.

Exit codes: 0 done; 1 internal error (``suite``: a scenario that raised while running, or a
figure that failed; ``verify``: the log's recomputed figures differ); 2 bad input (an option,
a scenario file, an MJCF model, an output that cannot be written or is in use), before anything
runs: every `mjchain.errors.MjchainError`, mapped in `main`, one line; 130 interrupted
(SIGINT/SIGTERM: ``run`` and ``suite`` still complete what they hold; ``suite --resume``
finishes the rest).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .cli_run import _allow_option, _real, add_run_parsers, log_path, print_summary
from .errors import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, MjchainError
from .scenario import MODE_NAMES
from .yamlsafe import ScenarioError


def cmd_validate(args) -> int:
    from .scenario import MSG_PENDING, find_scenarios, load_scenario

    failed = 0
    for path in find_scenarios(args.files):
        try:
            s = load_scenario(path, args.allow_import)
            s.check_mujoco(light=True)  # no mujoco import for the default robot's limits
        except ScenarioError as exc:
            print(exc, file=sys.stderr)
            failed += 1
            continue
        warn = f" ({len(s.warnings)} warning(s))" if s.warnings else ""
        print(f"{path}: ok: {s.name}, {s.spec.controller.kind} on {s.reference.kind}{warn}")
        if s.pending:
            print(f"mjchain: {path}: note: {MSG_PENDING.format(kind=s.spec.controller.kind)}")
    return EXIT_USAGE if failed else EXIT_OK


def cmd_diff(args) -> int:
    from .diff import Tolerances, diff_folders

    given = {"time": args.time_tol, "rtol": args.rtol, "atol": args.atol}
    given = {k: v for k, v in given.items() if v is not None}
    result = diff_folders(args.a, args.b, Tolerances(**given) if given else None)
    print(result.report(full=args.all))
    return EXIT_OK if result.agree else EXIT_ERROR


def cmd_reproduce(args) -> int:
    from .outputs import check_output_folder
    from .reproduce import reproduce

    check_output_folder(args.out)  # before anything is removed or run

    verdict = reproduce(
        args.against,
        args.out,
        jobs=args.jobs,
        peaking=args.peaking or None,
        allow_import=tuple(args.allow_import),
    )
    print(verdict.report())
    print(f"wrote {Path(args.out)}/ (the rerun, untracked) and its reproduce.md")
    return EXIT_OK if verdict.reproduced else EXIT_ERROR


def cmd_controllers(args) -> int:
    """Every registered controller: origin, class, and its parameters with defaults and
    descriptions (units)."""
    from .registry import REQUIRED, entries, parameters

    found, broken = entries()
    for e in found:
        flags = " (vectorized)" if getattr(e.cls, "vectorized", False) else ""
        print(f"{e.kind}: {e.cls.__module__}:{e.cls.__qualname__}, from {e.origin}{flags}")
        doc = (e.cls.__doc__ or "").strip().splitlines()
        if doc:
            print(f"  {doc[0]}")
        params = parameters(e)
        if not params and e.params_type is None:
            print("  parameters: any (no Params: the block goes as a dict)")
        for p in params:
            default = "required" if p.default is REQUIRED else f"default {p.default!r}"
            desc = f": {p.description}" if p.description else ""
            print(f"  {p.name} ({p.type}, {default}){desc}")
    for why in broken:
        print(f"cannot be loaded: {why}")
    return EXIT_OK


def cmd_check_controller(args) -> int:
    """The conformance check of a controller (`mjchain.check.check_controller`)."""
    from .check import check_controller

    findings = check_controller(args.kind, args.leaderboard)
    failed = [f for f in findings if not f.passed]
    for f in findings:
        mark = "ok  " if f.passed else "FAIL"
        print(f"{mark} {f.name}" + (f": {f.detail}" if f.detail else ""))
    if failed:
        print(f"{args.kind}: {len(failed)} of {len(findings)} checks failed", file=sys.stderr)
        return EXIT_ERROR
    print(f"{args.kind}: conforms to the controller plugin API ({len(findings)} checks)")
    return EXIT_OK


def cmd_new_controller(args) -> int:
    """A controller plugin package to start from (`mjchain.template.write_template`)."""
    from .template import write_template

    root = write_template(args.name, args.folder)
    print(f"wrote {root}/ (pyproject.toml, README.md, src/, tests/)")
    print(f"  pip install -e {root} && mjchain check-controller {args.name}")
    return EXIT_OK


def cmd_layout(args) -> int:
    """Where the bundled Foxglove layout is installed."""
    from .assets import foxglove_layout

    print(foxglove_layout())
    return EXIT_OK


def cmd_schema(args) -> int:
    from .schema import scenario_json_schema

    print(json.dumps(scenario_json_schema(), indent=2))
    return EXIT_OK


def cmd_verify(args) -> int:
    """Recompute a run's summary from its MCAP log alone and check every figure of the
    summaries that stand for it (`mjchain.verify.verify_run`)."""
    from .verify import verify_run

    # LogError, ScenarioError (a refused controller kind): exit 2, one line
    v = verify_run(log_path(args.log), args.summary, tuple(args.allow_import))
    print_summary(v.recomputed)
    if not v.complete:
        print(f"  {v.path}: the log was cut off ({v.error}); read what it holds")
    for note in v.unchecked:
        print(f"  {note}")
    if not v.checks:
        print(f"  {v.path}: no stored summary to verify against (the run did not finish)")
        return EXIT_ERROR
    for c in v.checks:
        if c.differences:
            print(
                f"  differs from {c.against} ({len(c.differences)} figure(s); "
                "name: summary != recomputed):"
            )
            for line in c.differences:
                print(f"    {line}")
        else:
            print(f"  matches {c.against} (wall times aside)")
    return EXIT_OK if v.matches else EXIT_ERROR


def cmd_suite(args) -> int:
    return _suite(args, args.paths)


def _check_out(out: Path, args, what: str) -> None:
    """An output folder that holds something needs ``--force`` (replacing its ``what``) or
    ``--resume``, and either only in a folder mjchain made (`mjchain.outputs.check_replaceable`;
    raises `OutputError`). Checked before the folder's lock is taken (which leaves its file)."""
    from .outputs import LOCK_NAME, OutputError, check_replaceable

    try:
        used = out.is_dir() and any(p.name != LOCK_NAME for p in out.iterdir())
    except OSError as exc:
        raise OutputError(f"{out}: cannot be read: {exc.strerror}") from None
    if used and not (args.force or args.resume):
        raise OutputError(
            f"{out}: output folder exists; pass --force to replace its {what} or "
            "--resume to run only what is missing"
        )
    check_replaceable(out)


def _suite(args, paths: list[Path], after=None, checked: bool = False) -> int:
    """Run ``paths`` as a suite into ``args.out`` (the folder rules of ``suite``, unless
    ``checked`` already), then ``after(out)`` if any scenario finished; the exit code."""
    from .outputs import output_lock
    from .suite import run_suite

    out = Path(args.out)
    quiet = getattr(args, "quiet", False)  # --quiet: no progress, no tables; what was written
    if not checked:
        _check_out(out, args, "runs")
    with output_lock(out):  # one process at a time in a folder
        result = run_suite(
            paths,
            out,
            jobs=args.jobs,
            modes=tuple(dict.fromkeys(args.mode)) if args.mode else None,
            plot=not args.no_plots,
            progress=not quiet,
            resume=args.resume,
            strict=True,
            allow_import=tuple(args.allow_import),
        )
        if not quiet:
            print((out / "summary.md").read_text(), end="")
        print(f"wrote {out}/summary.csv, {out}/summary.md and {out}/runs/")
        if (
            after is not None
            and not result.interrupted
            and any(o.summary is not None for o in result.outcomes)
        ):
            after(out)
    for o in result.figure_failed:
        print(
            f"mjchain: {o.file}: the run finished, its figure failed: {o.figure_error}",
            file=sys.stderr,
        )
    if result.failed:
        print(f"mjchain: {len(result.failed)} scenario(s) failed:", file=sys.stderr)
        for o in result.failed:
            print(f"  {o.file}: {o.error}", file=sys.stderr)
    if result.interrupted:
        print(
            f"mjchain: interrupted: {len(result.unfinished)} scenario(s) unfinished; "
            "the same command with --resume runs only those",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_ERROR if result.failed or result.figure_failed else EXIT_OK


def cmd_peaking(args) -> int:
    from .studies.peaking import STUDY_DIR, write_study

    def report(out: Path) -> None:
        written = write_study(out)
        print(written["table"].read_text(), end="")
        print(f"wrote {written['table']}, {written['csv']} and {written['figure']}")

    args.mode, args.no_plots = None, False
    return _suite(args, [Path(args.scenarios) if args.scenarios else STUDY_DIR], report)


def cmd_leaderboard(args) -> int:
    """The leaderboard (scenarios/leaderboard/leaderboard.yaml: tasks × the roster, and the
    controllers ``--controller`` adds) as a suite, then its tables."""
    from .studies.leaderboard import (
        LEADERBOARD_FILE,
        LeaderboardError,
        check_entries,
        load_leaderboard,
        robot_scales,
        write_leaderboard,
    )

    robots: dict[str, str] = {}

    def report(out: Path) -> None:
        written = write_leaderboard(out, robots=robots)
        if not args.quiet:
            print(written["table"].read_text(), end="")
        print(f"wrote {', '.join(str(p) for p in written.values())}")

    args.no_plots = True  # the per-task figures stand for the per-run ones
    if args.scenarios:  # a folder of complete scenario files with leaderboard: blocks
        for flag, given in (
            ("--controller", args.controller),
            ("--robot", args.robot),
            ("--instances", args.instances),
            ("--seed", args.seed),
            ("--holdout", args.holdout),
            ("--task", args.task),
            ("--write-instances", args.write_instances),
            ("--check", args.check),
        ):
            if given:
                raise LeaderboardError(f"{flag} applies to a leaderboard file, not to --scenarios")
        paths = [Path(args.scenarios)]
        robots.update(check_entries(paths, tuple(args.allow_import)))
        return _suite(args, paths, report)
    board = load_leaderboard(Path(args.leaderboard) if args.leaderboard else LEADERBOARD_FILE)
    if args.check:
        return _check_board(args, board)
    typed = list(dict.fromkeys(args.controller or []))
    board = board.with_controllers(typed)
    from .registry import typed_modules

    args.allow_import = [*args.allow_import, *typed_modules(typed)]  # the user's own choice
    return _board(args, board, robot_scales(args.robot))


def _board_seed(args, board) -> tuple[int, int | str]:
    """The seed the instances are drawn from and the one submission.json records."""
    if args.holdout is not None:
        return args.holdout, "holdout"
    seed = board.seed if args.seed is None else args.seed
    return seed, seed


def _board(args, board, robots) -> int:
    """The leaderboard over task families (``--instances`` of each task drawn from the seed)."""
    import os

    from .outputs import OutputError, output_lock
    from .studies.board import board_runs, run_board, submission, write_board, write_instances

    seed, recorded = _board_seed(args, board)
    instances = board.instances if args.instances is None else args.instances
    modes = tuple(dict.fromkeys(args.mode)) if args.mode else None
    if args.write_instances:
        runs = board_runs(
            board, robots, seed, instances, args.task, modes, tuple(args.allow_import)
        )
        files = write_instances(runs, Path(args.write_instances))
        print(f"wrote {len(files)} scenario file(s) under {args.write_instances}")
        return EXIT_OK
    if args.resume:
        raise OutputError(
            "--resume: a leaderboard over task families runs whole (pass --force to replace "
            "its files); --resume applies to --scenarios"
        )
    out = Path(args.out)
    jobs = args.jobs or os.cpu_count() or 1
    _check_out(out, args, "files")  # before the lock, which leaves its file
    with output_lock(out):
        runs = board_runs(
            board, robots, seed, instances, args.task, modes, tuple(args.allow_import)
        )
        result = run_board(board, runs, jobs=jobs, progress=not args.quiet)
        tasks = list(dict.fromkeys(r.task for r in runs))
        used = [m for m in ("ideal", "sampled", "mujoco") if any(m in r.modes for r in runs)]
        wall = None if result.interrupted else result.wall_time
        sub = submission(board, runs, robots, recorded, instances, used, tasks, wall, jobs)
        files = write_board(out, board, result.rows, sub)
    if not args.quiet:
        print(files["leaderboard.md"].read_text(), end="")
    print(f"wrote {', '.join(str(p) for p in files.values())} ({result.wall_time:.1f} s)")
    if result.interrupted:
        print("mjchain: interrupted: the board is incomplete (interrupted rows)", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK


def _check_board(args, board) -> int:
    """``--check DIR``: exit 0, or a one-line reason and exit 1."""
    from .studies.board import check_board

    why = check_board(Path(args.check), board, args.holdout)
    if why is not None:
        print(f"mjchain: check failed: {why}", file=sys.stderr)
        return EXIT_ERROR
    print(f"{args.check}: the board checks (versions, seed, instances, every score)")
    return EXIT_OK


def cmd_claims(args) -> int:
    from .studies.claims import write_claims

    paper = Path(args.paper)
    if not (paper / "runs").is_dir():
        print(
            f"mjchain: error: {paper}: no runs/ folder; run `mjchain suite scenarios/paper "
            f"--out {paper}` first",
            file=sys.stderr,
        )
        return EXIT_USAGE
    from .outputs import check_output_file

    peaking = Path(args.peaking) if args.peaking else None
    out = check_output_file(Path(args.out) if args.out else paper / "claims.md")
    out = write_claims(paper, peaking, out)
    print(out.read_text(), end="")
    print(f"wrote {out}")
    return EXIT_OK


def cmd_plot(args) -> int:
    from .log import LogError, read_run
    from .metrics import RATE_THRESHOLD
    from .outputs import check_output_file
    from .plots import plot_run, save_run_figure, title_for

    path = log_path(args.log)
    out = Path(args.output) if args.output else path.with_name("figure.png")
    check_output_file(out)  # before the log is read
    try:
        run = read_run(path)
        summary = run.summary if run.summary is not None else run.recompute_summary()
    except LogError as exc:
        print(f"mjchain: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    a = summary["analysis"]
    fig = plot_run(
        run.modes,
        title=title_for(summary),
        settle_time=a["settle_time"],
        peak_threshold=a["peak_threshold"],
        rate_threshold=a.get("rate_threshold", RATE_THRESHOLD),
    )
    save_run_figure(fig, out)
    print(f"wrote {out}")
    return EXIT_OK


def cmd_render(args) -> int:
    from .render import parse_size, render_run

    r = render_run(
        args.run,
        args.output,
        fps=args.fps,
        size=parse_size(args.size),
        start=args.start,
        end=args.end,
        speed=args.speed,
    )
    print(
        f"wrote {r.path}: {r.frames} frames of {r.width}x{r.height}, t = {r.start:.2f}–"
        f"{r.end:.2f} s at {args.speed:g}x, {r.frames_per_second:.1f} frames/s"
    )
    return EXIT_OK


def cmd_sweep(args) -> int:
    from .outputs import output_lock
    from .sweep import check_dask_address, load_sweep, run_sweep

    if args.dask is not None:
        check_dask_address(args.dask)
    sweep = load_sweep(args.file, args.allow_import)
    out = Path(args.out) if args.out else Path("results") / "sweeps" / sweep.spec.name
    _check_out(out, args, "rows")
    with output_lock(out):  # one process at a time in a folder
        result = run_sweep(
            sweep,
            out,
            jobs=args.jobs,
            dask=args.dask,
            resume=args.resume,
            log_runs=args.log,
            allow_import=tuple(args.allow_import),
        )
    info = result.info
    for mode, counts in info["counts"].items():
        text = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
        print(f"{sweep.spec.name}: {mode}: {text}")
    batch = sum(info["batch_wall_time"].values())
    print(
        f"  {info['rows_run']} row(s) run in {info['wall_time']:.1f} s "
        f"(batches {batch:.1f} s), {info['rows_kept']} kept"
    )
    print(
        f"wrote {out}/runs.csv, {out}/sweep.json"
        + ("" if result.interrupted else f", {out}/figure.png")
    )
    if result.interrupted:
        print(
            "mjchain: interrupted: the same command with --resume runs only what is missing",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_OK


def cmd_sweep_study(args) -> int:
    """The sweeps' science (mjchain.studies.sweeps): the onset law, the starts study, or the
    starts sweep files."""
    from .studies import sweeps

    if args.what == "make-starts":
        if args.folder is None:
            print("mjchain: error: make-starts: expected the folder to write into", file=sys.stderr)
            return EXIT_USAGE
        written = sweeps.make_starts(Path(args.folder))
    else:
        folder = Path(args.folder or "results/sweeps")
        write = sweeps.write_starts_study if args.what == "starts" else sweeps.write_study
        written = list(write(folder).values())
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def cmd_robots_study(args) -> int:
    """The robots study (mjchain.studies.robots): the gap, peaking and saturation per robot."""
    from .studies.robots import run_study

    out = Path(args.out)
    _check_out(out, args, "work/ and tables")
    written = run_study(
        out,
        robot=args.robot,
        seeds=args.seeds,
        jobs=args.jobs,
        resume=args.resume,
        leaderboard=Path(args.leaderboard) if args.leaderboard else None,
        allow_import=tuple(args.allow_import),
    )
    print(written["table"].read_text(), end="")
    print(f"wrote {', '.join(str(p) for p in written.values())}")
    return EXIT_OK


def cmd_robots(args) -> int:
    """The bundled robots' figures, read from their models."""
    from .assets import bundled_robots
    from .robots import describe

    rows = [describe(name, measure=True) for name in (args.robots or bundled_robots())]
    if args.json:
        print(json.dumps(rows, indent=2))
        return EXIT_OK
    print(
        f"{'robot':<11} {'drive':<12} {'wheels':>6} {'mass':>5} {'radius':>7} {'track':>6} "
        f"{'limit':>10} {'top speed':>9} {'top turn†':>9} {'spin (cmd → measured)':>23} "
        f"{'eff. track':>10}  follows"
    )
    for r in rows:
        name = r["name"] + (" *" if r["default"] else "")
        spin = f"{r['spin_rate_commanded']:.3g} → {r['spin_rate_measured']:.3g}rad/s"
        print(
            f"{name:<11} {r['drive']:<12} {r['wheels']:>6} {r['mass']:>3.3g}kg "
            f"{r['wheel_radius']:>6.4g}m {r['track_width']:>5.4g}m "
            f"{r['wheel_speed_limit']:>5.4g}rad/s {r['top_speed']:>6.4g}m/s "
            f"{r['top_turn_rate']:>4.3g}rad/s {spin:>23} {r['effective_track']:>9.4g}m  "
            f"{r['follows']}"
        )
    print("* the default robot; a scenario names another by `mujoco: {model: NAME}`")
    print(
        "† commanded (kinematic, 2 × top speed / track); the spin and the effective track are "
        "measured (`mjchain check-robot NAME`)"
    )
    return EXIT_OK


def cmd_check_robot(args) -> int:
    """A robot model against the conventions, then its open-loop validation."""
    from .robot import DiffDriveRobot
    from .robots import describe, resolve, validate

    path = resolve(args.robot)
    robot = DiffDriveRobot(path)  # RobotModelError: what is missing or malformed, exit 2
    info = describe(path)
    checks = validate(robot)
    failed = [c for c in checks if c.ok is False]
    if args.json:
        print(json.dumps({"robot": info, "checks": [c.as_dict() for c in checks]}, indent=2))
        return EXIT_ERROR if failed else EXIT_OK
    print(
        f"{path}: conforms ({info['drive']}, {info['wheels']} wheels, {info['mass']:.4g} kg, "
        f"r = {info['wheel_radius']:.4g} m, b = {info['track_width']:.4g} m, "
        f"top speed {info['top_speed']:.4g} m/s)"
    )
    print(f"  {'test':<20} {'command':<24} {'measured':<34} {'tolerance':<24} result")
    for c in checks:
        verdict = "reported" if c.ok is None else "ok" if c.ok else "FAIL"
        print(f"  {c.test:<20} {c.command:<24} {c.measured:<34} {c.tolerance:<24} {verdict}")
    for why in dict.fromkeys(c.why for c in failed if c.why):  # each cause once
        print(f"  why: {why}")
    if failed:
        print(f"mjchain: {len(failed)} check(s) failed", file=sys.stderr)
        return EXIT_ERROR
    return EXIT_OK


def _version() -> str:
    from . import __version__

    return __version__


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage mistake as one line (``mjchain run: error: …``) and exit code 2."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _count(minimum: int):
    """An argparse type: an integer ≥ ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer ≥ {minimum}, got {text!r}")
        return value

    parse.__name__ = "count"
    return parse


def _quiet_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--quiet",
        "-q",
        action="store_true",
        help="print only what was written and what failed (no progress, no tables)",
    )


def _suite_options(p: argparse.ArgumentParser) -> None:
    """``--jobs``, ``--force | --resume`` and ``--allow-import``, shared by the commands that
    run a suite."""
    _allow_option(p)
    p.add_argument("--jobs", type=_count(1), default=None, help="worker processes (default: cores)")
    again = p.add_mutually_exclusive_group()
    again.add_argument("--force", action="store_true", help="replace runs in an existing folder")
    again.add_argument(
        "--resume",
        action="store_true",
        help="keep the complete runs of an existing folder, run only the rest",
    )


def _leaderboard_file(p: argparse.ArgumentParser, name: str, what: str) -> None:
    """The option ``name`` naming a leaderboard file (``dest`` ``leaderboard``)."""
    p.add_argument(name, dest="leaderboard", metavar="FILE", help=what)


def _verify_options(p: argparse.ArgumentParser) -> None:
    _allow_option(p)
    p.add_argument("log", type=Path, help="RUN.mcap, or a run folder holding run.mcap")
    p.add_argument(
        "--summary",
        type=Path,
        help="verify against this summary.json instead of the one stored in the log",
    )


def cmd_report(args) -> int:
    from .report import make_report

    command = "mjchain " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["report"] else None
    out = make_report(args.folder, args.output, runs=args.runs, command=command)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB)")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="mjchain",
        description="Universal controllers for chained nonholonomic systems, checked in MuJoCo.",
    )
    p.add_argument("--version", action="version", version=f"mjchain {_version()}")
    sub = p.add_subparsers(dest="command", required=True)

    v = sub.add_parser("validate", help="check scenario files (or folders of them)")
    v.add_argument("files", nargs="+", type=Path)
    _allow_option(v)
    v.set_defaults(func=cmd_validate)

    add_run_parsers(sub)

    ve = sub.add_parser(
        "verify",
        help="recompute a run's summary from its MCAP log alone and check it against the "
        "stored one; exit 1 if it differs",
    )
    _verify_options(ve)
    ve.set_defaults(func=cmd_verify)

    su = sub.add_parser("suite", help="run scenario files or folders in parallel")
    su.add_argument("paths", nargs="+", type=Path)
    su.add_argument("--out", default="results/suite", help="suite folder (default results/suite)")
    su.add_argument(
        "--mode",
        action="append",
        choices=MODE_NAMES,
        help="mode to run (repeatable; default: each scenario's modes)",
    )
    su.add_argument("--no-plots", action="store_true", help="skip the per-scenario figures")
    _quiet_option(su)
    _suite_options(su)
    su.set_defaults(func=cmd_suite)

    pl = sub.add_parser("plot", help="render a logged run in the paper's layout (PNG)")
    pl.add_argument("log", type=Path, help="RUN.mcap, or a run folder holding run.mcap")
    pl.add_argument("-o", "--output", help="PNG path (default: figure.png beside the log)")
    pl.set_defaults(func=cmd_plot)

    pk = sub.add_parser(
        "peaking",
        help="run the peaking study (scenarios/peaking) as a suite, "
        "then write its onset table and mechanism figure",
    )
    pk.add_argument("--scenarios", help="study folder (default: the bundled scenarios/peaking)")
    pk.add_argument("--out", default="results/peaking", help="default results/peaking")
    _suite_options(pk)
    pk.set_defaults(func=cmd_peaking)

    lb = sub.add_parser(
        "leaderboard",
        help="run the leaderboard (scenarios/leaderboard/leaderboard.yaml: tasks × controllers) "
        "as a suite, then write its tables per mode and one figure per task",
    )
    lb.add_argument(
        "--controller",
        action="append",
        metavar="KIND",
        help="add a column: controller KIND (a registered name or package.module:ClassName) "
        "with its default parameters, on every task (repeatable)",
    )
    _leaderboard_file(
        lb,
        "--file",
        "leaderboard file (default: the bundled scenarios/leaderboard/leaderboard.yaml)",
    )
    lb.add_argument(
        "--robot",
        metavar="NAME|FILE.xml|all",
        help="the robot the tasks run on, scaled to its top speed and track (default: the "
        "default robot, the tasks as written; all: every bundled robot, `mjchain robots`)",
    )
    lb.add_argument(
        "--scenarios", help="instead: a folder of scenario files with leaderboard: blocks"
    )
    lb.add_argument("--out", default="results/leaderboard", help="default results/leaderboard")
    lb.add_argument(
        "--mode", action="append", choices=MODE_NAMES, help="mode to run (default: all three)"
    )
    lb.add_argument(
        "--instances",
        type=_count(1),
        metavar="N",
        help="instances of each task (default: the file's, 50 for the bundled board)",
    )
    seeds = lb.add_mutually_exclusive_group()
    seeds.add_argument(
        "--seed", type=_count(0), metavar="S", help="instance seed (default: the file's public one)"
    )
    seeds.add_argument(
        "--holdout",
        type=_count(0),
        metavar="SEED",
        help="draw the instances from this seed and record it as 'holdout' (never committed)",
    )
    lb.add_argument(
        "--task", action="append", metavar="NAME", help="run this task only (repeatable)"
    )
    lb.add_argument(
        "--write-instances",
        metavar="DIR",
        help="write each instance as a scenario file DIR/<task>/<controller>/<instance>.yaml "
        "and stop",
    )
    lb.add_argument(
        "--check",
        metavar="DIR",
        help="check the board in DIR (versions, seed, instances, every score) and stop",
    )
    _quiet_option(lb)
    _suite_options(lb)
    lb.set_defaults(func=cmd_leaderboard)

    cl = sub.add_parser("claims", help="check the paper's claims against a paper suite's runs")
    cl.add_argument("--paper", default="results/paper", help="paper suite folder")
    cl.add_argument(
        "--peaking", default="results/peaking", help="peaking study folder ('' to leave it out)"
    )
    cl.add_argument("--out", help="Markdown file (default PAPER/claims.md)")
    cl.set_defaults(func=cmd_claims)

    d = sub.add_parser(
        "diff",
        help="the figures that moved between two results folders (exit 1 if beyond tolerance)",
    )
    d.add_argument("a", help="results folder, e.g. the committed results/paper")
    d.add_argument("b", help="results folder to diff against it, e.g. a rerun")
    d.add_argument(
        "--time-tol",
        type=_real(nonneg=True),
        help="s, onsets and end times (default: per mode as documented when both folders were "
        "made with the same versions, else 0.5; any of these three options sets uniform ones)",
    )
    d.add_argument(
        "--rtol", type=_real(nonneg=True), help="relative, other figures (uniform default 1e-6)"
    )
    d.add_argument(
        "--atol", type=_real(nonneg=True), help="absolute, other figures (uniform default 1e-9)"
    )
    d.add_argument("--all", action="store_true", help="list every figure that moved")
    d.set_defaults(func=cmd_diff)

    rp = sub.add_parser(
        "reproduce",
        help="rerun the scenarios of a committed results folder into a fresh one and diff "
        "the two (exit 0 reproduced, 1 not)",
    )
    rp.add_argument("--against", default="results/paper", help="committed results folder")
    rp.add_argument("--out", default="reproduced/paper", help="the rerun (replaced each time)")
    rp.add_argument(
        "--peaking", default="results/peaking", help="peaking study the claims table reads"
    )
    rp.add_argument("--jobs", type=_count(1), help="worker processes (default: cores)")
    _allow_option(rp)
    rp.set_defaults(func=cmd_reproduce)

    rd = sub.add_parser(
        "render", help="a video of a logged run's mujoco mode, replayed from its log (MP4, GIF)"
    )
    rd.add_argument("run", type=Path, help="run folder, or its run.mcap")
    rd.add_argument("-o", "--output", help="FILE.mp4 or FILE.gif (default: mujoco.mp4 beside it)")
    rd.add_argument("--fps", type=float, default=30.0, help="frames per second (30)")
    rd.add_argument("--size", default="640x480", help="WIDTHxHEIGHT in px (640x480)")
    rd.add_argument("--from", dest="start", type=float, default=0.0, help="s, logged time (0)")
    rd.add_argument("--to", dest="end", type=float, default=None, help="s (the run's end)")
    rd.add_argument("--speed", type=float, default=1.0, help="logged s per video s (1)")
    rd.set_defaults(func=cmd_render)

    sw = sub.add_parser(
        "sweep", help="run a sweep file (grid × seeds), batched; writes runs.csv, sweep.json"
    )
    sw.add_argument("file", type=Path, help="a sweep file (see scenarios/sweeps/)")
    sw.add_argument("--out", help="sweep folder (default results/sweeps/<name>/)")
    sw.add_argument(
        "--dask",
        metavar="ADDRESS|local",
        help="send the chunks to a dask.distributed scheduler (local: a LocalCluster)",
    )
    sw.add_argument(
        "--log",
        type=_count(0),
        default=0,
        metavar="N",
        help="keep full MCAP logs of N runs per mode: the worst by final position error",
    )
    _suite_options(sw)
    sw.set_defaults(func=cmd_sweep)

    ro = sub.add_parser(
        "robots",
        help="list the bundled robots, or the robots named (mass, wheels, track, limits, "
        "drive type)",
    )
    ro.add_argument(
        "robots",
        nargs="*",
        metavar="NAME|FILE.xml",
        help="robots to describe (default: every bundled robot)",
    )
    ro.add_argument("--json", action="store_true", help="JSON instead of a table")
    ro.set_defaults(func=cmd_robots)

    ss = sub.add_parser(
        "sweep-study",
        help="the sweeps' science: law (onset over seeds and the onset law, from FOLDER's "
        "peaking-seeds/ and onset-k1-rate/), starts (the starts study, from FOLDER's "
        "starts-circle/ and starts-point/), make-starts (write the two starts sweep files "
        "into FOLDER)",
    )
    ss.add_argument("what", choices=("law", "starts", "make-starts"))
    ss.add_argument(
        "folder", nargs="?", help="sweeps folder (default results/sweeps); make-starts: required"
    )
    ss.set_defaults(func=cmd_sweep_study)

    rs = sub.add_parser(
        "robots-study",
        help="per robot: the kinematic–dynamic gap on the circle and the point, peaking in the "
        "full setting over seeds, saturated ticks, the effective track (results/robots)",
    )
    rs.add_argument(
        "--robot",
        default="all",
        metavar="NAME|FILE.xml|all",
        help="default all: every bundled robot",
    )
    rs.add_argument("--seeds", type=_count(1), default=20, help="noise seeds per robot (20)")
    _leaderboard_file(
        rs,
        "--leaderboard",
        "leaderboard file (default: the bundled leaderboard.yaml); its circle and point",
    )
    rs.add_argument("--out", default="results/robots", help="default results/robots")
    _suite_options(rs)
    rs.set_defaults(func=cmd_robots_study)

    cr = sub.add_parser(
        "check-robot",
        help="check a robot model against the conventions (exit 2 if it does not conform), "
        "then run its open-loop validation (exit 1 if a check fails)",
    )
    cr.add_argument("robot", help="a bundled robot's name (see `mjchain robots`) or FILE.xml")
    cr.add_argument("--json", action="store_true", help="JSON instead of a table")
    cr.set_defaults(func=cmd_check_robot)

    co = sub.add_parser(
        "controllers",
        help="list the registered controllers: origin, parameters with defaults and units",
    )
    co.set_defaults(func=cmd_controllers)

    cc = sub.add_parser(
        "check-controller",
        help="check a controller against the plugin API on the leaderboard's tasks' first "
        "ticks (exit 0: it conforms, 1: what is wrong is listed)",
    )
    cc.add_argument("kind", help="a registered name or package.module:ClassName")
    _leaderboard_file(
        cc,
        "--leaderboard",
        "leaderboard file (default: the bundled scenarios/leaderboard/leaderboard.yaml)",
    )
    cc.set_defaults(func=cmd_check_controller)

    rpt = sub.add_parser(
        "report",
        help="one static HTML page (offline, no network request) for a results folder: a run, "
        "suite, leaderboard, sweep or study",
    )
    rpt.add_argument("folder", type=Path, help="a results folder")
    rpt.add_argument("-o", "--output", type=Path, help="FILE.html (default FOLDER/report.html)")
    rpt.add_argument(
        "--run",
        dest="runs",
        action="append",
        metavar="NAME",
        help="a leaderboard's run to draw mode by mode from its log (repeatable; default: per "
        "task the roster's first controller and the best in mujoco)",
    )
    rpt.set_defaults(func=cmd_report)

    nc = sub.add_parser(
        "new-controller",
        help="write a controller plugin package to start from: its entry point, a "
        "vectorized plugin-API-2 law and a test (DIR/mjchain-NAME/)",
    )
    nc.add_argument("name", help="the controller's name (lower case, digits, _): its kind")
    nc.add_argument("folder", nargs="?", default=".", help="where to write it (default .)")
    nc.set_defaults(func=cmd_new_controller)

    la = sub.add_parser(
        "layout",
        help="print the path of the Foxglove layout for a run's log (Foxglove: Layouts → "
        "Import from file…)",
    )
    la.set_defaults(func=cmd_layout)

    s = sub.add_parser("schema", help="print the scenario JSON Schema")
    s.set_defaults(func=cmd_schema)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help (0), or a usage mistake (2, its one line printed)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("mjchain: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except MjchainError as exc:  # a user's mistake: one line, its exit code, no traceback
        print(f"mjchain: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except (RuntimeError, ImportError) as exc:
        gl = _bad_gl_setting(exc)
        if gl is None:
            raise
        print(f"mjchain: error: {gl}", file=sys.stderr)
        return EXIT_USAGE


def _bad_gl_setting(exc: BaseException) -> str | None:
    """The message for mujoco refusing to be imported under the user's ``MUJOCO_GL`` (it checks
    the variable on import, for every command); None for any other error."""
    import os
    import traceback

    gl = os.environ.get("MUJOCO_GL")
    frames = traceback.extract_tb(exc.__traceback__) if exc.__traceback__ else []
    in_mujoco = any(f"{os.sep}mujoco{os.sep}" in f.filename for f in frames)
    if gl is None or not in_mujoco or "MUJOCO_GL" not in str(exc):
        return None
    return (
        f"MUJOCO_GL={gl!r}: mujoco cannot be imported with it ({str(exc).strip()}); expected "
        "egl or osmesa (headless rendering), glfw (a display), or disable (no rendering)"
    )


if __name__ == "__main__":
    sys.exit(main())
