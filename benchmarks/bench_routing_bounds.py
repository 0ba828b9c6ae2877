"""What CP-SAT's own bounds cost before its search: the arc LP and the farthest-tasks bound on the
routing benchmark's seeded instances, each within the share of the time limit CP-SAT gives them
(``LP_SHARE`` of ``--limit``), with the seconds each took and the share left unused.

    python benchmarks/bench_routing_bounds.py [--sizes 3x12 5x20 10x60] [--limit 60] [--seed 25]

The instances are bench_routing.py's (uniform points, no zones, closed tours, no limits).
"""

from __future__ import annotations

import argparse
import time

from bench_routing import instance

from allocbench.solvers.exact.routing_cpsat import LP_SHARE, _bounds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["3x12", "5x20", "10x60"])
    parser.add_argument("--limit", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=25)
    args = parser.parse_args()
    _bounds(instance(2, 4, "makespan", 0).extra, 10.0)  # imports and CP-SAT's start-up
    print(f"time limit {args.limit:g} s: the bounds' share {LP_SHARE * args.limit:g} s")
    print("| size | objective | s (both bounds) | share used | bounds found |")
    print("|---|---|---|---|---|")
    for size in args.sizes:
        n_uavs, n_tasks = (int(x) for x in size.split("x"))
        for objective in ("total", "makespan"):
            data = instance(n_uavs, n_tasks, objective, args.seed).extra
            start = time.perf_counter()
            found = _bounds(data, args.limit)
            seconds = time.perf_counter() - start
            print(f"| {n_uavs} x {n_tasks} | {objective} | {seconds:.2f} | {seconds / (LP_SHARE * args.limit):.0%} | "
                  f"{'; '.join(b.words() for b in found) or 'none'} |", flush=True)


if __name__ == "__main__":
    main()
