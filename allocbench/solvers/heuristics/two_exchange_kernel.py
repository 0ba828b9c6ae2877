"""memetic-de's best-improvement 2-exchange, compiled (numba): the loop of
:func:`allocbench.solvers.heuristics.memetic_de.two_exchange_numpy` statement for statement, so the same
swaps in the same order with the same floating-point values (numba compiles without fast-math).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def two_exchange_steps(costs, perm, cost, scale, used, limit, step):  # pragma: no cover - compiled
    """Swap in place until no swap improves by more than ``scale`` or the entry budget
    (``used`` + ``step`` per swap <= ``limit``) runs out; returns (cost, local optimum, swaps)."""
    size = perm.shape[0]
    assigned = np.empty((size, size))
    for a in range(size):
        for b in range(size):
            assigned[a, b] = costs[a, perm[b]]
    own = np.empty(size)
    for a in range(size):
        own[a] = assigned[a, a]
    delta = np.empty((size, size))
    for a in range(size):
        for b in range(size):
            delta[a, b] = assigned[a, b] + assigned[b, a] - own[a] - own[b]
        delta[a, a] = np.inf
    swaps = 0
    while True:
        best, bi, bj = np.inf, 0, 0
        for a in range(size):
            for b in range(size):
                if delta[a, b] < best:
                    best, bi, bj = delta[a, b], a, b
        if best >= -scale:
            return cost, True, swaps
        if used + step > limit:
            return cost, False, swaps
        used += step
        swaps += 1
        cost += best
        perm[bi], perm[bj] = perm[bj], perm[bi]
        for a in range(size):
            assigned[a, bi] = costs[a, perm[bi]]
            assigned[a, bj] = costs[a, perm[bj]]
        own[bi], own[bj] = assigned[bi, bi], assigned[bj, bj]
        for k in (bi, bj):
            for b in range(size):
                value = assigned[k, b] + assigned[b, k] - own[k] - own[b]
                delta[k, b] = value
                delta[b, k] = value
        for a in range(size):
            delta[a, a] = np.inf


@njit(cache=True, nogil=True)
def two_exchange_batch(costs, perms, cost, tol, used, limit, first, step):  # pragma: no cover - compiled
    """:func:`two_exchange_steps` on each row of ``perms`` in turn (in place), charging ``first``
    entries for a row's first neighbourhood and ``step`` per swap against one running tally; a row
    whose first neighbourhood no longer fits keeps its start. Returns (costs, entries each row used)."""
    count = perms.shape[0]
    out = cost.copy()
    spent = np.zeros(count, dtype=np.int64)
    for t in range(count):
        if used + first > limit:
            continue
        used += first
        value, _, swaps = two_exchange_steps(costs, perms[t], out[t], tol * max(1.0, abs(out[t])), used, limit,
                                             step)
        used += swaps * step
        spent[t] = first + swaps * step
        out[t] = value
    return out, spent
