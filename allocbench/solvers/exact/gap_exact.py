"""Exact engines for the generalized assignment problem: the MILP through cvxpy/HiGHS and OR-Tools/SCIP, and CP-SAT.

The model (Martello and Toth, *Knapsack Problems*, Wiley 1990, Chapter 7):

    min  sum_ij c_ij x_ij   s.t.  sum_i x_ij = 1 (each task j),  sum_j w_ij x_ij <= B_i (each UAV i),
         x_ij in {0, 1}, and x_ij = 0 where c_ij is forbidden or w_ij > B_i.

Each engine is asked for a zero optimality gap; ``status="optimal"`` is returned only when the
engine reports optimality at that gap. What *proven* means is decided afterwards
(:mod:`allocbench.api`): the solution is re-checked by :mod:`allocbench.families`, and the sweep
compares the engines that finished.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from allocbench import families
from allocbench.core.problem import Problem
from allocbench.core.result import SolveResult
from allocbench.solvers.exact.milp_tools import (
    highs_refusal,
    highs_without_incumbent,
    members_of,
    native_stdout_silenced,
    rows_of,
    scip_zero_gap,
    solve_with_highs,
    time_limit_ms,
    too_large_for_milp,
)

ZERO_GAP = 1e-12  # a relative MIP gap this small is rounding of a zero gap, not a gap
CPSAT_WORKERS = 2  # this machine's cores; CP-SAT is a portfolio and is weak on one worker


def usable_pairs(problem: Problem) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(rows, cols) of the pairs a solution may use: finite cost and weight within the capacity."""
    return np.nonzero(families.usable_pairs(problem.costs, problem.weights, problem.capacities))


def _failure(problem: Problem, status: str, message: str, bound: float = math.nan) -> SolveResult:
    return SolveResult(assignment=(None,) * problem.n_tasks, cost=math.inf, status=status, message=message,
                       lower_bound=bound, family="gap")


def _solution(problem: Problem, rows: NDArray[np.int64], cols: NDArray[np.int64], x: NDArray[np.float64],
              status: str, message: str, bound: float) -> SolveResult:
    """The UAV of each task from the chosen pairs; a task left without one (an inexact
    incumbent) becomes None, which the independent check rejects."""
    owner: list[int | None] = [None] * problem.n_tasks
    chosen = np.asarray(x) > 0.5
    for i, j in zip(rows[chosen], cols[chosen]):
        owner[int(j)] = int(i)
    return SolveResult(assignment=tuple(owner), cost=math.nan, status=status, message=message, lower_bound=bound,
                       family="gap")


def gap_cvxpy(problem: Problem) -> SolveResult:
    """The GAP MILP in cvxpy, solved by HiGHS with mip_rel_gap = mip_abs_gap = 0."""
    import cvxpy as cp
    refusal = highs_refusal(costs=problem.costs, weights=problem.weights)
    if refusal:
        return _failure(problem, *refusal)
    start = time.perf_counter()
    rows, cols = usable_pairs(problem)
    x = cp.Variable(len(rows), boolean=True)
    by_task = rows_of(cols, problem.n_tasks)
    by_uav = rows_of(rows, problem.n_uavs, problem.weights[rows, cols])
    model = cp.Problem(cp.Minimize(problem.costs[rows, cols] @ x),
                       [by_task @ x == 1, by_uav @ x <= problem.capacities])
    failed = solve_with_highs(model, problem.time_limit_s, zero_gap=True)
    if failed:
        return _failure(problem, "error", failed)
    info = model.solver_stats.extra_stats if model.solver_stats is not None else None
    bound = float(getattr(info, "mip_dual_bound", math.nan)) if info is not None else math.nan
    gap = float(getattr(info, "mip_gap", math.nan)) if info is not None else math.nan
    timing = f"{time.perf_counter() - start:.3f} s"
    stopped = highs_without_incumbent(model, x, problem.time_limit_s)
    if stopped == "infeasible":
        return _failure(problem, stopped, f"HiGHS: no assignment within the capacities ({timing})")
    if stopped:
        return _failure(problem, stopped, f"HiGHS status {model.status}, no incumbent ({timing})", bound)
    # HiGHS reports (primal - dual) / primal, which rounding leaves at ~1e-16 after a zero-gap solve;
    # a NaN gap (not reported) is not a nonzero gap
    optimal = model.status == cp.OPTIMAL and not gap > ZERO_GAP
    message = f"HiGHS {model.status}, gap {gap:.3g}, bound {bound:.10g}; {timing}"
    return _solution(problem, rows, cols, x.value, "optimal" if optimal else "time_limit", message, bound)


