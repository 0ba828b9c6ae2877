"""A compiled (numba) search for the certificate's shortest-path potentials: Bellman-Ford with a
FIFO queue of tasks whose potential fell (SPFA), one row of the cost matrix per scan.

Only the potentials come from here; :func:`allocbench.certificate.verify` checks them against the
costs, so a wrong potential can make the proof fail but never make it pass. The improvement test is
the numpy Bellman-Ford's (the rounding bound of the very candidate), and a task scanned more than
``n_tasks + 1`` times means a negative cycle, as Bellman-Ford's round limit does.
"""

from __future__ import annotations

import numpy as np
from numba import njit

WARM_WIDTH = 128  # columns per row in the warm-start graph


@njit(cache=True, nogil=True)
def _spfa(costs, sigma, own, rounding, v, near):  # pragma: no cover - compiled
    """Label-correcting from the labels in ``v`` (any labels <= 0 converge to a feasible v), over
    the columns ``near[i]`` of each row when ``near`` has columns, else over every column."""
    n_uavs, n_tasks = costs.shape
    sparse = near.shape[1] > 0
    width = near.shape[1] if sparse else n_tasks
    task_row = np.full(n_tasks, -1, dtype=np.int64)
    for i in range(n_uavs):
        task_row[sigma[i]] = i
    queue = np.empty(n_tasks, dtype=np.int64)   # a ring: each task is in it at most once
    queued = np.zeros(n_tasks, dtype=np.bool_)
    scans = np.zeros(n_tasks, dtype=np.int64)
    head = 0
    size = 0
    for j in range(n_tasks):
        if task_row[j] >= 0:
            queue[size] = j
            queued[j] = True
            size += 1
    while size > 0:
        j = queue[head]
        head = (head + 1) % n_tasks
        size -= 1
        queued[j] = False
        scans[j] += 1
        if scans[j] > n_tasks + 1:
            return 1                              # still relaxing: a negative cycle
        i = task_row[j]
        base = v[j] - own[i]
        for q in range(width):
            k = near[i, q] if sparse else q
            c = costs[i, k]
            if c == np.inf:
                continue
            candidate = base + c
            if candidate < v[k]:
                tol = rounding * (abs(v[j]) + abs(c) + abs(own[i]) + abs(v[k]))
                if candidate < v[k] - tol:
                    if task_row[k] < 0:
                        return 2                  # an unserved task lowered: not optimal
                    v[k] = candidate
                    if not queued[k]:
                        queue[(head + size) % n_tasks] = k
                        queued[k] = True
                        size += 1
    return 0


def spfa_potentials(costs: np.ndarray, sigma: np.ndarray, own: np.ndarray, rounding: float) -> np.ndarray | None:
    """Task potentials v for an assignment given as ``sigma`` (task of each UAV, n_uavs <= n_tasks,
    every UAV assigned); None when a negative cycle or a lowered unserved task shows it not optimal."""
    costs = np.ascontiguousarray(costs, dtype=np.float64)
    sigma = np.ascontiguousarray(sigma, dtype=np.int64)
    own = np.ascontiguousarray(own, dtype=np.float64)
    v = np.zeros(costs.shape[1])
    width = min(WARM_WIDTH, costs.shape[1] - 1)
    if width >= 1 and costs.shape[1] > 4 * WARM_WIDTH:
        # warm start: the potentials over each row's cheapest columns (a sparse graph, cheap to
        # relax); the dense pass then only repairs the constraints the sparse graph left out
        near = np.ascontiguousarray(np.argpartition(costs, width, axis=1)[:, :width + 1], dtype=np.int64)
        if _spfa(costs, sigma, own, float(rounding), v, near) == 2:
            return None
    status = _spfa(costs, sigma, own, float(rounding), v, np.zeros((0, 0), dtype=np.int64))
    return v if status == 0 else None
