"""The Python API the CLI wraps: solve a cost matrix with any solver, count its work, certify the answer."""

from __future__ import annotations

import contextlib
import math
import time
import warnings
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .certificate import certify
from .problem import BudgetExhausted, Problem, TimeLimitReached, as_assignment, as_task_array
from .solvers import DEFAULT_BUDGET, SolveResult, SolverSpec, resolve_solver
from .solvers.base import assignment_cost, check_cost_matrix

FAILED_STATUSES = ("error", "crashed", "timeout", "infeasible", "unavailable")


def _returned_assignment(value: Any, n_uavs: int) -> tuple[tuple[int | None, ...] | None, str, str]:
    """(assignment or None, the solver's status, the solver's message) from what a solver returned."""
    if value is None:
        return None, "", ""
    if isinstance(value, SolveResult):
        return tuple(value.assignment), value.status, value.message
    return as_assignment(as_task_array(value, n_uavs)), "", ""


def _complete(costs: NDArray[np.float64], assignment: tuple[int | None, ...]) -> str:
    """Why ``assignment`` is not a complete assignment of ``costs`` ('' when it is)."""
    try:
        tasks = as_task_array(assignment, costs.shape[0])
    except ValueError as exc:
        return str(exc)
    used = tasks[tasks >= 0]
    if (used >= costs.shape[1]).any():
        return f"task {int(used[used >= costs.shape[1]][0])} does not exist"
    if len(np.unique(used)) != len(used):
        return "a task is given to two UAVs"
    if len(used) != min(costs.shape):
        return f"it serves {len(used)} pairs, expected {min(costs.shape)}"
    return ""


