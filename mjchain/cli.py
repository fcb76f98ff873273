"""The ``mjchain`` command line. Thin: parse, call the library, print.

Exit codes: 0 done; 1 internal error; 2 bad input (scenario, model, output folder);
130 interrupted (SIGINT/SIGTERM).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .scenario import MODE_NAMES, ScenarioError

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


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
            f"  {name}: position rms {cmp['position_rms']:.3e} m, max {cmp['position_max']:.3e} m,"
            f" heading rms {cmp['heading_rms']:.3e} rad, > 1 cm at "
            f"{_fmt(cmp['first_exceeds_1cm'], 's', '.2f')}, > 10 cm at "
            f"{_fmt(cmp['first_exceeds_10cm'], 's', '.2f')}"
        )


def cmd_validate(args) -> int:
    from .scenario import find_scenarios, load_scenario

    failed = 0
    for path in find_scenarios(args.files):
        try:
            s = load_scenario(path)
        except ScenarioError as exc:
            print(exc, file=sys.stderr)
            failed += 1
            continue
        warn = f" ({len(s.warnings)} warning(s))" if s.warnings else ""
        print(f"{path}: ok: {s.name}, {s.spec.controller.kind} on {s.reference.kind}{warn}")
    return EXIT_USAGE if failed else EXIT_OK


def cmd_schema(args) -> int:
    from .scenario import scenario_json_schema

    print(json.dumps(scenario_json_schema(), indent=2))
    return EXIT_OK


def cmd_run(args) -> int:
    from .runner import default_out_dir, execute
    from .scenario import load_scenario

    scenario = load_scenario(args.file)
    modes = tuple(dict.fromkeys(args.mode)) if args.mode else scenario.modes
    out = Path(args.out) if args.out else default_out_dir(scenario)
    run, summary = execute(scenario, modes, out, force=args.force)
    print_summary(summary)
    print(f"  wrote {out}/")
    return EXIT_INTERRUPTED if run.interrupted else EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mjchain",
        description="Universal controllers for chained nonholonomic systems, checked in MuJoCo.",
    )
    sub = p.add_subparsers(dest="command", required=True)

    v = sub.add_parser("validate", help="check scenario files (or folders of them)")
    v.add_argument("files", nargs="+", type=Path)
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser("run", help="run one scenario and write its run folder")
    r.add_argument("file", type=Path)
    r.add_argument("--mode", action="append", choices=MODE_NAMES,
                   help="mode to run (repeatable; default: the scenario's modes)")
    r.add_argument("--out", help="run folder (default results/runs/<name>/)")
    r.add_argument("--force", action="store_true", help="replace an existing run folder")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("schema", help="print the scenario JSON Schema")
    s.set_defaults(func=cmd_schema)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from .runner import OutputError

    try:
        return args.func(args)
    except (ScenarioError, OutputError) as exc:
        print(f"mjchain: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("mjchain: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
