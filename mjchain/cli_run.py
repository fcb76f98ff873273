"""The ``run`` and ``serve`` commands of `mjchain.cli`: their options (a scenario changed for
one run, ``--live`` with ``--host``, ``--port``, ``--speed``), and how they run: a run folder,
or a run shown live in Foxglove (`mjchain.live`), or a logged run replayed. `mjchain.cli`
dispatches to them and maps their errors, as for every command; it also uses the run summary's
printout, the log a command names and the number type defined here.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import EXIT_INTERRUPTED, EXIT_OK, ArgumentError
from .scenario import MODE_NAMES

__all__ = [
    "add_run_parsers",
    "cmd_run",
    "cmd_serve",
    "log_path",
    "port_number",
    "print_summary",
]


def add_run_parsers(sub) -> None:
    """The ``run`` and ``serve`` subcommands, on ``sub`` (`argparse` subparsers)."""
    r = sub.add_parser("run", help="run one scenario and write its run folder")
    r.add_argument("file", type=Path)
    r.add_argument(
        "--mode",
        action="append",
        choices=MODE_NAMES,
        help="mode to run (repeatable; default: the scenario's modes)",
    )
    r.add_argument("--out", help="run folder (default results/runs/<name>/)")
    r.add_argument("--force", action="store_true", help="replace an existing run folder")
    r.add_argument(
        "--robot",
        metavar="NAME|FILE.xml",
        help="run on this robot instead (a bundled robot's name, `mjchain robots`, or an MJCF "
        "file): the scenario's mujoco.model",
    )
    r.add_argument(
        "--controller",
        metavar="KIND",
        help="run this controller instead, with its default parameters (set others with "
        "--set controller.NAME=VALUE)",
    )
    r.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="set a field of the scenario by its dotted path, e.g. duration=10 or "
        "controller.k1=0.3 (repeatable; validated as the file is)",
    )
    r.add_argument(
        "--live",
        action="store_true",
        help="serve the run to Foxglove as it runs (ws://HOST:PORT); the run folder is "
        "written only with --out",
    )
    r.add_argument("--host", help="--live: address to listen on (default 127.0.0.1)")
    r.add_argument("--port", type=port_number, help="--live: TCP port (default 8765; 0: any)")
    r.add_argument(
        "--speed",
        type=_real(nonneg=True),
        help="--live: simulated seconds per real second (default 1; 0: as fast as it runs)",
    )
    _allow_option(r)
    r.set_defaults(func=cmd_run)

    sv = sub.add_parser(
        "serve", help="replay a logged run to Foxglove with playback control (until Ctrl-C)"
    )
    sv.add_argument("log", type=Path, help="RUN.mcap, or a run folder holding run.mcap")
    sv.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1)")
    sv.add_argument("--port", type=port_number, default=8765, help="TCP port (8765; 0: any)")
    sv.set_defaults(func=cmd_serve)


def port_number(text: str) -> int:
    """An argparse type: a TCP port, 1 … 65535, or 0 (any free one)."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port 0 … 65535 (0: any), got {text!r}")
    return value


port_number.__name__ = "port"


def cmd_run(args) -> int:
    from .runner import default_out_dir, execute, run_scenario
    from .scenario import load_scenario

    live = _live_option(args)
    scenario = load_scenario(args.file, args.allow_import)
    if args.robot or args.controller or args.set:
        from .overrides import parse_sets, with_overrides

        sets = parse_sets(args.set or ())
        scenario = with_overrides(scenario, robot=args.robot, controller=args.controller, sets=sets)
    from .registry import typed_modules

    typed = typed_modules([args.controller]) if args.controller else ()  # the user's choice
    scenario = scenario.bind([*args.allow_import, *typed])  # before anything is written
    modes = tuple(dict.fromkeys(args.mode)) if args.mode else scenario.modes
    scenario.check_mujoco(modes)
    if live is None:
        out = Path(args.out) if args.out else default_out_dir(scenario)
        run = execute(scenario, modes, out, force=args.force)
    else:  # the server first: a port in use is refused before any work
        from .live import LiveView

        with LiveView(scenario, live) as view:
            print(
                f"mjchain: live on ws://{live.host}:{view.port} at {live.speed:g}x "
                "(Foxglove: Open connection)",
                file=sys.stderr,
                flush=True,
            )
            if args.out:
                run = execute(scenario, modes, Path(args.out), force=args.force, live=view)
            else:  # SIGINT and SIGTERM stop the run as they stop one with --out
                from .signals import InterruptGate

                with InterruptGate() as gate:
                    run = run_scenario(scenario, modes, live=view, gate=gate)
    print_summary(run.summary)
    if run.path is not None:
        print(f"  wrote {run.path}/")
    return EXIT_INTERRUPTED if run.interrupted else EXIT_OK


