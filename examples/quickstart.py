"""Quickstart: run the paper's Fig. 2 scenario from Python and read the arrays (about 1 s).

    python examples/quickstart.py

`mjchain.run` returns one numpy array per channel and mode, and the summary; it writes nothing
unless given ``log_dir`` (then the run folder: summary.json and run.mcap).
"""

from pathlib import Path

import numpy as np

import mjchain

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper" / "fig2-circle-kexp.yaml"

run = mjchain.run(SCENARIO, modes=["sampled", "mujoco"])
for mode, s in run.modes.items():
    error = np.hypot(s.x - s.xr, s.y - s.yr)  # m, per control tick
    outcome = run.summary["modes"][mode]
    print(
        f"{mode:<8} {outcome['status']:<9} {s.n} ticks to t = {s.t[-1]:g} s: position error "
        f"{error[0]:.3f} m -> {error[-1]:.2e} m, max |rate| {np.abs(s.rate).max():.3g} rad/s, "
        f"peaking onset {outcome['peaking_onset']}"
    )
