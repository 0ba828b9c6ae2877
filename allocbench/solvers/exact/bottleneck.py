"""Exact solvers for the bottleneck family: thresholding with a matching test, and the min-max MILP.

The bottleneck assignment minimises the longest flight max c_{i sigma(i)}, and among the
assignments that achieve it, the total. Thresholding (Burkard, Dell'Amico and Martello,
*Assignment Problems*, SIAM 2012, Section 6.2): the optimal value t* is the least cost t for which
the pairs with c_ij <= t hold a complete matching. It is found by successive minimax augmenting
paths (:mod:`allocbench.solvers.exact.bottleneck_kernel`, compiled); the binary search over the sorted
distinct costs with a Hopcroft-Karp probe each (:func:`bottleneck_value_bisect`) is kept as the
reference and the fallback without numba. Then one linear assignment on the pairs with c_ij <= t*
gives the least total. The result is certified by :func:`allocbench.certify.family_evidence.certify_bottleneck`.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem
from allocbench.core.result import SolveResult
from allocbench.solvers.base import register


def matching_size(allowed: NDArray[np.bool_]) -> int:
    """Size of a maximum matching of the bipartite graph of the allowed pairs (Hopcroft-Karp)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_bipartite_matching
    if not allowed.any():
        return 0
    matched = maximum_bipartite_matching(csr_matrix(allowed), perm_type="column")
    return int((matched >= 0).sum())


def bottleneck_value(costs: NDArray[np.float64]) -> float:
    """The least t such that the pairs with cost <= t hold a complete assignment."""
    from allocbench.core.compiled import kernel
    minimax_threshold = kernel("allocbench.solvers.exact.bottleneck_kernel", "minimax_threshold")
    if minimax_threshold is None:  # numba unavailable or switched off: the binary search finds the same value
        return bottleneck_value_bisect(costs)
    served = costs if costs.shape[0] <= costs.shape[1] else costs.T
    value, _ = minimax_threshold(np.ascontiguousarray(served, dtype=np.float64))
    if not math.isfinite(value):
        raise ValueError("no complete assignment: the allowed pairs hold no matching of every UAV or task")
    return float(value)


def bottleneck_value_bisect(costs: NDArray[np.float64]) -> float:
    """The least t such that the pairs with cost <= t hold a complete assignment, by binary search
    over the distinct costs with one Hopcroft-Karp matching per probe (the reference)."""
    n_pairs = min(costs.shape)
    finite = np.isfinite(costs)
    values = np.unique(costs[finite])
    # every row (column) on the fully served side needs one pair: t is at least its cheapest
    served_axis = 1 if costs.shape[0] <= costs.shape[1] else 0
    floor = float(np.where(finite, costs, np.inf).min(axis=served_axis).max())
    low, high = int(np.searchsorted(values, floor)), len(values) - 1
    while low < high:
        middle = (low + high) // 2
        if matching_size(costs <= values[middle]) == n_pairs:
            high = middle
        else:
            low = middle + 1
    return float(values[low])


def restricted(costs: NDArray[np.float64], threshold: float) -> NDArray[np.float64]:
    """The costs with every pair longer than ``threshold`` forbidden."""
    return np.where(costs <= threshold, costs, np.inf)


@register("bottleneck-threshold", "exact",
          "thresholding: the least longest flight by minimax augmenting paths, then LSA for the least total",
          families=("bottleneck",), compiled=True)
def bottleneck_threshold(problem: Problem, rng: np.random.Generator) -> SolveResult:
    """Exact min-max assignment, ties broken by the least total."""
    from scipy.optimize import linear_sum_assignment
    start = time.perf_counter()
    costs = problem.costs
    value = bottleneck_value(costs)
    searched = time.perf_counter()
    rows, cols = linear_sum_assignment(restricted(costs, value))
    assignment: list[int | None] = [None] * problem.n_uavs
    for i, j in zip(rows, cols):
        assignment[int(i)] = int(j)
    return SolveResult(assignment=tuple(assignment), cost=value, status="optimal", family="bottleneck",
                       message=f"threshold {value:.10g} (search {searched - start:.3f} s, least total by LSA "
                               f"{time.perf_counter() - searched:.3f} s)")


