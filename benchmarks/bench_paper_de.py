"""paper-de: the shipped implementation (compiled generations, counted by the harness's compiled
evaluation) vs its numpy loop and a plain vectorised numpy reading of Algorithm 1, timed side by
side in one process, and their success-rate distributions compared.

    python benchmarks/bench_paper_de.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import best_of_interleaved  # noqa: E402

import allocbench  # noqa: E402
from allocbench.analysis.metrics import wilson_interval  # noqa: E402
from allocbench.core.problem import Problem  # noqa: E402
from allocbench.solvers.heuristics.encoding import padded_costs  # noqa: E402
from allocbench.solvers.heuristics.paper_de import run_paper_de  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def plain_paper_de(costs: np.ndarray, rng: np.random.Generator, n_pop=100, f=0.5, cr=0.9, budget=20_000):
    """Algorithm 1 read literally, vectorised the obvious way: donors from a shuffled row per
    target (argsort of a random Np x Np matrix, target excluded) and the repair as a double argsort.
    It reads the matrix directly (no counted problem): the reference for the shipped solver's speed."""
    padded = padded_costs(Problem(costs))
    size = len(padded)

    def fitness(perms):
        return padded[np.arange(size), perms].sum(axis=-1)
    pop = np.argsort(rng.random((n_pop, size)), axis=1)
    fit = fitness(pop)
    nfe, best = n_pop, fit.min()
    while nfe + n_pop <= budget:
        keys = rng.random((n_pop, n_pop))
        np.fill_diagonal(keys, np.inf)
        r1, r2, r3 = np.argsort(keys, axis=1)[:, :3].T
        mutant = np.argsort(np.argsort(pop[r3] + f * (pop[r1] - pop[r2]), axis=1, kind="stable"), axis=1)
        trial = np.where((rng.random(n_pop) < cr)[:, None], mutant, pop)
        trial_fit = fitness(trial)
        better = trial_fit < fit
        pop[better], fit[better] = trial[better], trial_fit[better]
        best = min(best, trial_fit.min())
        nfe += n_pop
    return best


def shipped(costs: np.ndarray, rng: np.random.Generator) -> float:
    """The registered paper-de on a fresh harness-counted problem (every evaluation counted):
    compiled generations, each counted by the harness's compiled evaluation."""
    problem = Problem(costs)
    run_paper_de(problem, rng)
    return problem.log.best_cost


def numpy_loop(costs: np.ndarray, rng: np.random.Generator) -> float:
    """The same solver's numpy loop (the fallback without numba), counted by ``evaluate_many``."""
    problem = Problem(costs)
    run_paper_de(problem, rng, compiled=False)
    return problem.log.best_cost


def timed_runs(function, costs, seeds):
    start = time.perf_counter()
    values = [function(costs, np.random.default_rng(s)) for s in seeds]
    return time.perf_counter() - start, np.array(values)


def main() -> None:
    inst = allocbench.load_instance(ROOT / "instances" / "paper" / "simple-r5.json")
    costs = allocbench.cost_matrix(inst, "fast")
    seeds = range(30)
    for function in (shipped, numpy_loop, plain_paper_de):  # warm up (numba's kernels load)
        timed_runs(function, costs, range(2))
    fast, loop, plain = best_of_interleaved([lambda f=f: timed_runs(f, costs, seeds)
                                             for f in (shipped, numpy_loop, plain_paper_de)], repeat=5)
    print("30 runs x 20,000 evaluations, n = 10 (paper simple case, fast model), best of 5 interleaved rounds:")
    print(f"  shipped paper-de (compiled)  {fast:.3f} s")
    print(f"  its numpy loop               {loop:.3f} s")
    print(f"  plain numpy reading          {plain:.3f} s")
    print(f"  ratio shipped / plain = {fast / plain:.3f} (target <= 0.1);  numpy loop / plain = {loop / plain:.2f}")
    same = [shipped(costs, np.random.default_rng(s)) == numpy_loop(costs, np.random.default_rng(s)) for s in seeds]
    print(f"  shipped and numpy loop: the same best cost in {sum(same)} of {len(same)} seeds")

    hard = allocbench.cost_matrix(allocbench.load_instance(ROOT / "instances" / "paper" / "complex-two-zones.json"), "fast")
    optimum = allocbench.solve(hard, "lsa").cost
    many = range(1000, 1400)
    _, a = timed_runs(shipped, hard, many)
    _, b = timed_runs(plain_paper_de, hard, many)
    wins_a, wins_b = int((a <= optimum * (1 + 1e-9)).sum()), int((b <= optimum * (1 + 1e-9)).sum())
    lo_a, hi_a = wilson_interval(wins_a, len(a))
    lo_b, hi_b = wilson_interval(wins_b, len(b))
    table = np.array([[wins_a, len(a) - wins_a], [wins_b, len(b) - wins_b]])
    print(f"\npaper complex case, two zones, fast model: success over {len(a)} seeds each "
          "(the two implementations draw different random streams):")
    print(f"  shipped  {wins_a / len(a):.3f}  [{lo_a:.3f}, {hi_a:.3f}]")
    print(f"  plain    {wins_b / len(b):.3f}  [{lo_b:.3f}, {hi_b:.3f}]")
    print(f"  Fisher exact test p = {stats.fisher_exact(table)[1]:.3f};  "
          f"KS test on final costs p = {stats.ks_2samp(a, b).pvalue:.3f}")


if __name__ == "__main__":
    main()
