"""The ``gap`` family (the generalized assignment problem): every task flown by exactly one UAV as a
round trip from its base; task j on UAV i costs ``c_ij`` and uses ``w_ij`` of UAV i's range ``B_i``;
minimise the total subject to every range. ``assignment[j]`` is the UAV of task j."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

import allocbench.families.gap_generate as gap_generate
import allocbench.families.gap_instance as gap_instance
from allocbench.certify.family_evidence import usable_pairs
from allocbench.core.cost_arrays import InfeasibleError, as_cost_array
from allocbench.core.family import CAPACITY_RTOL, Checked, Family, FieldGenerator, ProblemData, Verdict

__all__ = ["FAMILY", "usable_pairs"]


def from_arrays(costs: Any, weights: Any = None, capacities: Any = None) -> ProblemData:
    """gap data from a cost matrix, its weights and the capacities, validated."""
    matrix = as_cost_array(costs, "costs")
    if weights is None or capacities is None:
        raise ValueError("problem 'gap' needs weights (n_uavs x n_tasks) and capacities (one per UAV)")
    load = as_cost_array(weights, "weights")
    if load.shape != matrix.shape:
        raise ValueError(f"weights have shape {load.shape}, expected {matrix.shape} like the costs")
    if (load < 0).any():
        i, j = np.argwhere(load < 0)[0]
        raise ValueError(f"weights[{i}][{j}] = {load[i, j]:g} is negative")
    budget = np.asarray(capacities, dtype=float).ravel()
    if budget.shape != (matrix.shape[0],):
        raise ValueError(f"capacities need one entry per UAV ({matrix.shape[0]}), got {budget.size}")
    if not np.isfinite(budget).all() or (budget < 0).any():
        raise ValueError("capacities must be finite numbers >= 0")
    dead = np.flatnonzero(~usable_pairs(matrix, load, budget).any(axis=0))
    if len(dead):
        raise InfeasibleError(f"problem is infeasible: task {dead[0]} fits no UAV within its capacity")
    return ProblemData("gap", matrix, load, budget)


def from_instance(instance: Any, costs: NDArray[np.float64], model: str) -> ProblemData:
    """For a coordinate instance ``c_ij`` is the round trip under ``model``, ``w_ij = c_ij +
    services[j]`` and the capacities are the ``ranges``; a matrix-only one gives its weights and
    capacities. ValueError ``FILE: tasks[j]: ...`` when no UAV can fly a task within its range."""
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


def check(data: ProblemData, entries: Sequence[Any]) -> Checked:
    """Every task on one UAV through an allowed pair, every load within its capacity; the total
    recomputed from the data alone (no solver code)."""
    if len(entries) != data.n_tasks:
        return Checked(False, math.inf, math.inf, f"it has {len(entries)} entries, expected one per task "
                                                   f"({data.n_tasks})", malformed=True)
    costs, weights = data.costs, data.weights
    assert weights is not None and data.capacities is not None
    loads = [0.0] * data.n_uavs
    total = 0.0
    for j, i in enumerate(entries):
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)) or not 0 <= i < data.n_uavs:
            return Checked(False, math.inf, math.inf, f"task {j} has no UAV ({i!r})", malformed=True)
        c, w = float(costs[i, j]), float(weights[i, j])
        if not (math.isfinite(c) and math.isfinite(w)):
            return Checked(False, math.inf, math.inf, f"task {j} on UAV {i} is a forbidden pair")
        total += c
        loads[i] += w
    for i, (load, cap) in enumerate(zip(loads, data.capacities)):
        if load > cap + CAPACITY_RTOL * max(1.0, float(cap)):
            return Checked(False, math.inf, math.inf, f"UAV {i} carries {load:.10g}, over its capacity "
                                                       f"{float(cap):.10g}")
    return Checked(True, total, total)


class CapacityEvaluator:
    """The counted evaluation of gap assignments (rows holding the UAV of each task): the total,
    and for an overloaded UAV ``penalty * (1 + overload / sum(capacities))`` on top, so every
    infeasible assignment is worse than every feasible one, and less overload is better."""

    kernel_tables: tuple[NDArray[np.float64], bool] | None = None  # no compiled counter

    def __init__(self, data: ProblemData, costs: NDArray[np.float64]) -> None:
        assert data.weights is not None and data.capacities is not None
        n_uavs, n_tasks = costs.shape
        finite = np.isfinite(costs)
        largest = float(np.abs(costs[finite]).max()) if finite.any() else 1.0
        self.penalty = 1.0 + 2.0 * n_tasks * max(largest, 1.0)
        usable = finite & np.isfinite(data.weights)
        self.lookup = np.where(usable, costs, self.penalty)
        self.load_table = np.where(usable, data.weights, 0.0)
        self.capacities = data.capacities
        self._columns = np.arange(n_tasks)
        self._n_uavs = n_uavs

    def validate(self, tasks: NDArray[np.int64]) -> None:
        """A UAV in range for every task of every row."""
        low, high = int(tasks.min()), int(tasks.max())
        if low < 0 or high >= self._n_uavs:
            bad = low if low < 0 else high
            raise ValueError(f"a gap assignment holds UAV {bad}, outside 0..{self._n_uavs - 1} (every task "
                             "is flown by one UAV)")

    def score(self, batch: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(value, value) of each row of a validated batch: the total, penalised by overload."""
        columns = self._columns
        values = self.lookup[batch, columns].sum(axis=1)
        k, m = len(batch), self._n_uavs
        flat = (batch + np.arange(k)[:, None] * m).ravel()
        loads = np.bincount(flat, weights=self.load_table[batch, columns].ravel(), minlength=k * m).reshape(k, m)
        capacities = self.capacities
        overload = np.maximum(loads - capacities - CAPACITY_RTOL * np.maximum(1.0, capacities), 0.0).sum(axis=1)
        over = overload > 0
        if over.any():
            scale = max(1.0, float(capacities.sum()))
            values = values + np.where(over, self.penalty * (1.0 + overload / scale), 0.0)
        return values, values


