"""The problem families (lap, gap, bottleneck): the data a solver needs, and an independent check of a solution.

* ``lap``: each UAV at most one task, each task at most one UAV, ``min(n_uavs, n_tasks)`` pairs;
  minimise the total flight length. ``assignment[i]`` is the task of UAV i (None: idle).
* ``bottleneck``: the same assignments; minimise the longest single flight, and among those the
  total, so the optimum is unique in value. ``cost`` is the longest flight, ``total`` the sum.
* ``gap`` (the generalized assignment problem): every task flown by exactly one UAV as a round
  trip from its base; task j on UAV i costs ``c_ij`` and uses ``w_ij`` of UAV i's range ``B_i``;
  minimise the total subject to every range. ``assignment[j]`` is the UAV of task j.

:func:`check_solution` recomputes feasibility and cost from the data alone; it shares no code
with any solver and is what every result is scored by.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .instance import PROBLEMS, Instance
from .problem import CAPACITY_RTOL

FAMILIES = PROBLEMS
DEFAULT_EXACT = {"lap": "lsa", "gap": "milp-cvxpy", "bottleneck": "bottleneck-threshold"}


def usable_pairs(costs: NDArray[np.float64], weights: NDArray[np.float64],
                 capacities: NDArray[np.float64]) -> NDArray[np.bool_]:
    """gap: the pairs any feasible solution may use (finite cost and weight, weight within the
    UAV's capacity); every engine, bound and heuristic restricts itself to these."""
    return np.isfinite(costs) & np.isfinite(weights) & (weights <= capacities[:, None])


@dataclass(frozen=True)
class ProblemData:
    """A family and its arrays: ``costs`` (n_uavs x n_tasks, inf = forbidden); for gap also
    ``weights`` (n_uavs x n_tasks) and ``capacities`` (n_uavs)."""

    family: str
    costs: NDArray[np.float64]
    weights: NDArray[np.float64] | None = None
    capacities: NDArray[np.float64] | None = None

    @property
    def n_uavs(self) -> int:
        return int(self.costs.shape[0])

    @property
    def n_tasks(self) -> int:
        return int(self.costs.shape[1])

    @property
    def length(self) -> int:
        """Entries of an assignment: one per task for gap, one per UAV otherwise."""
        return self.n_tasks if self.family == "gap" else self.n_uavs

    @property
    def shape(self) -> tuple[int, int]:
        return self.n_uavs, self.n_tasks


def as_data(data: Any, family: str | None = None, weights: ArrayLike | None = None,
            capacities: ArrayLike | None = None) -> ProblemData:
    """A ProblemData from one, or from a cost matrix plus the family's arrays (validated)."""
    from .solvers.base import as_cost_array, check_cost_matrix
    if isinstance(data, ProblemData):
        if family not in (None, data.family) or weights is not None or capacities is not None:
            raise ValueError("give either a ProblemData or costs with problem/weights/capacities, not both")
        family, weights, capacities, data = data.family, data.weights, data.capacities, data.costs
    family = family or "lap"
    if family not in FAMILIES:
        raise ValueError(f"unknown problem {family!r} (expected one of {', '.join(FAMILIES)})")
    if family != "gap":
        if weights is not None or capacities is not None:
            raise ValueError(f"weights and capacities belong to problem 'gap', not {family!r}")
        return ProblemData(family, check_cost_matrix(data))
    costs = as_cost_array(data, "costs")
    if weights is None or capacities is None:
        raise ValueError("problem 'gap' needs weights (n_uavs x n_tasks) and capacities (one per UAV)")
    load = as_cost_array(weights, "weights")
    if load.shape != costs.shape:
        raise ValueError(f"weights have shape {load.shape}, expected {costs.shape} like the costs")
    if (load < 0).any():
        i, j = np.argwhere(load < 0)[0]
        raise ValueError(f"weights[{i}][{j}] = {load[i, j]:g} is negative")
    budget = np.asarray(capacities, dtype=float).ravel()
    if budget.shape != (costs.shape[0],):
        raise ValueError(f"capacities need one entry per UAV ({costs.shape[0]}), got {budget.size}")
    if not np.isfinite(budget).all() or (budget < 0).any():
        raise ValueError("capacities must be finite numbers >= 0")
    dead = np.flatnonzero(~usable_pairs(costs, load, budget).any(axis=0))
    if len(dead):
        from .solvers.base import InfeasibleError
        raise InfeasibleError(f"problem is infeasible: task {dead[0]} fits no UAV within its capacity")
    return ProblemData("gap", costs, load, budget)


def problem_data(instance: Instance, model: str, clearance: float | None = None) -> ProblemData:
    """The family data of ``instance`` under a distance model.

    For a coordinate gap instance ``c_ij`` is the round trip under ``model`` (what
    :func:`allocbench.cost_matrix` returns), ``w_ij = c_ij + services[j]`` and the capacities are
    the ``ranges``. Raises ValueError ``FILE: tasks[j]: ...`` when no UAV can fly a task within its
    range under ``model``.
    """
    from .distance import cost_matrix
    costs = cost_matrix(instance, model, clearance=clearance)
    if instance.problem != "gap":
        return ProblemData(instance.problem, costs)
    if instance.is_matrix:
        return ProblemData("gap", costs, np.array(instance.weights, dtype=float),
                           np.array(instance.capacities, dtype=float))
    weights = costs + instance.services[None, :]
    ranges = np.array(instance.ranges, dtype=float)
    fits = np.isfinite(weights) & (weights <= ranges[:, None] * (1 + 1e-12))
    dead = np.flatnonzero(~fits.any(axis=0))
    if len(dead):
        j = int(dead[0])
        raise ValueError(f"{instance.path}: tasks[{j}]: no UAV can fly this task within its range under model "
                         f"{model!r} (shortest round trip plus service {np.min(weights[:, j]):.6g})")
    return ProblemData("gap", costs, weights, ranges)


@dataclass(frozen=True)
class Checked:
    """What :func:`check_solution` found: feasible or why not, the family's cost, and the total."""

    feasible: bool
    cost: float
    total: float
    why: str = ""


def check_solution(data: ProblemData, assignment: Any) -> Checked:
    """Recompute a solution's feasibility and cost from the data alone (no solver code).

    ``cost`` is the family's objective: the total (lap, gap) or the longest flight (bottleneck).
    An infeasible solution has ``cost = inf`` and ``why`` says what is wrong.
    """
    try:
        entries = list(assignment)
    except TypeError:
        return Checked(False, math.inf, math.inf, "the assignment is not a sequence")
    if len(entries) != data.length:
        what = "task" if data.family == "gap" else "UAV"
        return Checked(False, math.inf, math.inf, f"it has {len(entries)} entries, expected one per {what} "
                                                   f"({data.length})")
    costs = data.costs
    if data.family == "gap":
        loads = [0.0] * data.n_uavs
        total = 0.0
        for j, i in enumerate(entries):
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < data.n_uavs:
                return Checked(False, math.inf, math.inf, f"task {j} has no valid UAV ({i!r})")
            c, w = float(costs[i, j]), float(data.weights[i, j])
            if not (math.isfinite(c) and math.isfinite(w)):
                return Checked(False, math.inf, math.inf, f"task {j} on UAV {i} is a forbidden pair")
            total += c
            loads[i] += w
        for i, (load, cap) in enumerate(zip(loads, data.capacities)):
            if load > cap + CAPACITY_RTOL * max(1.0, float(cap)):
                return Checked(False, math.inf, math.inf, f"UAV {i} carries {load:.10g}, over its capacity "
                                                           f"{float(cap):.10g}")
        return Checked(True, total, total)
    served = [(i, j) for i, j in enumerate(entries) if j is not None]
    tasks = [j for _, j in served]
    if any(isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < data.n_tasks for j in tasks):
        return Checked(False, math.inf, math.inf, "an entry is not a task index")
    if len(set(tasks)) != len(tasks):
        return Checked(False, math.inf, math.inf, "a task is given to two UAVs")
    if len(tasks) != min(data.shape):
        return Checked(False, math.inf, math.inf, f"it serves {len(tasks)} pairs, expected {min(data.shape)}")
    flights = [float(costs[i, j]) for i, j in served]
    if not all(math.isfinite(f) for f in flights):
        return Checked(False, math.inf, math.inf, "the assignment uses a forbidden pair")
    total = float(np.sum(flights))  # numpy's pairwise sum, as the harness's assignment_cost
    cost = max(flights) if data.family == "bottleneck" and flights else total
    return Checked(True, cost, total)
