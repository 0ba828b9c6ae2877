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
from numpy.typing import ArrayLike

from allocbench.core.family import get_family
from allocbench.core.problem import BudgetExhausted, Problem, TimeLimitReached, as_assignment
from allocbench.families import ProblemData, as_data, check_solution
from allocbench.families.lap import cheaper_assignment  # noqa: F401 - its old home
from allocbench.solvers import DEFAULT_BUDGET, SolveResult, SolverSpec, resolve_solver

FAILED_STATUSES = ("error", "crashed", "timeout", "infeasible", "unavailable")


def solve(costs: ArrayLike, solver: Any = None, seed: int | np.random.Generator | None = None,
          budget: int = DEFAULT_BUDGET, time_limit_s: float | None = None,
          params: dict[str, Any] | None = None, problem: str | None = None, weights: ArrayLike | None = None,
          capacities: ArrayLike | None = None) -> SolveResult:
    """Solve an allocation problem with any solver, count its work, and check (certify) the answer.

    The solver sees a :class:`allocbench.core.problem.Problem` whose ``evaluate`` the harness counts;
    ``nfe``, ``nfe_to_best`` and ``history`` come from that count, never from the solver, and the
    reported assignment is the best one the solver evaluated (or returned, counted once more).

    Parameters
    ----------
    costs : array_like or ProblemData
        Cost matrix (n_uavs x n_tasks, inf or None = forbidden), or a
        :class:`allocbench.families.ProblemData` (see :func:`allocbench.problem_data`). For lap
        and bottleneck, when n_uavs >= n_tasks every task gets one UAV, else every UAV one task.
    solver : str or callable, optional
        A registry name (``allocbench solvers`` lists them), ``package.module:callable``, or a
        callable ``solver(problem, rng)`` returning an assignment, a SolveResult, or None (then the
        best assignment it evaluated is its result). Default: the family's exact solver (``lsa``,
        ``milp-cvxpy`` for gap, ``bottleneck-threshold``).
    seed : int, Generator or None
        Normalised with ``numpy.random.default_rng``.
    budget : int
        Cost evaluations a heuristic may spend (default 20,000 = Np 100 x G 200, as in the paper).
    time_limit_s : float, optional
        Wall-time limit: passed to the MILP solvers; a heuristic is stopped at its next evaluation.
        It starts after the solver's numba kernels are compiled or loaded (:mod:`allocbench.solvers.warmup`),
        so a cold cache never shortens a run; ``wall_time_s`` excludes that preparation too.
    params : dict, optional
        The solver's parameters (``allocbench solvers`` lists them), also writable in the label as
        ``"paper-de[tie_break=random]"``; an unknown name or a bad value raises ValueError naming
        it. ``budget`` overrides ``budget`` for this solver.
    problem : str, optional
        A registered family (default lap; built in: lap, gap, bottleneck, see
        :func:`allocbench.register_family`); ``gap`` needs ``weights`` (n_uavs x n_tasks) and
        ``capacities``.

    Returns
    -------
    SolveResult
        ``cost`` is recomputed from the data (the longest flight for bottleneck, with ``total``
        beside it); ``assignment[i]`` is the task of UAV i, for gap ``assignment[j]`` the UAV of
        task j. ``proven`` is True only when independent evidence holds: the dual certificate
        (lap), the threshold certificate (bottleneck), or for gap an engine's zero-gap optimum
        that the independent check accepts, or a cost equal to the certified lower bound.

    Examples
    --------
    >>> import allocbench
    >>> sol = allocbench.solve([[4.0, 1.0], [2.0, 3.0]], solver="lsa")
    >>> sol.assignment, sol.cost, sol.proven
    ((1, 0), 3.0, True)
    """
    if int(budget) < 1:
        raise ValueError(f"budget must be at least 1 evaluation, got {budget}")
    data = as_data(costs, problem, weights, capacities)
    spec = resolve_solver(get_family(data.family).default_exact if solver is None else solver, params)
    if not spec.supports(data.family):
        raise ValueError(f"solver {spec.name} does not solve problem {data.family!r} (it solves: "
                         f"{', '.join(spec.families)})")
    if missing := spec.missing():
        from allocbench.solvers.libraries.common import LIBRARIES_EXTRA
        raise ValueError(f"solver {spec.name} needs {', '.join(missing)}, which is not installed ({LIBRARIES_EXTRA})")
    # compile (or load) the solver's kernels before the problem, and so its time limit, exists
    from allocbench.solvers.warmup import prepare
    prepare(spec, data.family, solve, data.n_tasks)
    counted = Problem.from_data(data, budget=int(spec.budget or budget), time_limit_s=time_limit_s,
                                params=spec.params)
    rng = np.random.default_rng(seed)
    seed_value = int(seed) if isinstance(seed, (int, np.integer)) else None
    start = time.perf_counter()
    stopped = ""
    value: Any = None
    with warnings_recorded() as caught:
        try:
            value = spec.function(counted, rng)
        except BudgetExhausted as exc:  # the problem stopped the solver: a clean end of the run
            stopped = str(exc)
            if isinstance(exc, TimeLimitReached):
                stopped = f"time_limit: {stopped}"
        elapsed = time.perf_counter() - start
        result = finish(data, spec, counted, value, elapsed, seed_value, stopped)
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
    log = problem.log
    return SolveResult(assignment=(None,) * problem.length, cost=math.inf, status=status, message=message,
                       nfe=log.nfe, wall_time_s=elapsed, solver=spec.name, seed=seed, read_costs=log.read_costs,
                       family=problem.family)


