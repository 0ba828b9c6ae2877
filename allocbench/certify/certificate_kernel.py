"""A compiled (numba) search for the certificate's shortest-path potentials: Bellman-Ford with a
FIFO queue of tasks whose potential fell (SPFA), over the pairs found violated by dense passes
(constraint generation), with the dense search (one row of the cost matrix per scan) to finish.

Only the potentials come from here; :func:`allocbench.certify.certificate.verify` checks them against the
costs, so a wrong potential can make the proof fail but never make it pass. The improvement test is
the numpy Bellman-Ford's (the rounding bound of the very candidate). A cycle in the parent
pointers, or a task scanned more than ``n_tasks + 1`` times (Bellman-Ford's round limit), means a
negative cycle: the assignment is not optimal.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_PASSES = 64   # dense passes of constraint generation before the dense search finishes
EDGE_BUFFER = 64  # violated pairs kept per row and pass (any subset of them is progress)


@njit(cache=True, nogil=True)
def _parent_cycle(parent):  # pragma: no cover - compiled
    """True when the parent pointers (the task whose row last lowered each label) hold a cycle. In
    a label-correcting search every such cycle has negative length (Cherkassky and Goldberg 1999),
    so the assignment is not optimal."""
    n = parent.shape[0]
    state = np.zeros(n, dtype=np.int8)  # 0 unseen, 1 on the current walk, 2 done
    for first in range(n):
        if state[first] != 0:
            continue
        k = first
        while k >= 0 and state[k] == 0:
            state[k] = 1
            k = parent[k]
        cycle = k >= 0 and state[k] == 1
        k = first
        while k >= 0 and state[k] == 1:
            state[k] = 2
            k = parent[k]
        if cycle:
            return True
    return False


@njit(cache=True, nogil=True)
def _sweep(costs, sigma, own, rounding, v, scan, scanned, task_row, rows_out, cols_out,
           parent):  # pragma: no cover - compiled
    """One Bellman-Ford round over the rows in ``scan``, labels lowered in place (Gauss-Seidel);
    each pair that lowered a label is written into rows_out/cols_out up to their length, and
    ``scanned[i]`` keeps the label of row i's task when it was read. Returns how many pairs lowered
    a label, or -1 when an unserved task's label would fall (the assignment is not optimal)."""
    n_tasks = costs.shape[1]
    found = 0
    for s in range(scan.shape[0]):
        i = scan[s]
        j = sigma[i]
        scanned[i] = v[j]
        base = v[j] - own[i]
        for k in range(n_tasks):
            c = costs[i, k]
            candidate = base + c
            if candidate < v[k] and c != np.inf:
                tol = rounding * (abs(v[j]) + abs(c) + abs(own[i]) + abs(v[k]))
                if candidate < v[k] - tol:
                    if task_row[k] < 0:
                        return -1
                    v[k] = candidate
                    parent[k] = j
                    if found < rows_out.shape[0]:
                        rows_out[found] = i
                        cols_out[found] = k
                    found += 1
    return found


