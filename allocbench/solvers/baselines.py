"""Baselines at the same budget: the best of random permutations, and the greedy cheapest-pair rule."""

from __future__ import annotations

import numpy as np

from ..problem import Problem
from .base import register
from .encoding import permutations

_CHUNK = 2048


@register("random-search", "heuristic", "the best of `budget` uniformly random permutations")
def random_search(problem: Problem, rng: np.random.Generator) -> tuple[int | None, ...]:
    """Evaluate ``budget`` uniform random permutations (counted by the harness) and keep the best."""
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


@register("greedy", "heuristic", "cheapest remaining UAV-task pair first; deterministic, one evaluation",
          deterministic=True, reads_costs=True,
          accounting="reads the matrix directly to rank pairs (not counted); its result costs 1 evaluation")
def greedy(problem: Problem, rng: np.random.Generator) -> tuple[int | None, ...]:
    """Repeatedly take the cheapest pair whose UAV and task are both still free."""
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
        chunk_rows, chunk_cols = rows[start:min(finite, start + _CHUNK * 4)], cols[start:min(finite, start + _CHUNK * 4)]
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
