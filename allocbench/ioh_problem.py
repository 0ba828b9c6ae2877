"""An allocbench problem as an IOHexperimenter problem: IOH's loggers and optimizers on our counted problems.

:func:`ioh_problem` wraps one instance x model (its :class:`~allocbench.families.ProblemData`) with
``ioh.wrap_problem`` as an integer problem. Each IOH evaluation is one evaluation of allocbench's
counted :class:`~allocbench.core.problem.Problem`, so IOH's ``state.evaluations`` and the harness's
count agree; the proven optimum (the family's exact solver, accepted only when its independent
certificate holds) is the IOH problem's optimum, so IOHanalyzer's fixed-target views need no lookup.
Attach an IOH logger before the first evaluation: IOH logs a run from its start.

Search spaces:

* lap and bottleneck: ``x`` is a permutation of ``range(max(n_uavs, n_tasks))``, ``x[i]`` the task of
  UAV ``i`` (an index ``>= n_tasks`` leaves the UAV idle; rows ``>= n_uavs`` are dummy UAVs). An
  ``x`` that repeats a task is no assignment: it costs one counted evaluation and scores
  ``penalty * (1 + repeats)``, above every assignment, and the constraint ``each task once`` (IOH's
  ``HIDDEN`` enforcement: logged, not added again) measures the repeats;
* gap: ``x[j]`` is the UAV of task ``j``; the constraint ``ranges`` measures the total overload,
  which the objective already penalises (see :class:`~allocbench.core.problem.Problem`).

References
----------
J. de Nobel et al., "IOHexperimenter: Benchmarking Platform for Iterative Optimization Heuristics",
Evolutionary Computation (2024).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.family import get_family
from allocbench.core.problem import Problem

NO_BUDGET = 2**62  # IOH keeps its own budget; the counted problem never stops an IOH run on its own


@dataclass(frozen=True)
class WrappedProblem:
    """An IOH problem and the counted allocbench problem its evaluations go through."""

    ioh: Any
    counted: Problem
    optimum: float | None  # the proven optimum, or None where no proof was found
    optimum_note: str


def ioh_problem(costs: Any, problem: str | None = None, weights: Any = None, capacities: Any = None,
                name: str = "allocbench", instance: int = 1, budget: int = NO_BUDGET,
                optimum: bool = True) -> WrappedProblem:
    """A problem, given as :func:`allocbench.solve` takes it (a cost matrix with ``problem``,
    ``weights`` and ``capacities``, or a :class:`~allocbench.families.ProblemData`), as an IOH problem.

    ``optimum`` solves it with the family's exact solver first; the optimum is set only when that
    answer is proven (``optimum_note`` says why not otherwise). ``budget`` caps the counted problem
    (:class:`~allocbench.core.problem.BudgetExhausted` past it). ``name`` must be new to IOH in this
    process, or it replaces the problem registered under it.
    """
    import ioh

    from allocbench.api import solve
    from allocbench.families import as_data
    data = as_data(costs, problem, weights, capacities)
    counted = Problem.from_data(data, budget=int(budget))
    gap = get_family(data.family).per_task
    size = data.n_tasks if gap else max(data.n_uavs, data.n_tasks)
    best: tuple[list[int], float] | None = None
    note = "not computed (optimum=False)"
    if optimum:
        exact = solve(data)
        if exact.proven:
            x = list(exact.assignment) if gap else _permutation(exact.assignment, data.n_tasks, size)
            best, note = (x, float(exact.cost)), f"proven by {exact.solver}: {exact.message}"
        else:
            note = f"no proven optimum ({exact.solver}: {exact.status}; {exact.message})"

    def objective(x: NDArray[np.int32]) -> float:
        tasks = np.asarray(x, dtype=np.int64)
        if gap:
            return counted.evaluate(tasks)
        repeats = len(tasks) - len(np.unique(tasks))
        if repeats or tasks.min() < 0 or tasks.max() >= size:
            counted.charge(1)  # one evaluation, like any other; no assignment to record
            return counted.penalty * (1.0 + repeats)
        return counted.evaluate(np.where(tasks[: data.n_uavs] < data.n_tasks, tasks[: data.n_uavs], -1))

    if gap:
        weights, capacities = np.asarray(data.weights, dtype=float), np.asarray(data.capacities, dtype=float)
        usable = np.isfinite(weights)

        def violation(x: NDArray[np.int32]) -> float:
            tasks = np.asarray(x, dtype=np.int64)
            used = np.where(usable[tasks, np.arange(len(tasks))], weights[tasks, np.arange(len(tasks))], math.inf)
            loads = np.bincount(tasks, weights=used, minlength=len(capacities))
            return float(np.maximum(loads - capacities, 0.0).sum())
        constraint = ioh.IntegerConstraint(violation, enforced=ioh.ConstraintEnforcement.HIDDEN, name="ranges")
    else:
        constraint = ioh.IntegerConstraint(lambda x: float(len(x) - len(set(np.asarray(x).tolist()))),
                                           enforced=ioh.ConstraintEnforcement.HIDDEN, name="each task once")
    wrapped = ioh.wrap_problem(objective, name=name, problem_class=ioh.ProblemClass.INTEGER, dimension=size,
                               instance=int(instance), optimization_type=ioh.OptimizationType.MIN, lb=0,
                               ub=(data.n_uavs - 1) if gap else size - 1,
                               calculate_objective=(lambda iid, dim: best) if best is not None else None,
                               constraints=[constraint])
    return WrappedProblem(wrapped, counted, best[1] if best is not None else None, note)


def _permutation(assignment: tuple[int | None, ...], n_tasks: int, size: int) -> list[int]:
    """A lap/bottleneck assignment as the permutation that encodes it (idle UAVs take dummy tasks)."""
    perm = [-1] * size
    for i, j in enumerate(assignment):
        if j is not None:
            perm[i] = int(j)
    free = iter(sorted(set(range(size)) - {j for j in perm if j >= 0}))
    return [j if j >= 0 else next(free) for j in perm]
