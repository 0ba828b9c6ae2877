"""The certificate and `solve(costs, "lsa")` against scipy's LSA called directly, side by side in one
process (best of 5 rounds, the three calls in turn within a round): the compiled potentials
(constraint generation: Bellman-Ford rounds over the rows whose label fell, SPFA over the pairs
they found violated) and the numpy Bellman-Ford rounds they replaced, each followed by the same
independent verification.

    python benchmarks/bench_certificate.py [--sizes 1000 2000 5000]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent)]

from common import best_of, best_of_interleaved  # noqa: E402

import allocbench  # noqa: E402
from allocbench.certify.certificate import certify, potentials, verify  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[1000, 2000, 5000])
    args = parser.parse_args()
    certify(np.eye(300) + 1, tuple(range(300)))  # numba compiles (or loads its cache) outside the timings
    print("| n | scipy LSA | solve(lsa) incl. certificate | certificate (compiled) | certificate (numpy "
          "Bellman-Ford, the reference) |")
    print("|---|---|---|---|---|")
    for n in args.sizes:
        rng = np.random.default_rng(n)
        uavs, tasks = rng.uniform(0, 1000, (n, 2)), rng.uniform(0, 1000, (n, 2))
        costs = np.hypot(uavs[:, None, 0] - tasks[None, :, 0], uavs[:, None, 1] - tasks[None, :, 1])
        assignment = tuple(int(j) for j in linear_sum_assignment(costs)[1])
        result = allocbench.solve(costs, "lsa")
        assert result.proven
        lsa, solve, compiled = best_of_interleaved([
            lambda: linear_sum_assignment(costs), lambda: allocbench.solve(costs, "lsa"),
            lambda: verify(costs, assignment, *potentials(costs, assignment, compiled=True))])
        reference = best_of(lambda: verify(costs, assignment, *potentials(costs, assignment, compiled=False)),
                            repeat=1)
        print(f"| {n} | {lsa:.3f} s | {solve / lsa:.2f}× | {compiled / lsa:.2f}× | {reference / lsa:.2f}× |")


if __name__ == "__main__":
    main()
