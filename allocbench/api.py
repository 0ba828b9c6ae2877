"""The Python API the CLI wraps: solve a cost matrix with any solver and certify the answer."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .certificate import certify
from .solvers import DEFAULT_BUDGET, AssignmentProblem, SolveResult, resolve_solver
from .solvers.base import assignment_cost, check_cost_matrix, is_complete_assignment


def _as_result(value: Any, problem: AssignmentProblem) -> SolveResult:
    """User solvers may return a SolveResult or just the assignment (task of each UAV)."""
    if isinstance(value, SolveResult):
        return value
    assignment = tuple(None if j is None else int(j) for j in value)
    return SolveResult(assignment=assignment, cost=assignment_cost(problem.costs, assignment), status="feasible")


def solve(costs: ArrayLike, solver: Any = "lsa", seed: int | np.random.Generator | None = None,
          budget: int = DEFAULT_BUDGET, time_limit_s: float | None = None) -> SolveResult:
    """Solve the assignment problem ``costs`` (n_uavs x n_tasks, inf = forbidden) and certify it.

    Parameters
    ----------
    costs : array_like
        Cost matrix; when n_uavs >= n_tasks every task gets one UAV, else every UAV one task.
    solver : str or callable
        A registry name (``allocbench solvers`` lists them), ``package.module:callable``, or a
        callable ``solver(problem, rng)`` returning a SolveResult or an assignment sequence.
    seed : int, Generator or None
        Normalised with ``numpy.random.default_rng``.
    budget : int
        Cost evaluations a heuristic may spend (default 20,000 = Np 100 x G 200, as in the paper).
    time_limit_s : float, optional
        Wall-time limit passed to the MILP solvers.

    Returns
    -------
    SolveResult
        ``proven`` is True only when the dual certificate of :mod:`allocbench.certificate`,
        computed from the costs and the assignment alone, verifies.

    Examples
    --------
    >>> import allocbench
    >>> sol = allocbench.solve([[4.0, 1.0], [2.0, 3.0]], solver="lsa")
    >>> sol.assignment, sol.cost, sol.proven
    ((1, 0), 3.0, True)
    """
    if int(budget) < 1:
        raise ValueError(f"budget must be at least 1 evaluation, got {budget}")
    matrix = check_cost_matrix(costs)
    spec = resolve_solver(solver)
    problem = AssignmentProblem(matrix, budget=int(budget), time_limit_s=time_limit_s)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    result = _as_result(spec.function(problem, rng), problem)
    elapsed = time.perf_counter() - start
    seed_value = seed if isinstance(seed, (int, np.integer)) else None
    result = replace(result, solver=spec.name, wall_time_s=elapsed, seed=seed_value)
    if result.nfe > problem.budget and spec.kind == "heuristic":
        return replace(result, status="error", proven=False,
                       message=f"solver used {result.nfe} evaluations, over the budget of {problem.budget}")
    if not is_complete_assignment(matrix, result.assignment):
        status = result.status if result.status in ("infeasible", "time_limit", "error", "unavailable") else "error"
        return replace(result, status=status, proven=False,
                       message=result.message or "the solver returned an incomplete assignment")
    cost = assignment_cost(matrix, result.assignment)
    if not np.isfinite(cost):
        return replace(result, cost=cost, status="infeasible", proven=False,
                       message="the assignment uses a forbidden pair")
    certificate = certify(matrix, result.assignment)
    return replace(result, cost=cost, proven=certificate.proven,
                   message="; ".join(m for m in (result.message, certificate.message) if m))
