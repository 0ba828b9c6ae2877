"""Baselines at the same budget: the best of random permutations, and the greedy cheapest-pair rule."""

from __future__ import annotations

import numpy as np

from .base import DEFAULT_BUDGET, AssignmentProblem, SolveResult, register
from .encoding import heuristic_result, square

_CHUNK = 2048


@register("random-search", "heuristic", "the best of `budget` uniformly random permutations",
          params={"budget": DEFAULT_BUDGET})
def random_search(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """Evaluate ``budget`` uniform random permutations and keep the best."""
    sq = square(problem)
    best_cost, best_perm, nfe_to_best, nfe = np.inf, np.arange(sq.size), 0, 0
    history: list[tuple[int, float]] = []
    while nfe < problem.budget:
        count = min(_CHUNK, problem.budget - nfe)
        perms = np.argsort(rng.random((count, sq.size)), axis=1)
        fitness = sq.fitness(perms)
        leader = int(np.argmin(fitness))
        if fitness[leader] < best_cost:
            best_cost, best_perm, nfe_to_best = float(fitness[leader]), perms[leader], nfe + leader + 1
        nfe += count
        history.append((nfe, best_cost))
    return heuristic_result(problem, sq, best_perm, nfe, nfe_to_best, history)


@register("greedy", "heuristic", "cheapest remaining UAV-task pair first; deterministic, one evaluation",
          deterministic=True)
def greedy(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """Repeatedly take the cheapest pair whose UAV and task are both still free."""
    sq = square(problem)
    costs = problem.costs
    order = np.argsort(costs, axis=None, kind="stable")
    rows, cols = np.unravel_index(order, costs.shape)
    used_row = np.zeros(problem.n_uavs, dtype=bool)
    used_col = np.zeros(problem.n_tasks, dtype=bool)
    perm = np.full(sq.size, -1, dtype=np.int64)
    for i, j in zip(rows, cols):
        if not (used_row[i] or used_col[j] or np.isinf(costs[i, j])):
            perm[i], used_row[i], used_col[j] = j, True, True
    # fill the padding (and any pair greedy could not serve) with the leftover columns
    perm[perm < 0] = np.setdiff1d(np.arange(sq.size), perm[perm >= 0])
    cost = float(sq.fitness(perm[None])[0])
    return heuristic_result(problem, sq, perm, 1, 1, [(1, cost)])
