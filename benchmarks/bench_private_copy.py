"""Where `solve`'s excess over LSA goes at large n: the private copy `Problem` makes of the matrix,
by numpy's allocator and by the anonymous memory map it now uses, each taken alone and right after
an LSA; scipy's LSA on the caller's matrix, on each copy, on the read-only view `Problem` hands a
solver (which scipy copies) and on the mapped copy of it that the `lsa` solver hands scipy; and
`solve` itself. All in one process, in rounds, each timing printed (the spread is the finding, so
no minimum is taken). Last, what scipy's LSA allocates for a writeable and a read-only matrix.

    python benchmarks/bench_private_copy.py [--n 5000] [--rounds 3]
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import allocbench  # noqa: E402
from allocbench.core.problem import Problem, private_copy  # noqa: E402


def timed(function):
    start = time.perf_counter()
    value = function()
    return time.perf_counter() - start, value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=5000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(args.n)  # bench_certificate's matrix of this size
    uavs, tasks = rng.uniform(0, 1000, (args.n, 2)), rng.uniform(0, 1000, (args.n, 2))
    costs = np.hypot(uavs[:, None, 0] - tasks[None, :, 0], uavs[:, None, 1] - tasks[None, :, 1])
    allocbench.solve(costs[:300, :300], "lsa")  # imports and numba's kernels outside the timings
    columns = ("numpy copy alone", "LSA(caller's)", "numpy copy after LSA", "LSA(numpy copy)",
               "mapped copy after LSA", "LSA(mapped copy)", "LSA(Problem(costs).costs)",
               "LSA(private_copy(Problem(costs).costs)), as the lsa solver", "solve(lsa)")
    print(f"n = {args.n}, seconds:")
    print("| round | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for round_ in range(1, args.rounds + 1):
        alone, _ = timed(lambda: np.array(costs))
        lsa, _ = timed(lambda: linear_sum_assignment(costs))
        numpy_after, numpy_copy = timed(lambda: np.array(costs))
        lsa_numpy, _ = timed(lambda: linear_sum_assignment(numpy_copy))
        del numpy_copy
        mapped_after, mapped_copy = timed(lambda: private_copy(costs))
        lsa_mapped, _ = timed(lambda: linear_sum_assignment(mapped_copy))
        del mapped_copy
        problem = Problem(costs)  # what solve's "lsa" hands to scipy: a read-only view of the mapped copy
        lsa_problem, _ = timed(lambda: linear_sum_assignment(problem.costs))
        lsa_solver, _ = timed(lambda: linear_sum_assignment(private_copy(problem.costs)))
        del problem
        solve, _ = timed(lambda: allocbench.solve(costs, "lsa"))
        figures = (alone, lsa, numpy_after, lsa_numpy, mapped_after, lsa_mapped, lsa_problem, lsa_solver, solve)
        print(f"| {round_} | " + " | ".join(f"{t:.2f}" for t in figures) + f" |  solve / LSA = {solve / lsa:.2f}")
    small = costs[:2000, :2000].copy()
    for writeable in (True, False):
        small.setflags(write=writeable)
        tracemalloc.start()
        linear_sum_assignment(small)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"scipy LSA on a {'writeable' if writeable else 'read-only'} 2000 x 2000 matrix "
              f"({small.nbytes / 1e6:.0f} MB): {peak / 1e6:.1f} MB allocated at its peak")


if __name__ == "__main__":
    main()