def _live_option(args):
    """The `mjchain.live.Live` that ``--live`` (with ``--host``, ``--port``, ``--speed``) asks
    for, or None."""
    given = [o for o, v in (("--host", args.host), ("--port", args.port), ("--speed", args.speed))
             if v is not None]  # fmt: skip
    if not args.live:
        if given:
            raise ArgumentError(f"{given[0]}: expected with --live, got it without")
        return None
    from .live import DEFAULT_HOST, DEFAULT_PORT, Live

    return Live(
        host=args.host if args.host is not None else DEFAULT_HOST,
        port=args.port if args.port is not None else DEFAULT_PORT,
        speed=args.speed if args.speed is not None else 1.0,
    )


def cmd_serve(args) -> int:
    """Replay a logged run to Foxglove with playback control, until Ctrl-C."""
    from .live import serve

    path = log_path(args.log)

    def ready(port: int) -> None:
        print(
            f"mjchain: serving {path} on ws://{args.host}:{port} (Foxglove: Open connection; "
            "Ctrl-C ends)",
            file=sys.stderr,
            flush=True,
        )

    serve(path, args.host, args.port, ready=ready)
    return EXIT_OK


# ------------------------------------------------------- shared with the other commands


def _fmt(value, unit: str = "", spec: str = ".4g") -> str:
    if value is None:
        return "none"
    return f"{value:{spec}}{(' ' + unit) if unit else ''}"


def print_summary(summary: dict) -> None:
    """A short human summary of one run."""
    c = summary["controller"]
    print(f"{summary['scenario']['name']}  ({c['kind']}, {summary['reference']['kind']})")
    for w in summary["warnings"]:
        print(f"  warning: {w}")
    header = f"  {'mode':<8} {'status':<11} {'end':>7} {'pos err':>11} {'head err':>11} "
    header += f"{'peak onset':>10} {'max|u-ur|':>10} {'wall':>7}"
    print(header)
    for name, m in summary["modes"].items():
        print(
            f"  {name:<8} {m['status']:<11} {m['end_time']:>6.2f}s "
            f"{_fmt(m.get('final_position_error'), 'm', '.3e'):>11} "
            f"{_fmt(m.get('final_heading_error'), 'rad', '.1e'):>11} "
            f"{_fmt(m.get('peaking_onset'), 's', '.2f'):>10} "
            f"{_fmt(m.get('max_control_deviation'), '', '.3g'):>10} "
            f"{m['wall_time']:>6.2f}s"
        )
        if m.get("message"):
            print(f"           {m['message']}")
    for name, cmp in summary.get("comparison", {}).items():
        if not cmp:
            continue
        print(
            f"  {name}: position rms {_fmt(cmp['position_rms'], 'm', '.3e')}, "
            f"max {_fmt(cmp['position_max'], 'm', '.3e')}, "
            f"heading rms {_fmt(cmp['heading_rms'], 'rad', '.3e')}, > 1 cm at "
            f"{_fmt(cmp['first_exceeds_1cm'], 's', '.2f')}, > 10 cm at "
            f"{_fmt(cmp['first_exceeds_10cm'], 's', '.2f')}"
        )


def log_path(arg: Path | str) -> Path:
    """The MCAP log a command names: ``RUN.mcap`` itself, or a run folder's ``run.mcap``."""
    from .log import LOG_NAME

    path = Path(arg)
    return path / LOG_NAME if path.is_dir() else path


def _allow_option(p: argparse.ArgumentParser) -> None:
    """``--allow-import MODULE``, on every command that runs scenarios."""
    p.add_argument(
        "--allow-import",
        action="append",
        default=[],
        metavar="MODULE",
        type=_module_name,
        help="let this run import controllers of MODULE (and its submodules) although the rule "
        "refuses it: a module of the working or the scenario's folder, not installed "
        "(docs/controllers.md; repeatable)",
    )


def _module_name(text: str) -> str:
    """An argparse type: a dotted module name."""
    import re

    if not re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*", text):
        raise argparse.ArgumentTypeError(f"expected a module name (pkg.mod), got {text!r}")
    return text


def _real(nonneg: bool = False):
    """An argparse type: a finite number (≥ 0 with ``nonneg``)."""
    import math

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        ok = math.isfinite(value) and (not nonneg or value >= 0)
        if not ok:
            bound = " ≥ 0" if nonneg else ""
            raise argparse.ArgumentTypeError(f"expected a finite number{bound}, got {text!r}")
        return value

    parse.__name__ = "number"
    return parse