def gap_ortools(problem: Problem) -> SolveResult:
    """The GAP MILP in OR-Tools' linear solver, solved by SCIP with a relative gap of 0."""
    from ortools.linear_solver import pywraplp
    too_large = too_large_for_milp("SCIP", costs=problem.costs, weights=problem.weights)
    if too_large:
        return _failure(problem, "error", too_large)
    solver = pywraplp.Solver.CreateSolver("SCIP")
    if solver is None:
        return _failure(problem, "unavailable", "OR-Tools has no SCIP backend")
    start = time.perf_counter()
    rows, cols = usable_pairs(problem)
    xs = [solver.BoolVar(f"x{k}") for k in range(len(rows))]
    by_task, by_uav = members_of(cols, problem.n_tasks), members_of(rows, problem.n_uavs)
    weights, capacities = problem.weights, problem.capacities
    for members in by_task:
        solver.Add(solver.Sum([xs[k] for k in members]) == 1)
    for i, members in enumerate(by_uav):
        if members:
            solver.Add(solver.Sum([float(weights[rows[k], cols[k]]) * xs[k] for k in members]) <= float(capacities[i]))
    objective = solver.Objective()
    for var, weight in zip(xs, problem.costs[rows, cols]):
        objective.SetCoefficient(var, float(weight))
    objective.SetMinimization()
    if problem.time_limit_s is not None:
        solver.SetTimeLimit(time_limit_ms(problem.time_limit_s))
    with native_stdout_silenced():
        status = solver.Solve(scip_zero_gap())
    timing = f"{time.perf_counter() - start:.3f} s"
    if status == pywraplp.Solver.INFEASIBLE:
        return _failure(problem, "infeasible", f"SCIP: no assignment within the capacities ({timing})")
    if status not in (pywraplp.Solver.OPTIMAL, pywraplp.Solver.FEASIBLE):
        stopped = status == pywraplp.Solver.NOT_SOLVED and problem.time_limit_s is not None
        return _failure(problem, "time_limit" if stopped else "error", f"SCIP status {status}, no incumbent ({timing})")
    bound = float(objective.BestBound())
    x = np.array([v.solution_value() for v in xs])
    optimal = status == pywraplp.Solver.OPTIMAL
    message = f"SCIP {'OPTIMAL' if optimal else 'FEASIBLE'}, bound {bound:.10g}; {timing}"
    return _solution(problem, rows, cols, x, "optimal" if optimal else "time_limit", message, bound)


def _integral(values: NDArray[np.float64]) -> bool:
    finite = values[np.isfinite(values)]
    return bool(np.all(finite == np.rint(finite)) and (finite.size == 0 or np.abs(finite).max() < 2 ** 40))


def gap_cpsat(problem: Problem) -> SolveResult:
    """The GAP as a CP-SAT model. CP-SAT needs integers: with integral costs, weights and capacities
    the model is the problem itself and CP-SAT's OPTIMAL is a claim of optimality; otherwise costs
    are rounded at a power-of-two resolution, weights rounded up and capacities down (so every
    CP-SAT solution is feasible), and its answer is only ever a feasible solution (status
    ``time_limit``-free ``feasible``), never a claim of optimality."""
    from ortools.sat.python import cp_model
    start = time.perf_counter()
    rows, cols = usable_pairs(problem)
    costs, weights, capacities = problem.costs[rows, cols], problem.weights[rows, cols], problem.capacities
    exact = _integral(costs) and _integral(weights) and _integral(capacities)
    if exact:
        int_costs, int_weights, int_caps, scale, shift = (costs.astype(np.int64), weights.astype(np.int64),
                                                          capacities.astype(np.int64), 1.0, 0.0)
    else:
        shift = float(costs.min())
        span = max(float(costs.max()) - shift, 1e-300)
        scale = 2.0 ** math.floor(math.log2(2.0 ** 40 / (span * max(1, problem.n_tasks))))
        int_costs = np.rint((costs - shift) * scale).astype(np.int64)
        wscale = 2.0 ** math.floor(math.log2(2.0 ** 40 / max(float(capacities.max()), float(weights.max()), 1e-300)))
        int_weights = np.ceil(weights * wscale).astype(np.int64)
        int_caps = np.floor(capacities * wscale).astype(np.int64)
    model = cp_model.CpModel()
    xs = [model.new_bool_var(f"x{k}") for k in range(len(rows))]
    by_task, by_uav = members_of(cols, problem.n_tasks), members_of(rows, problem.n_uavs)
    for members in by_task:
        model.add_exactly_one(xs[k] for k in members)
    for i, members in enumerate(by_uav):
        if members:
            model.add(sum(int(int_weights[k]) * xs[k] for k in members) <= int(int_caps[i]))
    model.minimize(sum(int(int_costs[k]) * xs[k] for k in range(len(rows))))
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = CPSAT_WORKERS
    if problem.time_limit_s is not None:
        solver.parameters.max_time_in_seconds = float(problem.time_limit_s)
    status = solver.solve(model)
    timing = f"{time.perf_counter() - start:.3f} s"
    name = solver.status_name(status)
    if status == cp_model.INFEASIBLE:
        if exact:
            return _failure(problem, "infeasible", f"CP-SAT: no assignment within the capacities ({timing})")
        return _failure(problem, "error", f"CP-SAT: the rounded model (weights up, capacities down) is infeasible "
                                          f"({timing}); that proves nothing about the problem")
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        stopped = status == cp_model.UNKNOWN and problem.time_limit_s is not None
        return _failure(problem, "time_limit" if stopped else "error", f"CP-SAT {name}, no incumbent ({timing})")
    x = np.array([solver.value(v) for v in xs], dtype=float)
    if exact:
        bound = float(solver.best_objective_bound)
        optimal = status == cp_model.OPTIMAL
        return _solution(problem, rows, cols, x, "optimal" if optimal else "time_limit",
                         f"CP-SAT {name}, bound {bound:.10g}; {timing}", bound)
    return _solution(problem, rows, cols, x, "feasible",
                     f"CP-SAT {name} on a rounded model (costs to 2^-{int(math.log2(scale))}, weights up, "
                     f"capacities down): a feasible solution, not a proof; {timing}", math.nan)
