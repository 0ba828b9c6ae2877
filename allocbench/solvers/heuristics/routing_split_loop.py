"""The split of giant tours into UAV tours (Prins 2004), as plain loops that numba compiles
(:mod:`.routing_split_kernel`) and that run as they are where numba is missing: the same cuts either way.

A giant tour is an order of the tasks. UAV 0 flies its first segment, UAV 1 the next, and so on (a
segment may be empty). The split chooses the cuts by dynamic programming over (UAV, position): the least
total length (``makespan`` False), or the least longest tour time and, per state, the least total beside
it (``makespan`` True: exact in the makespan; the per-state tie-break is a heuristic's, the exact
Pareto split being :func:`allocbench.solvers.heuristics.routing_split.split`). Every segment keeps its
UAV's range and time limit (``inf`` where none). A giant tour no split can fly within the limits is
put whole on UAV 0, which the counted evaluation then penalises.

Prins, C. (2004). A simple and effective evolutionary algorithm for the vehicle routing problem.
Computers & Operations Research 31(12), 1985-2002.
"""

from __future__ import annotations

import numpy as np


def split_batch(legs, n_uavs, orders, open_tours, speeds, services, ranges, time_limits, makespan, out):
    """Write the encoded solution of each row of ``orders`` (k x m tasks) into ``out`` (k x (m + n))."""
    k, m = orders.shape
    n = n_uavs
    inf = np.inf
    peak = np.empty((n + 1, m + 1))
    total = np.empty((n + 1, m + 1))
    cut = np.empty((n + 1, m + 1), dtype=np.int64)
    for row in range(k):
        order = orders[row]
        for u in range(n + 1):
            for p in range(m + 1):
                peak[u, p] = inf
                total[u, p] = inf
                cut[u, p] = -1
        peak[0, 0] = 0.0
        total[0, 0] = 0.0
        for u in range(n):
            speed = speeds[u]
            for p in range(m + 1):
                if total[u, p] == inf:
                    continue
                flown = 0.0
                service = 0.0
                last = u
                for q in range(p, m + 1):
                    if q > p:
                        point = n + order[q - 1]
                        flown += legs[last, point]
                        service += services[order[q - 1]]
                        last = point
                        length = flown if open_tours else flown + legs[last, u]
                        time = length / speed + service
                        if not (length <= ranges[u] * (1 + 1e-9) and time <= time_limits[u] * (1 + 1e-9)):
                            break  # a longer segment only adds legs and services
                    else:
                        length = 0.0
                        time = 0.0
                    new_total = total[u, p] + length
                    if makespan:
                        new_peak = max(peak[u, p], time)
                        if new_peak < peak[u + 1, q] or (new_peak == peak[u + 1, q] and new_total < total[u + 1, q]):
                            peak[u + 1, q] = new_peak
                            total[u + 1, q] = new_total
                            cut[u + 1, q] = p
                    elif new_total < total[u + 1, q]:
                        peak[u + 1, q] = 0.0
                        total[u + 1, q] = new_total
                        cut[u + 1, q] = p
        ends = np.empty(n + 1, dtype=np.int64)
        if total[n, m] == inf:  # nothing fits: all on UAV 0, to be penalised
            ends[0] = 0
            for u in range(1, n + 1):
                ends[u] = m
        else:
            q = m
            for u in range(n, 0, -1):
                ends[u] = q
                q = cut[u, q]
            ends[0] = 0
        at = 0
        for u in range(n):
            for position in range(ends[u], ends[u + 1]):
                out[row, at] = order[position]
                at += 1
            out[row, at] = -1
            at += 1


def fits(legs, n_uavs, uav, last, flown, served, task, open_tours, speeds, services, ranges, time_limits):
    """Whether UAV ``uav``, at point ``last`` after ``flown`` length and ``served`` service, can fly
    to ``task`` and (unless open) home within its range and time limit: the new length, else -1."""
    point = n_uavs + task
    length = flown + legs[last, point]
    home = length if open_tours else length + legs[point, uav]
    if not np.isfinite(home) or home > ranges[uav]:
        return -1.0
    if home / speeds[uav] + served + services[task] > time_limits[uav]:
        return -1.0
    return length


def prize_split_batch(legs, n_uavs, orders, open_tours, speeds, services, ranges, time_limits, out, fits):
    """The prize decoder: each task in giant-tour order joins the current UAV's tour if it still fits
    there, else starts the next UAV's tour if it fits that, else is skipped (the prize objective lets
    a task go unvisited). Every solution it writes keeps every limit, so none is penalised. ``fits``
    is :func:`fits` (passed in, so that numba compiles it with the loop)."""
    k, m = orders.shape
    n = n_uavs
    owner = np.empty(m, dtype=np.int64)
    for row in range(k):
        order = orders[row]
        uav, last, flown, served = 0, 0, 0.0, 0.0
        for p in range(m):
            task = order[p]
            length = fits(legs, n, uav, last, flown, served, task, open_tours, speeds, services, ranges, time_limits)
            if length < 0 and uav + 1 < n:
                fresh = fits(legs, n, uav + 1, uav + 1, 0.0, 0.0, task, open_tours, speeds, services, ranges,
                              time_limits)
                if fresh >= 0:
                    uav, last, flown, served, length = uav + 1, uav + 1, 0.0, 0.0, fresh
            if length < 0:
                owner[p] = -1
                continue
            owner[p] = uav
            last, flown, served = n + task, length, served + services[task]
        at = 0
        for u in range(n):
            for p in range(m):
                if owner[p] == u:
                    out[row, at] = order[p]
                    at += 1
            out[row, at] = -1
            at += 1
        for p in range(m):
            if owner[p] == -1:
                out[row, at] = order[p]
                at += 1