def certify(data: ProblemData, assignment: tuple[int | None, ...], cost: float, kind: str, status: str,
            multipliers: Sequence[float] = ()) -> Verdict:
    """Proven when an exact engine reports optimality at zero gap (held to agreement between the
    engines by the analysis), or when the cost meets the certified lower bound: the LP bound, or the
    Lagrangian bound of the multipliers a solver offers, recomputed here (rounded up for integral
    costs)."""
    from allocbench.certify.family_evidence import gap_lower_bound, knapsack_lagrangian_bound, proven_at_most
    assert data.weights is not None and data.capacities is not None
    bound, which = gap_lower_bound(data.costs, data.weights, data.capacities).value, "LP"
    if len(multipliers) == data.n_tasks:
        lagrangian = knapsack_lagrangian_bound(data.costs, data.weights, data.capacities,
                                               np.asarray(multipliers, dtype=float))
        if lagrangian > bound:
            bound, which = lagrangian, "Lagrangian (knapsack, recomputed from the solver's multipliers)"
    limit = proven_at_most(data.costs, data.weights, data.capacities, bound)
    at_bound = cost <= limit
    claimed = kind == "exact" and status == "optimal"
    message = (f"feasible (checked independently); {'meets' if at_bound else 'above'} the certified {which} "
               f"bound {bound:.10g}" + (f" (integral costs: an optimum is at least {math.floor(limit):g})"
                                     if math.isfinite(limit) and limit - bound > 1e-6 else "")
               + ("; the engine reports optimality at zero gap" if claimed else ""))
    return Verdict(bool(claimed or at_bound), message, bound)


def proof_holds(data: ProblemData, assignment: tuple[int | None, ...], cost: float, kind: str,
                status: str) -> bool:
    """An engine's zero-gap claim (held to agreement between engines by the analysis), or the cost
    at the certified LP bound, rounded up for integral costs, recomputed on the harness's own data."""
    if kind == "exact" and status == "optimal":
        return True
    from allocbench.certify.family_evidence import gap_lower_bound, proven_at_most
    assert data.weights is not None and data.capacities is not None
    bound = gap_lower_bound(data.costs, data.weights, data.capacities).value
    return bool(cost <= proven_at_most(data.costs, data.weights, data.capacities, bound))


def sample(rng: np.random.Generator) -> dict[str, Any]:
    """A small feasible gap problem on which gap solvers compile their kernels."""
    costs = rng.uniform(1.0, 10.0, (3, 8))
    # integral weights and capacities: the exact knapsacks of gap-lagrange's relaxation run too
    return dict(costs=costs, problem="gap", weights=rng.integers(1, 4, (3, 8)).astype(float),
                capacities=np.full(3, 12.0))


FAMILY = Family(
    name="gap", per_task=True, default_exact="milp-cvxpy", cost_words="total cost", may_find_nothing=True,
    round_trip=True, polynomial=False, bounded=True, proof_by_agreement=True,
    shown=(("lower_bound", "certified lower bound"),), arrays=("weights", "capacities"),
    instance_keys=gap_instance.KEYS,
    parse_instance=gap_instance.parse_instance,
    generate=FieldGenerator(gap_generate.check, gap_generate.fields), sample=sample,
    evidence="agreeing zero-gap engines checked independently, or the certified bound (gap)",
    summary=("Each task is flown by one UAV as a round trip from its base; a UAV may fly several within its "
             "range. An optimum is **proven** when an engine (HiGHS through cvxpy, SCIP through OR-Tools, CP-SAT on "
             "integral data, gap-lagrange's reduced MILP) reports optimality at a zero gap, the independent check "
             "(feasibility and cost recomputed by code that shares nothing with the solvers) accepts it, and every "
             "engine that claims an optimum there agrees; or when a solution's cost equals the certified lower "
             "bound. The lower bound is the LP relaxation (scipy's linprog) evaluated as a Lagrangian bound L(u) "
             "with the LP's capacity duals, so it holds even if the LP solve were inaccurate; where a solver "
             "(gap-lagrange) offers multipliers of the assignment rows, their Lagrangian bound (one exact 0-1 "
             "knapsack per UAV) is recomputed by code that shares nothing with it and replaces the LP bound when "
             "higher. With integral costs a solution at the bound rounded up is proven too. Where nothing is "
             "proven the instance shows its best known cost and the bound, and heuristic gaps are *at most* "
             "figures: relative to the bound."),
    from_arrays=from_arrays, from_instance=from_instance, check=check,
    evaluator=lambda data, costs: CapacityEvaluator(data, costs), certify=certify, proof_holds=proof_holds)
