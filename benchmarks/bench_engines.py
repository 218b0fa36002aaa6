"""Wall time of our model against Exudyn's on the same scenario, side by side in one process.

Scenario: prescribed drives on the smooth-start circle, 4 beam elements per driven link, h = 1 ms on both
sides (at which both are mesh- and step-converged to well inside the agreement of `flexrobot compare`).
Prints the median of several repetitions and the ratio; asserts nothing.

    .venv/bin/python benchmarks/bench_engines.py [--t-end 3.5] [--repeat 3]
"""

import argparse
import statistics
import time

from flexrobot.config import default_config
from flexrobot.dynamics import PrescribedDriveRun
from flexrobot.engines.exudyn_engine import simulate_prescribed
from flexrobot.trajectories import smooth_circle


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=3.5)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"{'case':28s} {'flexrobot (s)':>14s} {'Exudyn (s)':>11s} {'ratio Exudyn/ours':>18s}")
    for load in (0, 3):
        for rigid in (True, False):
            cfg = default_config().with_load(load)
            ours, exu = [], []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                PrescribedDriveRun(cfg, smooth_circle(), args.t_end, rigid=rigid).run()
                ours.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                simulate_prescribed(cfg, smooth_circle(), args.t_end, rigid=rigid, elements=4)
                exu.append(time.perf_counter() - t0)
            a, b = statistics.median(ours), statistics.median(exu)
            name = f"k={load} {'rigid' if rigid else 'flexible, 4 elements'}"
            print(f"{name:28s} {a:14.2f} {b:11.2f} {b / a:18.2f}")
    print(f"(simulated time {args.t_end} s each; medians of {args.repeat}; wall includes model set-up and the "
          "static equilibrium)")


if __name__ == "__main__":
    main()
