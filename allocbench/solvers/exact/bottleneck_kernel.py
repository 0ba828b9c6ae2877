"""The bottleneck value by successive minimax augmenting paths, compiled (numba).

Derigs and Zimmermann's augmenting-path method for the linear bottleneck assignment problem
(Burkard, Dell'Amico and Martello, *Assignment Problems*, SIAM 2012, Section 6.2.2): keep one
matching whose pairs are all no longer than the current threshold t; for each row still free, find
by a Dijkstra-like search the augmenting path whose longest unmatched pair is least (keys
max(t, longest pair so far)); augment along it and raise t to that key. No probe is repeated and
the matching is never rebuilt, so the cost is a few dense row scans per free row.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def minimax_threshold(costs):  # pragma: no cover - compiled
    """Least t such that the pairs with cost <= t match every row (rows <= columns); returns
    (t, column of each row) or (inf, partial matching) when no complete matching exists."""
    n_rows, n_cols = costs.shape
    row_match = np.full(n_rows, -1, np.int64)
    col_match = np.full(n_cols, -1, np.int64)
    threshold = -np.inf
    # every row needs one pair: t is at least the largest row minimum; greedy start at row minima
    for i in range(n_rows):
        best, best_j = np.inf, -1
        for j in range(n_cols):
            if costs[i, j] < best:
                best, best_j = costs[i, j], j
        if best_j < 0:
            return np.inf, row_match
        if best > threshold:
            threshold = best
        if col_match[best_j] < 0:
            row_match[i], col_match[best_j] = best_j, i
    # a second greedy pass: a free row takes the cheapest free column no longer than t
    for i in range(n_rows):
        if row_match[i] < 0:
            best, best_j = np.inf, -1
            for j in range(n_cols):
                if col_match[j] < 0 and costs[i, j] <= threshold and costs[i, j] < best:
                    best, best_j = costs[i, j], j
            if best_j >= 0:
                row_match[i], col_match[best_j] = best_j, i
    label = np.empty(n_cols)
    parent = np.empty(n_cols, np.int64)
    done = np.empty(n_cols, np.bool_)
    ready = np.empty(n_cols, np.int64)  # columns at key t, the least key there is: taken without a scan
    for free_row in range(n_rows):
        if row_match[free_row] >= 0:
            continue
        label[:] = np.inf
        done[:] = False
        row, reached, n_ready, found = free_row, -np.inf, 0, -1
        while True:
            for j in range(n_cols):
                if not done[j]:
                    key = costs[row, j]
                    if key < reached:
                        key = reached
                    if key < threshold:
                        key = threshold
                    if key < label[j]:
                        label[j], parent[j] = key, row
                        if key <= threshold:
                            if col_match[j] < 0:
                                found = j
                                break
                            ready[n_ready] = j
                            n_ready += 1
            if found >= 0:
                break
            if n_ready > 0:
                n_ready -= 1
                best_j = ready[n_ready]
            else:
                best, best_j = np.inf, -1
                for j in range(n_cols):
                    if not done[j] and label[j] < best:
                        best, best_j = label[j], j
                if best_j < 0:
                    return np.inf, row_match
            done[best_j] = True
            if col_match[best_j] < 0:
                found = best_j
                break
            row, reached = col_match[best_j], label[best_j]
        if label[found] > threshold:
            threshold = label[found]
        j = found
        while True:
            i = parent[j]
            previous = row_match[i]
            row_match[i], col_match[j] = j, i
            if i == free_row:
                break
            j = previous
    return threshold, row_match
