"""memetic-de per run against paper-de, side by side in one process (n = 10, the paper's simple case
under the fast model, budget 20,000): the compiled 2-exchange (numba) and the numpy loop it
replaced, which give the same runs (the tests check it).

    python benchmarks/bench_memetic.py [--runs 30]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import allocbench.solvers.memetic_de as memetic  # noqa: E402
from allocbench import cost_matrix, load_instance, solve  # noqa: E402


def per_run(costs, solver: str, runs: int) -> float:
    solve(costs, solver, seed=0)  # warm: imports, numba's cache
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        for seed in range(runs):
            solve(costs, solver, seed=seed)
        best = min(best, (time.perf_counter() - start) / runs)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    args = parser.parse_args()
    costs = cost_matrix(load_instance(ROOT / "instances" / "paper" / "simple-r5.json"), "fast")
    paper = per_run(costs, "paper-de", args.runs)
    compiled = per_run(costs, "memetic-de", args.runs)
    shipped = memetic.two_exchange
    memetic.two_exchange = memetic.two_exchange_numpy
    try:
        numpy_loop = per_run(costs, "memetic-de", args.runs)
    finally:
        memetic.two_exchange = shipped
    print(f"paper-de                          {paper:.4f} s/run")
    print(f"memetic-de, compiled 2-exchange   {compiled:.4f} s/run  ({compiled / paper:.2f}x paper-de)")
    print(f"memetic-de, numpy 2-exchange      {numpy_loop:.4f} s/run  ({numpy_loop / paper:.2f}x paper-de)")


if __name__ == "__main__":
    main()
