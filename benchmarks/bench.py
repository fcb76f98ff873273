"""The benchmark of issue #6: speed of each mode against its targets, into results/bench.md.

    python benchmarks/bench.py [--reps 5] [--out results/bench.md] [--only PART]... [--quick]

PART is one of physics, mujoco, sampled, ideal, suite, peer. The logic (and what each part
measures) is `mjchain.bench`; ``mjchain bench`` takes the same options.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from mjchain import bench


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    bench.add_arguments(parser)
    return bench.main(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