def solve(costs: ArrayLike, solver: Any = "lsa", seed: int | np.random.Generator | None = None,
          budget: int = DEFAULT_BUDGET, time_limit_s: float | None = None,
          params: dict[str, Any] | None = None) -> SolveResult:
    """Solve the assignment problem ``costs`` (n_uavs x n_tasks, inf = forbidden) and certify it.

    The solver sees a :class:`allocbench.problem.Problem` whose ``evaluate`` the harness counts;
    ``nfe``, ``nfe_to_best`` and ``history`` come from that count, never from the solver, and the
    reported assignment is the best one the solver evaluated (or returned, counted once more).

    Parameters
    ----------
    costs : array_like
        Cost matrix; when n_uavs >= n_tasks every task gets one UAV, else every UAV one task.
    solver : str or callable
        A registry name (``allocbench solvers`` lists them), ``package.module:callable``, or a
        callable ``solver(problem, rng)`` returning an assignment, a SolveResult, or None (then the
        best assignment it evaluated is its result).
    seed : int, Generator or None
        Normalised with ``numpy.random.default_rng``.
    budget : int
        Cost evaluations a heuristic may spend (default 20,000 = Np 100 x G 200, as in the paper).
    time_limit_s : float, optional
        Wall-time limit: passed to the MILP solvers; a heuristic is stopped at its next evaluation.
    params : dict, optional
        The solver's parameters (``allocbench solvers`` lists them), also writable in the label as
        ``"paper-de[tie_break=random]"``; an unknown name or a bad value raises ValueError naming
        it. ``budget`` overrides ``budget`` for this solver.

    Returns
    -------
    SolveResult
        ``cost`` is recomputed from ``costs``; ``proven`` is True only when the dual certificate of
        :mod:`allocbench.certificate`, computed from the costs and the assignment alone, verifies.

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
    spec = resolve_solver(solver, params)
    problem = Problem(matrix, budget=int(spec.budget or budget), time_limit_s=time_limit_s, params=spec.params)
    rng = np.random.default_rng(seed)
    seed_value = int(seed) if isinstance(seed, (int, np.integer)) else None
    start = time.perf_counter()
    stopped = ""
    value: Any = None
    with warnings_recorded() as caught:
        try:
            value = spec.function(problem, rng)
        except BudgetExhausted as exc:  # the problem stopped the solver: a clean end of the run
            stopped = str(exc)
            if isinstance(exc, TimeLimitReached):
                stopped = f"time_limit: {stopped}"
        elapsed = time.perf_counter() - start
        result = finish(matrix, spec, problem, value, elapsed, seed_value, stopped)
    if caught:
        result = replace(result, message="; ".join(m for m in (result.message, *caught) if m))
    return result


@contextlib.contextmanager
def warnings_recorded() -> Iterator[list[str]]:
    """Warnings raised while solving (cvxpy's "Solution may be inaccurate", numpy overflow) become
    part of the result's message instead of raw text on stderr."""
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as records:
        warnings.simplefilter("always")
        yield caught
    for w in records:
        text = str(w.message).strip().splitlines()
        line = f"warning: {w.category.__name__}: {text[0] if text else ''}"
        if line not in caught:
            caught.append(line)


def _failed(spec: SolverSpec, problem: Problem, status: str, message: str, elapsed: float,
            seed: int | None) -> SolveResult:
    log = problem._log
    return SolveResult(assignment=(None,) * problem.n_uavs, cost=math.inf, status=status, message=message,
                       nfe=log.nfe, wall_time_s=elapsed, solver=spec.name, seed=seed, read_costs=log.read_costs)


def finish(matrix: NDArray[np.float64], spec: SolverSpec, problem: Problem, value: Any, elapsed: float,
           seed: int | None, stopped: str = "") -> SolveResult:
    """Turn what a solver returned into a checked result: re-scored, counted, certified."""
    log = problem._log
    try:
        returned, claimed_status, claimed_message = _returned_assignment(value, problem.n_uavs)
    except ValueError as exc:
        return _failed(spec, problem, "error", f"the solver returned a malformed assignment: {exc}", elapsed, seed)
    if returned is not None and (why := _complete(matrix, returned)):
        if spec.kind == "exact" and claimed_status in FAILED_STATUSES + ("time_limit",):
            return _failed(spec, problem, claimed_status, claimed_message or why, elapsed, seed)
        return _failed(spec, problem, "error", f"the solver returned an invalid assignment: {why}", elapsed, seed)
    messages = [m for m in (claimed_message, stopped.removeprefix("time_limit: ")) if m]
    if spec.kind == "exact":
        if returned is None:
            return _failed(spec, problem, claimed_status or "error",
                           claimed_message or "the solver returned no assignment", elapsed, seed)
        assignment, status = returned, claimed_status or "feasible"
        nfe = nfe_to_best = 0
        history: tuple[tuple[float, ...], ...] = ()
    else:
        if returned is not None:
            cost = assignment_cost(matrix, returned)
            better = math.isfinite(cost) and cost < log.best_cost - 1e-12 * max(1.0, abs(cost))
            if better or log.best_tasks is None:
                # a result the solver never evaluated through the problem: the harness counts it
                if problem.remaining >= 1 - log.tolerance:
                    problem.evaluate(returned)
                else:
                    messages.append("it returned an assignment better than any it evaluated with no budget left "
                                    "to count it; the best counted one is reported")
        if log.best_tasks is None:
            return _failed(spec, problem, "error", "; ".join(messages + ["the solver evaluated no assignment"]),
                           elapsed, seed)
        assignment = as_assignment(log.best_tasks)
        status = "time_limit" if stopped.startswith("time_limit") else "feasible"
        nfe = log.nfe
        nfe_to_best = int(math.ceil(log.nfe_to_best - log.tolerance)) if log.nfe_to_best else 0
        history = tuple(log.history)
        if log.history and log.history[-1][0] < nfe:
            history += ((nfe, log.best_cost, elapsed),)
    cost = assignment_cost(matrix, assignment)
    if not math.isfinite(cost):
        return SolveResult(assignment=assignment, cost=cost, status="infeasible", nfe=nfe, nfe_to_best=nfe_to_best,
                           wall_time_s=elapsed, history=history, solver=spec.name, seed=seed,
                           message="; ".join(messages + ["the assignment uses a forbidden pair"]),
                           read_costs=log.read_costs)
    start = time.perf_counter()
    witness = cheaper_assignment(matrix, cost) if spec.kind == "heuristic" else None
    if witness is not None:
        proven, verdict = False, f"not optimal: an assignment of cost {witness:.10g} exists"
    else:
        certificate = certify(matrix, assignment)
        proven, verdict = certificate.proven, certificate.message
    certificate_s = time.perf_counter() - start
    return SolveResult(assignment=assignment, cost=cost, status=status, proven=proven, nfe=nfe,
                       nfe_to_best=nfe_to_best, wall_time_s=elapsed, history=history, solver=spec.name, seed=seed,
                       message="; ".join(messages + [verdict]), read_costs=log.read_costs,
                       certificate_s=certificate_s)


def cheaper_assignment(costs: NDArray[np.float64], cost: float) -> float | None:
    """The cost of a strictly cheaper assignment than ``cost`` (scipy's LSA, re-scored here), or None.

    Settles "not optimal" for a heuristic's answer at the price of one LSA solve, where the
    Bellman-Ford certificate would need up to n rounds to find the negative cycle. "Optimal" is
    still only ever said by the independent certificate.
    """
    from scipy.optimize import linear_sum_assignment
    try:
        rows, cols = linear_sum_assignment(costs)
    except ValueError:
        return None
    witness = float(costs[rows, cols].sum())
    if math.isfinite(witness) and witness < cost - 1e-9 * max(1.0, abs(cost)):
        return witness
    return None
