"""The Lagrangian relaxation's 0-1 knapsacks (one per UAV) by dynamic programming, compiled (numba).

The same recursion as the numpy path of :mod:`allocbench.solvers.exact.gap_lagrangian` (items in task
order, a strictly greater value replaces, ties keep the earlier), so both return the same values,
choices and tables bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def knapsacks(profit, weights, capacities):  # pragma: no cover - compiled
    """For each row i: the best value of the items with profit > 0 within capacity, the items
    taken, and the best value at every capacity 0..capacities[i] (padded with the last)."""
    n_rows, n_cols = profit.shape
    top = 0
    for i in range(n_rows):
        top = max(top, capacities[i])
    values = np.zeros(n_rows)
    chosen = np.zeros((n_rows, n_cols), np.bool_)
    tables = np.zeros((n_rows, top + 1))
    for i in range(n_rows):
        cap = capacities[i]
        best = np.zeros(cap + 1)
        taken = np.zeros((n_cols, cap + 1), np.bool_)
        for j in range(n_cols):
            p, w = profit[i, j], weights[i, j]
            if not p > 0 or w > cap:
                continue
            for c in range(cap, w - 1, -1):
                candidate = best[c - w] + p
                if candidate > best[c]:
                    best[c] = candidate
                    taken[j, c] = True
        room = cap
        for j in range(n_cols - 1, -1, -1):
            if taken[j, room]:
                chosen[i, j] = True
                room -= weights[i, j]
        values[i] = best[cap]
        for c in range(top + 1):
            tables[i, c] = best[min(c, cap)]
    return values, chosen, tables
