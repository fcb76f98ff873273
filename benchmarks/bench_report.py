"""Size and time of `mjchain report`: the committed leaderboard's page against its budget
(≤ 5 MB, made in ≤ 20 s), and the other committed folders' pages for reference.

    python benchmarks/bench_report.py [--reps 3] [FOLDER ...]

Each repetition runs the real command, ``mjchain report FOLDER -o TMP.html``, in a fresh
process (its wall time includes Python's start and the imports, as a user sees it); the
folders are interleaved within each repetition (the machine is shared and noisy). It prints
per folder the page's size and the median and the largest wall time, and exits 1 when the
leaderboard's page exceeds its budget.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BUDGET_MB, BUDGET_S = 5.0, 20.0
DEFAULT = ("results/leaderboard", "results/paper", "results/peaking", "results/robots")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="*", default=list(DEFAULT))
    p.add_argument("--reps", type=int, default=3)
    args = p.parse_args(argv)
    exe = shutil.which("mjchain") or sys.exit("bench_report: mjchain is not installed")
    times: dict[str, list[float]] = {f: [] for f in args.folders}
    sizes: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.reps):
            for f in args.folders:
                out = Path(tmp) / (Path(f).name + ".html")
                t = time.perf_counter()
                subprocess.run(
                    [exe, "report", f, "-o", str(out)],
                    cwd=ROOT,
                    check=True,
                    stdout=subprocess.DEVNULL,
                )
                times[f].append(time.perf_counter() - t)
                sizes[f] = out.stat().st_size / 1e6
    print(f"mjchain report, {args.reps} repetitions, wall time of the command (s)")
    print(f"{'folder':<24} {'size (MB)':>9} {'median':>7} {'max':>7}")
    over = False
    for f in args.folders:
        med, worst = statistics.median(times[f]), max(times[f])
        flag = ""
        if f.rstrip("/").endswith("results/leaderboard"):
            over = sizes[f] > BUDGET_MB or worst > BUDGET_S
            flag = f"  budget ≤ {BUDGET_MB:g} MB, ≤ {BUDGET_S:g} s: {'OVER' if over else 'ok'}"
        print(f"{f:<24} {sizes[f]:>9.2f} {med:>7.2f} {worst:>7.2f}{flag}")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
