"""The assignment MILP (lap, and bottleneck's second phase) in cvxpy/HiGHS and OR-Tools/SCIP.

Each returns the engine's own claim (``status="optimal"``); whether the optimum is *proven* is
decided afterwards by the family's certificate, which trusts none of them.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem as AssignmentProblem
from allocbench.core.result import SolveResult
from allocbench.solvers.base import assignment_cost
from allocbench.solvers.exact.milp_tools import (
    highs_refusal,
    highs_without_incumbent,
    members_of,
    native_stdout_silenced,
    rows_of,
    solve_with_highs,
    time_limit_ms,
    too_large_for_milp,
)


def _assignment_from_pairs(n_uavs: int, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> tuple[int | None, ...]:
    out: list[int | None] = [None] * n_uavs
    for i, j in zip(rows, cols):
        out[int(i)] = int(j)
    return tuple(out)


def _result(problem: AssignmentProblem, assignment: tuple[int | None, ...], status: str,
            message: str = "") -> SolveResult:
    return SolveResult(assignment=assignment, cost=assignment_cost(problem.costs, assignment),
                       status=status, message=message)


def _failure(problem: AssignmentProblem, status: str, message: str) -> SolveResult:
    return SolveResult(assignment=(None,) * problem.n_uavs, cost=math.inf, status=status, message=message)


def _incidence(problem: AssignmentProblem) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    rows, cols = np.nonzero(np.isfinite(problem.costs))
    return rows, cols, problem.costs[rows, cols]


def _assignment_from_x(problem: AssignmentProblem, rows: NDArray[np.int64], cols: NDArray[np.int64],
                       x: NDArray[np.float64]) -> tuple[int | None, ...]:
    chosen = np.asarray(x) > 0.5
    return _assignment_from_pairs(problem.n_uavs, rows[chosen], cols[chosen])


def build_cvxpy_model(problem: AssignmentProblem):  # -> (cvxpy.Problem, variable, rows, cols)
    """Boolean assignment variables for the finite pairs; equality on the side that is fully served."""
    import cvxpy as cp
    rows, cols, weights = _incidence(problem)
    x = cp.Variable(len(rows), boolean=True)
    by_uav, by_task = rows_of(rows, problem.n_uavs), rows_of(cols, problem.n_tasks)
    if problem.n_uavs <= problem.n_tasks:
        constraints = [by_uav @ x == 1, by_task @ x <= 1]
    else:
        constraints = [by_uav @ x <= 1, by_task @ x == 1]
    return cp.Problem(cp.Minimize(weights @ x), constraints), x, rows, cols


def lap_cvxpy(problem: AssignmentProblem) -> SolveResult:
    """The assignment MILP in cvxpy, solved by HiGHS (a formulation cross-check)."""
    import cvxpy as cp
    refusal = highs_refusal(costs=problem.costs)
    if refusal:
        return _failure(problem, *refusal)
    start = time.perf_counter()
    model, x, rows, cols = build_cvxpy_model(problem)
    built = time.perf_counter()
    failed = solve_with_highs(model, problem.time_limit_s)
    if failed:
        return _failure(problem, "error", failed)
    total = time.perf_counter() - built
    engine = model.solver_stats.solve_time if model.solver_stats is not None else None
    engine = total if engine is None else engine
    # cvxpy compiles the model inside solve(): count that compilation as model building
    timing = f"build {built - start + total - engine:.3f} s, solve {engine:.3f} s"
    stopped = highs_without_incumbent(model, x, problem.time_limit_s)
    if stopped:
        reason = "HiGHS: infeasible" if stopped == "infeasible" else f"HiGHS status {model.status}"
        return _failure(problem, stopped, f"{reason} ({timing})")
    assignment = _assignment_from_x(problem, rows, cols, x.value)
    status = "optimal" if model.status == cp.OPTIMAL else "time_limit"
    return _result(problem, assignment, status, f"HiGHS {model.status}; {timing}")


def build_ortools_model(problem: AssignmentProblem, backend: str = "SCIP"):  # -> (solver, vars, rows, cols)
    """The same MILP in OR-Tools' linear solver wrapper."""
    from ortools.linear_solver import pywraplp
    solver = pywraplp.Solver.CreateSolver(backend)
    if solver is None:
        raise ImportError(f"OR-Tools has no {backend} backend")
    rows, cols, weights = _incidence(problem)
    xs = [solver.BoolVar(f"x{k}") for k in range(len(rows))]
    by_uav, by_task = members_of(rows, problem.n_uavs), members_of(cols, problem.n_tasks)
    uav_equal = problem.n_uavs <= problem.n_tasks
    for members in by_uav:
        total = solver.Sum([xs[k] for k in members])
        solver.Add(total == 1 if uav_equal else total <= 1)
    for members in by_task:
        total = solver.Sum([xs[k] for k in members])
        solver.Add(total <= 1 if uav_equal else total == 1)
    objective = solver.Objective()
    for var, weight in zip(xs, weights):
        objective.SetCoefficient(var, float(weight))
    objective.SetMinimization()
    return solver, xs, rows, cols


def lap_ortools(problem: AssignmentProblem) -> SolveResult:
    """The assignment MILP in OR-Tools with SCIP: a different modelling layer *and* a different
    MIP engine from HiGHS, so the two cross-check each other."""
    too_large = too_large_for_milp("SCIP", costs=problem.costs)
    if too_large:
        return _failure(problem, "error", too_large)
    try:
        from ortools.linear_solver import pywraplp
        start = time.perf_counter()
        solver, xs, rows, cols = build_ortools_model(problem)
    except ImportError as exc:
        return _failure(problem, "unavailable", str(exc))
    built = time.perf_counter()
    if problem.time_limit_s is not None:
        solver.SetTimeLimit(time_limit_ms(problem.time_limit_s))  # 0 would mean no limit
    with native_stdout_silenced():
        status = solver.Solve()
    timing = f"build {built - start:.3f} s, solve {time.perf_counter() - built:.3f} s"
    names = {pywraplp.Solver.OPTIMAL: "OPTIMAL", pywraplp.Solver.FEASIBLE: "FEASIBLE",
             pywraplp.Solver.INFEASIBLE: "INFEASIBLE", pywraplp.Solver.UNBOUNDED: "UNBOUNDED",
             pywraplp.Solver.ABNORMAL: "ABNORMAL", pywraplp.Solver.NOT_SOLVED: "NOT_SOLVED",
             pywraplp.Solver.MODEL_INVALID: "MODEL_INVALID"}
    name = names.get(status, str(status))
    if status == pywraplp.Solver.INFEASIBLE:
        return _failure(problem, "infeasible", f"SCIP: infeasible ({timing})")
    if status not in (pywraplp.Solver.OPTIMAL, pywraplp.Solver.FEASIBLE):
        stopped = status == pywraplp.Solver.NOT_SOLVED and problem.time_limit_s is not None
        what = "stopped by the time limit without an incumbent" if stopped else "did not solve the model"
        return _failure(problem, "time_limit" if stopped else "error", f"SCIP {name}: {what} ({timing})")
    assignment = _assignment_from_x(problem, rows, cols, np.array([v.solution_value() for v in xs]))
    label = "optimal" if status == pywraplp.Solver.OPTIMAL else "time_limit"
    return _result(problem, assignment, label, f"SCIP {'OPTIMAL' if label == 'optimal' else 'FEASIBLE'}; {timing}")
