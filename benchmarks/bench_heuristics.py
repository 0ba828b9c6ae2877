"""memetic-de's targets at a 20,000-evaluation budget on random uniform instances, measured beside
paper-de and the baselines in one run: >= 95% success at n = 10, and a mean gap at least ten times
smaller than paper-de's at n = 50.

    python benchmarks/bench_heuristics.py
"""

from __future__ import annotations

import numpy as np

import allocbench
from allocbench.analysis.metrics import wilson_interval
from allocbench.instances.generate import generate_instance
from allocbench.instances.instance_file import parse_instance

SOLVERS = ("memetic-de", "paper-de", "random-search", "greedy")


def measure(n: int, instances: int, runs: int) -> dict[str, dict[str, float]]:
    out = {s: {"wins": 0, "runs": 0, "gaps": [], "seconds": 0.0} for s in SOLVERS}
    for index in range(instances):
        inst = parse_instance(generate_instance("uniform", n, n, 2, 2024, index), f"uniform-{n}-{index}")
        costs = allocbench.cost_matrix(inst, "exact")
        optimum = allocbench.solve(costs, "lsa").cost
        for solver in SOLVERS:
            for run in range(1 if solver == "greedy" else runs):
                result = allocbench.solve(costs, solver=solver, seed=1000 * index + run, budget=20_000)
                cell = out[solver]
                cell["wins"] += result.cost <= optimum * (1 + 1e-9)
                cell["runs"] += 1
                cell["gaps"].append((result.cost - optimum) / optimum)
                cell["seconds"] += result.wall_time_s
    return out


def main() -> None:
    allocbench.solve([[1.0, 2.0], [2.0, 1.0]], "lsa")  # warm imports
    for n, instances, runs in ((10, 20, 10), (50, 10, 5)):
        cells = measure(n, instances, runs)
        print(f"n = {n}: {instances} uniform instances with 2 zones (exact model), {runs} runs each, budget 20,000")
        for solver, c in cells.items():
            lo, hi = wilson_interval(int(c["wins"]), c["runs"])
            print(f"  {solver:<14} success {c['wins'] / c['runs']:6.1%} [{lo:.2f}, {hi:.2f}]  "
                  f"mean gap {np.mean(c['gaps']):10.5%}  mean {c['seconds'] / c['runs']:.4f} s/run")
        memetic, paper = np.mean(cells["memetic-de"]["gaps"]), np.mean(cells["paper-de"]["gaps"])
        ratio = f"{paper / memetic:.3g}" if memetic > 0 else "inf (memetic-de's gap is 0)"
        print(f"  paper-de mean gap / memetic-de mean gap = {ratio} (target >= 10 at n = 50)\n")


if __name__ == "__main__":
    main()
