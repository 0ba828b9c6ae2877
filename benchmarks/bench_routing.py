"""The routing engines side by side (issue 25's speed targets): CP-SAT's circuits and the MTZ MILP
(cvxpy/HiGHS) on seeded random instances, total and makespan, and on the committed domain prize
instances, each under one time limit; what each proves, in what time, the gap between its best and
its bound where it does not close, and that bound against the best known (the best of PyVRP after
``--reference`` seconds, memetic-de after ``--budget`` evaluations and both engines).

    python benchmarks/bench_routing.py [--sizes 3x12 5x20 10x60] [--limit 60] [--seed 25] [--reference 10]
                                       [--budget 200000]

Instances: UAVs and tasks uniform in [0, 100]^2, one base per UAV, no zones (the legs' geometry does
not change the engines' work), closed tours, no limits; prize: instances/routing's domain benchmark
instances (5 x 30 and 10 x 60: open tours, time limits), maximised, so the bound is an upper bound.
Each engine is warmed on a 2 x 4 instance first (imports, CP-SAT start-up), so the times are the
solves'.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import allocbench
from allocbench.families.routing import routing_data
from allocbench.instances.instance_file import parse_instance

ROOT = Path(__file__).resolve().parent.parent
PRIZE = ("routing-prize-domain-u5-t30-z0-f5000-r40-140-s25-000",
         "routing-prize-domain-u10-t60-z0-f10000-r40-140-s25-000")


def instance(n_uavs: int, n_tasks: int, objective: str, seed: int):
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(n_uavs, n_tasks)))
    xy = rng.uniform(0, 100, (n_uavs + n_tasks, 2))
    legs = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    return routing_data(legs, n_uavs, objective)


def committed(name: str):
    path = ROOT / "data" / "routing-frontier" / f"{name}.json"
    return allocbench.problem_data(parse_instance(json.loads(path.read_text()), str(path)), "euclidean")


def cases(sizes: list[str], seed: int):
    for size in sizes:
        n_uavs, n_tasks = (int(x) for x in size.split("x"))
        for objective in ("total", "makespan"):
            yield f"{n_uavs} x {n_tasks}", objective, instance(n_uavs, n_tasks, objective, seed)
    for name in PRIZE:
        data = committed(name)
        yield f"{data.extra.n_uavs} x {data.extra.n_tasks} (domain)", "prize", data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["3x12", "5x20", "10x60"])
    parser.add_argument("--limit", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=25)
    parser.add_argument("--reference", type=float, default=10.0, help="PyVRP's seconds for the best known")
    parser.add_argument("--budget", type=int, default=200_000, help="memetic-de's evaluations for the best known")
    args = parser.parse_args()
    for engine in ("cpsat", "milp-cvxpy"):
        allocbench.solve(instance(2, 4, "makespan", 0), solver=engine, time_limit_s=10)
    print(f"time limit {args.limit:g} s per engine and instance; best known: the best of PyVRP ({args.reference:g} s), "
          f"memetic-de ({args.budget:,} evaluations), both seed 1, and the two engines")
    print("| size | objective | engine | status | s | best | engine's bound | gap to bound | best known | "
          "bound vs best known |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for size, objective, data in cases(args.sizes, args.seed):
        sense = -1.0 if objective == "prize" else 1.0
        known = [allocbench.solve(data, solver="pyvrp", params={"seconds": args.reference}, seed=1).cost,
                 allocbench.solve(data, solver="memetic-de", seed=1, budget=args.budget).cost]
        rows = []
        for engine in ("cpsat", "milp-cvxpy"):
            start = time.perf_counter()
            result = allocbench.solve(data, solver=engine, time_limit_s=args.limit)
            rows.append((engine, result, time.perf_counter() - start))
            known.append(result.cost)
        finite = [sense * c for c in known if math.isfinite(c)]
        best_known = sense * min(finite) if finite else math.nan
        for engine, result, seconds in rows:
            bound, best = result.lower_bound, result.cost
            gap = sense * (best - bound) / abs(bound) if math.isfinite(best) and bound > 0 else math.nan
            versus = sense * (best_known - bound) / abs(bound) if math.isfinite(best_known) and bound > 0 else math.nan
            print(f"| {size} | {objective} | {engine} | {result.status} | {seconds:.1f} | {best:.6g} | {bound:.6g} | "
                  f"{gap:.2%} | {best_known:.6g} | {versus:.2%} |", flush=True)

if __name__ == "__main__":
    main()