def finish(data: Any, spec: SolverSpec, problem: Problem, value: Any, elapsed: float,
           seed: int | None, stopped: str = "") -> SolveResult:
    """Turn what a solver returned into a checked result: re-scored, counted, certified."""
    if not isinstance(data, ProblemData):
        data = ProblemData(problem.family, np.asarray(data, dtype=float))
    family = get_family(data.family)
    log = problem.log
    try:
        if isinstance(value, SolveResult):
            returned, claimed_status, claimed_message = tuple(value.assignment), value.status, value.message
        elif value is None:
            returned, claimed_status, claimed_message = None, "", ""
        else:
            returned, claimed_status, claimed_message = as_assignment(problem.as_tasks(value)), "", ""
    except ValueError as exc:
        return _failed(spec, problem, "error", f"the solver returned a malformed assignment: {exc}", elapsed, seed)
    if returned is not None and (shape := check_solution(data, returned)).malformed:
        why = shape.why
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
            checked = check_solution(data, returned)
            # the counted problem minimises sense * cost (a maximised prize is evaluated negated)
            if checked.feasible and problem._better(family.sense * checked.cost, checked.total) \
                    or log.best_tasks is None:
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
        if family.maximise:  # recorded as the cost itself: the prize collected so far
            history = tuple((at, -value, *rest) for at, value, *rest in history)
    checked = check_solution(data, assignment)
    common = dict(assignment=assignment, nfe=nfe, nfe_to_best=nfe_to_best, wall_time_s=elapsed, history=history,
                  solver=spec.name, seed=seed, read_costs=log.read_costs, family=data.family)
    if not checked.feasible and spec.kind == "exact" and spec.builtin and claimed_status == "time_limit":
        # an engine's incumbent at its time limit that its own model accepted within tolerance but the
        # check refuses (HiGHS's MTZ incumbent missing a task): no feasible incumbent, not a broken run
        return _failed(spec, problem, "time_limit", "; ".join(
            messages + [f"no feasible incumbent within the limit (the engine's incumbent fails the check: "
                        f"{checked.why})"]), elapsed, seed)
    if not checked.feasible:
        # where a heuristic may never meet the constraints (gap's capacities) it has found nothing: an
        # outcome (unsuccessful, infinite gap), not a broken run; anywhere else an infeasible answer is a failure
        outcome = "no_feasible" if family.may_find_nothing and spec.kind == "heuristic" else "infeasible"
        return SolveResult(cost=math.inf, status=outcome, message="; ".join(messages + [checked.why]), **common)
    cost = checked.cost
    start = time.perf_counter()
    offered = value.multipliers if isinstance(value, SolveResult) else ()
    verdict = family.certify(data, assignment, cost, spec.kind, status, offered)
    proven, bound = verdict.proven, verdict.lower_bound
    if family.engine_bounds and math.isnan(bound) and isinstance(value, SolveResult) and spec.kind == "exact":
        bound = value.lower_bound  # the engine's claim, said as such in the report; nothing certifies it
    certificate_s = time.perf_counter() - start
    return SolveResult(cost=cost, status=status, proven=proven, message="; ".join(messages + [verdict.message]),
                       certificate_s=certificate_s, total=checked.total, lower_bound=bound, **common)
