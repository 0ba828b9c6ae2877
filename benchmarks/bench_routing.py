"""The routing engines side by side (issue 25's speed targets): CP-SAT's circuits and the MTZ MILP
(cvxpy/HiGHS) on seeded random instances, total and makespan, each under one time limit; what each
proves, in what time, and the gap between its best and its bound where it does not close.

    python benchmarks/bench_routing.py [--sizes 3x12 5x20 10x60] [--limit 60] [--seed 25]

Instances: UAVs and tasks uniform in [0, 100]^2, one base per UAV, no zones (the legs' geometry does
not change the engines' work), closed tours, no limits. Each engine is warmed on a 2 x 4 instance
first (imports, CP-SAT start-up), so the times are the solves'.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import allocbench
from allocbench.families.routing import routing_data


def instance(n_uavs: int, n_tasks: int, objective: str, seed: int):
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(n_uavs, n_tasks)))
    xy = rng.uniform(0, 100, (n_uavs + n_tasks, 2))
    legs = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    return routing_data(legs, n_uavs, objective)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["3x12", "5x20", "10x60"])
    parser.add_argument("--limit", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=25)
    args = parser.parse_args()
    for engine in ("cpsat", "milp-cvxpy"):
        allocbench.solve(instance(2, 4, "makespan", 0), solver=engine, time_limit_s=10)
    print(f"time limit {args.limit:g} s per engine and instance")
    print("| size | objective | engine | status | s | best | engine's bound | gap to bound |")
    print("|---|---|---|---|---|---|---|---|")
    for size in args.sizes:
        n_uavs, n_tasks = (int(x) for x in size.split("x"))
        for objective in ("total", "makespan"):
            data = instance(n_uavs, n_tasks, objective, args.seed)
            for engine in ("cpsat", "milp-cvxpy"):
                start = time.perf_counter()
                result = allocbench.solve(data, solver=engine, time_limit_s=args.limit)
                seconds = time.perf_counter() - start
                bound = result.lower_bound
                gap = (result.cost - bound) / bound if math.isfinite(result.cost) and bound > 0 else math.nan
                print(f"| {n_uavs} x {n_tasks} | {objective} | {engine} | {result.status} | {seconds:.1f} | "
                      f"{result.cost:.6g} | {bound:.6g} | {gap:.2%} |", flush=True)


if __name__ == "__main__":
    main()
