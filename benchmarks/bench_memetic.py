"""memetic-de per run against paper-de, side by side in one process (n = 10, the paper's simple case
under the fast model, budget 20,000): the shipped memetic-de (compiled generations), its numpy
loop, and the per-trial loop the generations replaced (``run_memetic_de_steady``) with its compiled
and its numpy 2-exchange. Then the success of the shipped and the per-trial loop on a 100 x 100
instance at a budget where the generations matter, with Fisher's exact test on the successes and Mann-Whitney U on the final costs.

    python benchmarks/bench_memetic.py [--runs 30] [--seeds 150]
"""

from __future__ import annotations

import argparse
import functools
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import allocbench.solvers.heuristics.memetic_de as memetic  # noqa: E402
from allocbench import cost_matrix, load_instance, solve  # noqa: E402
from allocbench.core.problem import Problem  # noqa: E402


def per_run(costs, solver: str, runs: int) -> float:
    solve(costs, solver, seed=0)  # warm: imports, numba's cache
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        for seed in range(runs):
            solve(costs, solver, seed=seed)
        best = min(best, (time.perf_counter() - start) / runs)
    return best


def with_loop(costs, runs: int, loop, two_exchange=None) -> float:
    shipped_loop, shipped_exchange = memetic.run_memetic_de, memetic.two_exchange
    memetic.run_memetic_de = loop
    if two_exchange is not None:
        memetic.two_exchange = two_exchange
    try:
        return per_run(costs, "memetic-de", runs)
    finally:
        memetic.run_memetic_de, memetic.two_exchange = shipped_loop, shipped_exchange


def success(costs, optimum: float, loop, budget: int, seeds: int) -> np.ndarray:
    found = []
    for seed in range(seeds):
        problem = Problem(costs, budget=budget)
        loop(problem, np.random.default_rng(seed))
        found.append(problem.log.best_cost)
    return np.array(found)


def main() -> None:
    from scipy.stats import fisher_exact, mannwhitneyu

    from allocbench.instances.generate import write_layout
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--seeds", type=int, default=150)
    args = parser.parse_args()
    costs = cost_matrix(load_instance(ROOT / "instances" / "paper" / "simple-r5.json"), "fast")
    paper = per_run(costs, "paper-de", args.runs)
    shipped = per_run(costs, "memetic-de", args.runs)
    numpy_loop = with_loop(costs, args.runs, functools.partial(memetic.run_memetic_de, compiled=False))
    steady = with_loop(costs, args.runs, memetic.run_memetic_de_steady)
    steady_numpy = with_loop(costs, args.runs, memetic.run_memetic_de_steady, memetic.two_exchange_numpy)
    print("| solver | s / run | ratio to paper-de |\n|---|---|---|")
    print(f"| paper-de | {paper:.4f} | 1 |")
    print(f"| memetic-de, compiled generations (shipped) | {shipped:.4f} | **{shipped / paper:.2f}×** |")
    print(f"| memetic-de, its numpy loop (the same runs) | {numpy_loop:.4f} | {numpy_loop / paper:.2f}× |")
    print(f"| memetic-de, per-trial loop, compiled 2-exchange (kept as a reference) | {steady:.4f} | {steady / paper:.2f}× |")
    print(f"| memetic-de, per-trial loop, numpy 2-exchange | {steady_numpy:.4f} | {steady_numpy / paper:.2f}× |")

    with tempfile.TemporaryDirectory() as folder:
        (path,) = write_layout("uniform", 100, 100, 3, 79, 1, folder)
        big = cost_matrix(load_instance(path), "exact")
    optimum = solve(big, "lsa").cost
    budget = 60_000
    old = success(big, optimum, memetic.run_memetic_de_steady, budget, args.seeds)
    new = success(big, optimum, memetic.run_memetic_de, budget, args.seeds)
    hits = [int((v <= optimum * (1 + 1e-9)).sum()) for v in (old, new)]
    fisher = fisher_exact([[hits[0], args.seeds - hits[0]], [hits[1], args.seeds - hits[1]]])[1]
    print(f"\nuniform 100 x 100, 3 zones (generate seed 79), exact model, budget {budget:,}, {args.seeds} seeds:")
    print("| loop | success | mean gap |\n|---|---|---|")
    for name, values, hit in (("per-trial (reference)", old, hits[0]), ("compiled generations (shipped)", new, hits[1])):
        print(f"| {name} | {hit} / {args.seeds} | {(values / optimum - 1).mean():.5%} |")
    print(f"\nFisher's exact test on the successes p = {fisher:.3f}; Mann-Whitney U on the final costs "
          f"p = {mannwhitneyu(old, new).pvalue:.3f}")


if __name__ == "__main__":
    main()