def bottleneck_milp(problem: Problem, engine: str) -> SolveResult:
    """Phase 1, min t subject to every served flight <= t (a MILP); phase 2, the least total among
    the pairs no longer than t (the assignment MILP on those pairs), both on the same engine."""
    import allocbench.solvers.exact.milp_tools as milp
    from allocbench.solvers.exact.lap_milp import lap_cvxpy, lap_ortools
    start = time.perf_counter()
    costs = problem.costs
    rows, cols = np.nonzero(np.isfinite(costs))
    weights = costs[rows, cols]
    uav_side = problem.n_uavs <= problem.n_tasks  # the fully served side carries the flight-length rows
    served_of, other_of = (rows, cols) if uav_side else (cols, rows)
    served_count, other_count = ((problem.n_uavs, problem.n_tasks) if uav_side
                                 else (problem.n_tasks, problem.n_uavs))
    limit = problem.time_limit_s
    if engine == "cvxpy":
        import cvxpy as cp
        x, peak = cp.Variable(len(rows), boolean=True), cp.Variable()
        served = milp.rows_of(served_of, served_count)
        flights = milp.rows_of(served_of, served_count, weights)
        model = cp.Problem(cp.Minimize(peak), [served @ x == 1, milp.rows_of(other_of, other_count) @ x <= 1,
                                               flights @ x <= peak])
        with milp.native_stdout_silenced():
            model.solve(solver=cp.HIGHS, **milp.highs_options(limit, zero_gap=True))
        chosen = None if x.value is None else np.asarray(x.value) > 0.5
        optimal = model.status == cp.OPTIMAL
        label = f"HiGHS {model.status}"
    else:
        from ortools.linear_solver import pywraplp
        solver = pywraplp.Solver.CreateSolver("SCIP")
        xs = [solver.BoolVar(f"x{k}") for k in range(len(rows))]
        peak_var = solver.NumVar(-solver.infinity(), solver.infinity(), "t")
        for side, count, equal in ((served_of, served_count, True), (other_of, other_count, False)):
            for members in filter(None, milp.members_of(side, count)):
                total = solver.Sum([xs[k] for k in members])
                solver.Add(total == 1 if equal else total <= 1)
                if equal:
                    solver.Add(solver.Sum([float(weights[k]) * xs[k] for k in members]) <= peak_var)
        solver.Minimize(peak_var)
        if limit is not None:
            solver.SetTimeLimit(milp.time_limit_ms(limit))
        with milp.native_stdout_silenced():
            status = solver.Solve(milp.scip_zero_gap())
        has = status in (pywraplp.Solver.OPTIMAL, pywraplp.Solver.FEASIBLE)
        chosen = np.array([v.solution_value() > 0.5 for v in xs]) if has else None
        optimal = status == pywraplp.Solver.OPTIMAL
        label = f"SCIP {'OPTIMAL' if optimal else status}"
    if chosen is None or not chosen.any():
        return SolveResult(assignment=(None,) * problem.n_uavs, cost=math.inf, family="bottleneck",
                           status="time_limit" if limit is not None else "error",
                           message=f"{label}, phase 1 found none")
    value = float(weights[chosen].max())
    left = None if limit is None else max(1.0, limit - (time.perf_counter() - start))
    second = Problem(restricted(costs, value), time_limit_s=left)
    phase2 = (lap_cvxpy if engine == "cvxpy" else lap_ortools)(second)
    status = "optimal" if optimal and phase2.status == "optimal" else ("time_limit" if phase2.status in
                                                                       ("optimal", "time_limit") else phase2.status)
    return SolveResult(assignment=phase2.assignment, cost=value, status=status, family="bottleneck",
                       message=f"phase 1 {label}, longest flight {value:.10g}; phase 2 {phase2.message}")