@njit(cache=True, nogil=True)
def _spfa(costs, sigma, own, rounding, v, start, cols, seeds, parent, dense):  # pragma: no cover
    """Label-correcting from ``v`` (any labels <= 0 that are lengths of paths converge to the
    shortest), beginning with the tasks of the rows in ``seeds``: over the edges of a CSR graph
    (row i's columns are cols[start[i]:start[i + 1]]), or with ``dense`` over every column."""
    n_uavs, n_tasks = costs.shape
    task_row = np.full(n_tasks, -1, dtype=np.int64)
    for i in range(n_uavs):
        task_row[sigma[i]] = i
    queue = np.empty(n_tasks, dtype=np.int64)
    queued = np.zeros(n_tasks, dtype=np.bool_)
    scans = np.zeros(n_tasks, dtype=np.int64)
    head = 0
    size = 0
    lowered = 0
    for s in range(seeds.shape[0]):
        j = sigma[seeds[s]]
        if not queued[j]:
            queue[(head + size) % n_tasks] = j
            queued[j] = True
            size += 1
    while size > 0:
        j = queue[head]
        head = (head + 1) % n_tasks
        size -= 1
        queued[j] = False
        scans[j] += 1
        if scans[j] > n_tasks + 1:
            return 1
        i = task_row[j]
        base = v[j] - own[i]
        first, last = (0, n_tasks) if dense else (start[i], start[i + 1])
        for q in range(first, last):
            k = q if dense else cols[q]
            c = costs[i, k]
            candidate = base + c
            if candidate < v[k]:
                tol = rounding * (abs(v[j]) + abs(c) + abs(own[i]) + abs(v[k]))
                if candidate < v[k] - tol:
                    if task_row[k] < 0:
                        return 2
                    v[k] = candidate
                    parent[k] = j
                    lowered += 1
                    if lowered % n_tasks == 0 and _parent_cycle(parent):
                        return 1
                    if not queued[k]:
                        queue[(head + size) % n_tasks] = k
                        queued[k] = True
                        size += 1
    return 0


def spfa_potentials(costs: np.ndarray, sigma: np.ndarray, own: np.ndarray, rounding: float) -> np.ndarray | None:
    """Task potentials v for an assignment given as ``sigma`` (task of each UAV, n_uavs <= n_tasks,
    every UAV assigned); None when a negative cycle or a lowered unserved task shows it not optimal.

    Constraint generation: a compiled Bellman-Ford round over the rows whose task's label fell since
    they were last read (all rows at first) lowers labels in place and lists the pairs that did; the
    label-correcting search then runs on the pairs listed so far (a sparse graph), and the two
    alternate until a round lowers nothing. A round reads each of its rows once, so the search never
    rescans a whole row; after ``MAX_PASSES`` rounds the dense search finishes from the labels reached.
    """
    costs = np.ascontiguousarray(costs, dtype=np.float64)
    sigma = np.ascontiguousarray(sigma, dtype=np.int64)
    own = np.ascontiguousarray(own, dtype=np.float64)
    n_uavs = costs.shape[0]
    n_tasks = costs.shape[1]
    v = np.zeros(n_tasks)
    task_row = np.full(n_tasks, -1, dtype=np.int64)
    task_row[sigma] = np.arange(n_uavs)
    scanned = np.zeros(n_uavs)
    parent = np.full(n_tasks, -1, dtype=np.int64)
    buffer_rows = np.empty(EDGE_BUFFER * n_uavs + 1024, dtype=np.int64)
    buffer_cols = np.empty_like(buffer_rows)
    edge_rows = np.empty(0, dtype=np.int64)
    edge_cols = np.empty(0, dtype=np.int64)
    scan = np.arange(n_uavs, dtype=np.int64)
    for _ in range(MAX_PASSES):
        found = _sweep(costs, sigma, own, float(rounding), v, scan, scanned, task_row, buffer_rows, buffer_cols,
                       parent)
        if found < 0 or _parent_cycle(parent):
            return None
        if found == 0:
            # labels only fall, and a row's constraints can only become violated when its own
            # task's label falls: every row unread since its label last fell was read here
            return v
        kept = min(found, len(buffer_rows))
        edge_rows = np.concatenate([edge_rows, buffer_rows[:kept]])
        edge_cols = np.concatenate([edge_cols, buffer_cols[:kept]])
        order = np.argsort(edge_rows, kind="stable")
        edge_rows, edge_cols = edge_rows[order], edge_cols[order]
        start = np.searchsorted(edge_rows, np.arange(n_uavs + 1)).astype(np.int64)
        fell = np.flatnonzero(v[sigma] < scanned).astype(np.int64)
        if _spfa(costs, sigma, own, float(rounding), v, start, edge_cols, fell, parent, False) != 0:
            return None
        scan = np.flatnonzero(v[sigma] < scanned).astype(np.int64)
    status = _spfa(costs, sigma, own, float(rounding), v, np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64),
                   np.arange(n_uavs, dtype=np.int64), parent, True)
    return v if status == 0 else None
