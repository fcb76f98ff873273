"""A vectorized controller plugin in a 1,000-run sampled sweep against its single runs
(item 6): per-run throughput ratio, target ≥ 8×, both figures in one run.

    python benchmarks/bench_plugin.py [--reps 3] [--kind regulated_pure_pursuit]

The plugin is the example package's regulated pure pursuit (``pip install
./examples/regulated-pure-pursuit``; without it, its class is named ``mjchain_rpp:
RegulatedPurePursuit`` from the example's source folder). The sweep: the leaderboard's circle
task (30 s, 100 Hz) from a 40 × 25 grid of start poses, sampled mode, one vectorized instance
over the batch (`mjchain.batch`); the single run: the same scenario's sampled mode (median
`ModeResult.wall_time` of 10 singles, measured between the sweep's repetitions). The sweep time
is the batch's own wall time from ``sweep.json``. Prints the figures and the ratio.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
LEADERBOARD = ROOT / "scenarios" / "leaderboard" / "leaderboard.yaml"
TARGET = 8.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--kind", default="regulated_pure_pursuit")
    args = ap.parse_args(argv)

    from mjchain.modes import get_mode
    from mjchain.registry import RegistryError, resolve
    from mjchain.scenario import Scenario
    from mjchain.studies.leaderboard import load_leaderboard
    from mjchain.sweep import load_sweep, run_sweep

    kind = args.kind
    try:
        resolve(kind)
    except RegistryError:
        sys.path.insert(0, str(ROOT / "examples" / "regulated-pure-pursuit" / "src"))
        kind = "mjchain_rpp:RegulatedPurePursuit"
    board = load_leaderboard(LEADERBOARD).with_controllers([kind])
    data = board.scenario_data("circle", list(board.controllers)[-1])  # the added column
    data["modes"] = ["sampled"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "base.yaml").write_text(json.dumps(data))
        xs = ", ".join(f"{v:.4f}" for v in np.linspace(-1.5, -0.5, 40))
        ys = ", ".join(f"{v:.4f}" for v in np.linspace(-1.5, -0.5, 25))
        (tmp / "sweep.yaml").write_text(
            "name: plugin1000\nbase: base.yaml\nmodes: [sampled]\n"
            f"grid:\n  robot.start.x: [{xs}]\n  robot.start.y: [{ys}]\n"
        )
        sweep = load_sweep(tmp / "sweep.yaml")
        scenario = Scenario.from_data(data, tmp / "base.yaml", "base")
        single = get_mode("sampled")
        singles, batches, statuses = [], [], {}
        for _ in range(args.reps):
            singles += [single(scenario).wall_time for _ in range(10 // args.reps + 1)]
            res = run_sweep(sweep, tmp / "out", progress=False, jobs=1, resume=False)
            batches.append(res.info["batch_wall_time"]["sampled"])
            statuses = res.info["counts"]["sampled"]
    s, b = statistics.median(singles), statistics.median(batches)
    ratio = s / (b / 1000)
    ticks = scenario.n_ticks + 1
    print(f"controller: {kind} (vectorized), task circle, 30 s at 100 Hz, sampled")
    print(f"single run: {s * 1e3:.1f} ms (median of {len(singles)}), {s / ticks * 1e6:.2f} µs/tick")
    print(
        f"1,000-run sweep: {b:.2f} s (median of {len(batches)}), "
        f"{b / 1000 / ticks * 1e6:.3f} µs per run-tick; statuses {statuses}"
    )
    verdict = "PASS" if ratio >= TARGET else "MISS"
    print(f"per-run throughput, sweep / single: {ratio:.1f}× (target ≥ {TARGET:g}×): {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
