"""Exact solvers and the certificate: solve time for n = 10, 100, 500, 1000, side by side in one run;
model building and solving timed separately for the MILP paths.

    python benchmarks/bench_exact_solvers.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import best_of  # noqa: E402

import allocbench  # noqa: E402
from allocbench.certify.certificate import certify  # noqa: E402
from allocbench.solvers import SOLVERS  # noqa: E402
from allocbench.solvers.base import AssignmentProblem  # noqa: E402
from allocbench.solvers.exact.lap_milp import build_cvxpy_model, build_ortools_model  # noqa: E402

MILP_MAX_N = 500  # the MILP paths take minutes beyond this on 2 cores


def milp_phases(problem):
    import cvxpy as cp
    out = {}
    start = time.perf_counter()
    model, *_ = build_cvxpy_model(problem)
    model.get_problem_data(cp.HIGHS)  # cvxpy compiles here; solve() reuses the compiled chain
    built = time.perf_counter()
    from allocbench.solvers.exact.milp_tools import native_stdout_silenced
    with native_stdout_silenced():
        model.solve(solver=cp.HIGHS, output_flag=False)
    out["milp-cvxpy"] = (built - start, model.solver_stats.solve_time)
    start = time.perf_counter()
    solver, *_ = build_ortools_model(problem)
    built = time.perf_counter()
    solver.Solve()
    out["milp-ortools"] = (built - start, time.perf_counter() - built)
    return out


def main() -> None:
    for name in SOLVERS:  # warm imports so no solver pays for them in its first timing
        if SOLVERS[name].kind == "exact" and SOLVERS[name].supports("lap"):
            allocbench.solve([[1.0, 2.0], [2.0, 1.0]], solver=name)
    print(f"{'n':>5} {'solver':<14} {'seconds':>9}  {'vs lsa':>7}  notes")
    for n in (10, 100, 500, 1000):
        costs = np.random.default_rng(n).uniform(0, 1000, (n, n))
        problem = AssignmentProblem(costs)
        rng = np.random.default_rng(0)
        lsa = best_of(lambda: SOLVERS["lsa"].function(problem, rng))
        assignment = SOLVERS["lsa"].function(problem, rng).assignment
        rows = [("lsa", lsa, "")]
        rows.append(("ortools-lsa", best_of(lambda: SOLVERS["ortools-lsa"].function(problem, rng)), "scaled integers"))
        cert = best_of(lambda: certify(costs, assignment))
        assert certify(costs, assignment).proven
        if n <= MILP_MAX_N:
            for name, (build, solve) in milp_phases(problem).items():
                rows.append((name, build + solve, f"build {build:.3f} s + solve {solve:.3f} s"))
        else:
            rows.append(("milp-*", float("nan"), f"not run above n = {MILP_MAX_N}"))
        rows.append(("certificate", cert, "Bellman-Ford potentials + verification"))
        for name, seconds, note in rows:
            print(f"{n:>5} {name:<14} {seconds:9.4f}  {seconds / lsa:7.2f}  {note}")


if __name__ == "__main__":
    main()
