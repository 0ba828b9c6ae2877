"""gap-anneal: simulated annealing for the GAP over shift and swap moves, with per-UAV overload penalties.

The search runs through infeasible assignments, valued at cost + sum_i p_i * overload_i, as the
strong GAP methods do (Osman, OR Spektrum 17, 1995, for annealing over shift and swap moves;
Yagiura, Ibaraki and Glover, INFORMS J. Computing 16(2), 2004, and Eur. J. Oper. Res. 169, 2006,
for penalty weights adapted per agent). Each move is priced from O(1) entries of the data and is
charged 1/n_tasks evaluation, as gap-tabu's moves are; the budget sets the cooling schedule (with
``schedule=clock`` and a time limit, whichever of the budget and the clock is further along, for
runs at equal wall time), and every new best
feasible assignment is handed to the harness, which scores it itself.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from allocbench.core.problem import Problem
from allocbench.families import usable_pairs
from allocbench.solvers.base import register
from allocbench.solvers.heuristics.gap_anneal_moves import anneal_moves
from allocbench.solvers.heuristics.gap_heuristics import _regret_pass

CHUNK = 100  # evaluations' worth of moves between two charges (and two chances to record a best)


def _compiled_moves() -> Any:
    from allocbench.core.compiled import kernel
    return kernel("allocbench.solvers.heuristics.gap_anneal_kernel", "anneal_moves")


def check_schedule(params: dict[str, Any]) -> None:
    """ValueError unless 0 < end_temperature <= start_temperature, 0 < penalty_low <= 1 <= penalty_high,
    and adapt and candidates are at least 1."""
    hot, cold = float(params.get("start_temperature", 0.5)), float(params.get("end_temperature", 0.005))
    if not 0 < cold <= hot < math.inf:
        raise ValueError(f"gap-anneal: need 0 < end_temperature <= start_temperature, got {cold} and {hot}")
    low, high = float(params.get("penalty_low", 0.1)), float(params.get("penalty_high", 10.0))
    if not 0 < low <= 1 <= high < math.inf:
        raise ValueError(f"gap-anneal: need 0 < penalty_low <= 1 <= penalty_high, got {low} and {high}")
    for key in ("adapt", "candidates"):
        if int(params.get(key, 1)) < 1:
            raise ValueError(f"gap-anneal: {key} must be at least 1, got {params[key]}")


@register("gap-anneal", "heuristic",
          "simulated annealing over shift and swap moves with per-UAV adaptive overload penalties (GAP)",
          params={"start_temperature": 0.5, "end_temperature": 0.005, "penalty_low": 0.1, "penalty_high": 10.0,
                  "adapt": 10, "candidates": 6, "schedule": "budget"},
          choices={"schedule": ("budget", "clock")}, reads_costs=True, families=("gap",),
          compiled=True, check=check_schedule,
          accounting="reads costs and weights to price moves; each move priced costs 1/n_tasks evaluation, "
                     "charged per chunk of moves; every new best is scored by the harness")
def gap_anneal(problem: Problem, rng: np.random.Generator, compiled: bool | None = None) -> Any:
    """Anneal from the regret greedy's assignment; temperatures are the parameters times the median
    spread (standard deviation) of a task's usable costs, cooled geometrically over the budget."""
    start = time.perf_counter()
    usable = usable_pairs(problem.costs, problem.weights, problem.capacities)
    costs = np.where(usable, problem.costs, 0.0)
    weights = np.where(usable, problem.weights, 0.0)
    capacities = np.asarray(problem.capacities, dtype=float)
    n_uavs, n_tasks = costs.shape
    # each task's shift targets: its `candidates` cheapest usable UAVs (reading every cost once: n_uavs evaluations)
    width = max(1, min(n_uavs, int(problem.params.get("candidates", 6))))
    ranked = np.argsort(np.where(usable, problem.costs, np.inf), axis=0, kind="stable")[:width].T
    candidates = np.where(np.take_along_axis(usable.T, ranked, axis=1), ranked, -1).astype(np.int64)
    problem.charge(float(n_uavs))
    greedy = _regret_pass(costs, weights, capacities, usable, np.where(usable, costs, np.inf), complete=True)
    owner = np.asarray(greedy, dtype=np.int64)
    problem.charge(1.0, owner)
    loads = np.bincount(owner, weights=weights[owner, np.arange(n_tasks)], minlength=n_uavs).astype(float)
    spread = np.array([np.std(costs[usable[:, j], j]) for j in range(n_tasks)])
    scale = float(np.median(spread)) if np.isfinite(spread).any() and np.median(spread) > 0 else 1.0
    typical_weight = float(np.median(weights[usable])) if usable.any() else 1.0
    base = scale / max(typical_weight, 1e-12)
    penalties = np.full(n_uavs, base)
    bounds = np.array([base * float(problem.params.get("penalty_low", 0.1)),
                       base * float(problem.params.get("penalty_high", 10.0))])
    hot = float(problem.params.get("start_temperature", 0.5)) * scale
    cold = float(problem.params.get("end_temperature", 0.005)) * scale
    feasible = bool((loads <= capacities).all())
    best_owner = owner.copy()
    best_cost = float(costs[owner, np.arange(n_tasks)].sum()) if feasible else math.inf
    moves = None if compiled is False else _compiled_moves()
    step = moves if moves is not None else anneal_moves
    budget, limit = float(problem.budget), problem.time_limit_s
    # by default the counted budget alone sets the cooling, so a run never depends on the clock;
    # schedule=clock cools by whichever of the budget and the time limit is further along
    by_clock = problem.params.get("schedule", "budget") == "clock"
    used = 1.0 + n_uavs
    while True:
        evaluations = min(CHUNK, math.floor(problem.remaining * n_tasks) / n_tasks)
        count = int(round(evaluations * n_tasks))
        if count < 1:
            break
        progress = used / budget
        if by_clock and limit is not None:
            progress = max(progress, (time.perf_counter() - start) / float(limit))
        ahead = progress + count / (n_tasks * budget)
        fractions = np.clip(np.linspace(progress, ahead, count, endpoint=False), 0.0, 1.0)
        temperatures = hot * (cold / hot) ** fractions if hot > 0 and cold > 0 else np.full(count, cold)
        draws = rng.random((count, 4))
        found = step(costs, weights, capacities, usable, candidates, owner, loads, penalties, draws, temperatures,
                     best_owner, best_cost, int(problem.params.get("adapt", 10)) * n_tasks, bounds)
        improved = found < best_cost
        best_cost = min(best_cost, found)
        used += count / n_tasks
        problem.charge(count / n_tasks, best_owner if improved else None)
    return best_owner if math.isfinite(best_cost) else owner
