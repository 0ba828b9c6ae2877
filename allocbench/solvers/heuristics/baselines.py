"""Baselines at the same budget: the best of random permutations, and the greedy cheapest-pair rule."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem
from allocbench.solvers.base import register
from allocbench.solvers.heuristics.encoding import permutations

_CHUNK = 2048


@register("random-search", "heuristic", "the best of `budget` uniformly random permutations (gap: task -> UAV vectors; "
          "routing: giant tours, split)", families=("lap", "gap", "bottleneck", "routing", "routing-prize"))
def random_search(problem: Problem, rng: np.random.Generator) -> Any:
    """Evaluate ``budget`` uniform random permutations, or for gap uniform task -> UAV vectors, or
    for routing uniform giant tours split into the UAVs' tours (counted by the harness), and keep the best."""
    if problem.family in ("routing", "routing-prize"):
        from allocbench.solvers.heuristics.routing_heuristics import random_giant_tours
        return random_giant_tours(problem, rng)
    if problem.family == "gap":
        from allocbench.solvers.heuristics.gap_heuristics import random_vectors
        best_value, best_vector, nfe = np.inf, None, 0
        while nfe < problem.budget:
            vectors = random_vectors(rng, min(_CHUNK, problem.budget - nfe), problem)
            values = problem.evaluate_many(vectors)
            if values.min() < best_value:
                best_value, best_vector = float(values.min()), vectors[int(np.argmin(values))]
            nfe += len(vectors)
        return best_vector
    codec = permutations(problem)
    best_cost, best_perm, nfe = np.inf, np.arange(codec.size), 0
    while nfe < problem.budget:
        count = min(_CHUNK, problem.budget - nfe)
        perms = np.argsort(rng.random((count, codec.size)), axis=1)
        fitness = codec.evaluate(problem, perms)
        leader = int(np.argmin(fitness))
        if fitness[leader] < best_cost:
            best_cost, best_perm = float(fitness[leader]), perms[leader]
        nfe += count
    return codec.assignment(best_perm)


@register("greedy", "heuristic", "cheapest remaining UAV-task pair first (gap: that still fits; routing: the "
          "nearest-neighbour giant tour, split); deterministic",
          deterministic=True, reads_costs=True, families=("lap", "gap", "bottleneck", "routing", "routing-prize"),
          accounting="reads the matrix directly to rank pairs (not counted); its result costs 1 evaluation")
def greedy(problem: Problem, rng: np.random.Generator) -> Any:
    """Repeatedly take the cheapest pair whose UAV and task are both still free; for gap, the
    cheapest pair whose task is unplaced and whose UAV still has room for it; for routing, the
    giant tour that flies to the nearest task not yet flown, split into the UAVs' tours."""
    if problem.family in ("routing", "routing-prize"):
        from allocbench.solvers.heuristics.routing_heuristics import nearest_neighbour_order
        return nearest_neighbour_order(problem)
    if problem.family == "gap":
        return _greedy_gap(problem)
    codec = permutations(problem)
    costs = problem.costs
    order = np.argsort(costs, axis=None, kind="stable")
    rows, cols = np.unravel_index(order, costs.shape)
    used_row = np.zeros(problem.n_uavs, dtype=bool)
    used_col = np.zeros(problem.n_tasks, dtype=bool)
    perm = np.full(codec.size, -1, dtype=np.int64)
    left = problem.n_pairs
    finite = int(np.isfinite(costs).sum())  # sorted: the inf entries come last
    for start in range(0, finite, _CHUNK * 4):
        end = min(finite, start + _CHUNK * 4)
        chunk_rows, chunk_cols = rows[start:end], cols[start:end]
        open_pairs = ~used_row[chunk_rows] & ~used_col[chunk_cols]  # a pair already blocked stays blocked
        for i, j in zip(chunk_rows[open_pairs].tolist(), chunk_cols[open_pairs].tolist()):
            if not (used_row[i] or used_col[j]):
                perm[i], used_row[i], used_col[j] = j, True, True
                left -= 1
        if left == 0:
            break
    # fill the padding (and any pair greedy could not serve) with the leftover columns
    perm[perm < 0] = np.setdiff1d(np.arange(codec.size), perm[perm >= 0])
    codec.evaluate(problem, perm[None])
    return codec.assignment(perm)


def _greedy_gap(problem: Problem) -> NDArray[np.int64] | None:
    from allocbench.families import usable_pairs
    costs, weights, capacities = problem.costs, problem.weights, problem.capacities
    usable = usable_pairs(costs, weights, capacities)
    order = np.argsort(np.where(usable, costs, np.inf), axis=None, kind="stable")[: int(usable.sum())]
    owner = np.full(problem.n_tasks, -1)
    loads = np.zeros(problem.n_uavs)
    for i, j in zip(*np.unravel_index(order, costs.shape)):
        if owner[j] < 0 and loads[i] + weights[i, j] <= capacities[i]:
            owner[j], loads[i] = i, loads[i] + weights[i, j]
    if (owner < 0).any():  # no room left for some task: put it on its cheapest UAV (infeasible, penalised)
        left = owner < 0
        owner[left] = np.where(usable, costs, np.inf)[:, left].argmin(axis=0)
    problem.evaluate(owner)
    return owner
