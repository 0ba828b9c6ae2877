"""CP-SAT's routing proofs by its worker count, side by side in one run: the routing benchmark's seeded
instances (see ``bench_routing.py``) solved by the shipped engine (its bounds, cut and start) with
``WORKERS`` set to each count in turn, ``--repeats`` times each, one solve at a time.

    python benchmarks/bench_cpsat_workers.py [--sizes 3x12 5x20] [--workers 2 4] [--limit 60] [--repeats 2]

Why it exists: with two workers CP-SAT's portfolio runs one full-problem search (``default_lp``); with
four it adds ``core`` and ``no_lp``. The engine ships 4 (``solvers/exact/routing_cpsat.py``); this
measures what that changes on this machine's two cores. A proof's time varies between repeats with
the workers' interleaving, hence the repeats, each printed.
"""

from __future__ import annotations

import argparse
import math
import time

from bench_routing import instance

import allocbench.solvers.exact.routing_cpsat as routing_cpsat


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["3x12", "5x20"])
    parser.add_argument("--workers", nargs="+", type=int, default=[2, 4])
    parser.add_argument("--limit", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--seed", type=int, default=25)
    args = parser.parse_args()
    shipped = routing_cpsat.WORKERS
    routing_cpsat.solve_routing_cpsat(instance(2, 4, "makespan", 0).extra, 10.0)  # warm: imports, start-up
    print(f"time limit {args.limit:g} s; CP-SAT as shipped ({shipped} workers) but for the count in each row")
    print("| size | objective | workers | each repeat: status, s, gap to its bound |\n|---|---|---|---|")
    for size in args.sizes:
        n_uavs, n_tasks = (int(x) for x in size.split("x"))
        for objective in ("total", "makespan"):
            data = instance(n_uavs, n_tasks, objective, args.seed).extra
            for workers in args.workers:
                routing_cpsat.WORKERS = workers  # the engine reads it at each solve
                cells = []
                for _ in range(args.repeats):
                    start = time.perf_counter()
                    claim = routing_cpsat.solve_routing_cpsat(data, args.limit)
                    seconds = time.perf_counter() - start
                    gap = (claim.value - claim.bound) / claim.bound if math.isfinite(claim.value) and claim.bound > 0 \
                        else math.nan
                    cells.append(f"{claim.status} {seconds:.1f} s, {gap:.2%}")
                print(f"| {n_uavs} x {n_tasks} | {objective} | {workers} | {'; '.join(cells)} |", flush=True)
    routing_cpsat.WORKERS = shipped


if __name__ == "__main__":
    main()
