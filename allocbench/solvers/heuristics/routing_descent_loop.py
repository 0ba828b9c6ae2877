"""A local search on routing tours (relocate, exchange, 2-opt within a tour) that counts its leg reads,
as plain loops that numba compiles (:mod:`.routing_descent_kernel`) and that run as they are where numba
is missing: the same moves either way.

The tours are rows of ``route``: ``route[u, 0]`` is UAV u's base, ``route[u, 1..size[u]]`` its tasks (as
points ``n + task``) and ``route[u, size[u] + 1]`` where it ends (its base, or for open tours the extra
point ``n + m``, whose legs in ``legs`` are 0). The search is granular (Toth and Vigo 2003): the moves
of a task t are tried only with the ``K`` points nearest to it (``near``): relocate t just after such a
point (a task, or a base: the front of that UAV's tour), exchange t with such a task, and within one
tour the two 2-opt moves (segment reversals) that make t and that point neighbours. First improvement,
task by task in the order ``order``, skipping the tasks not ``active`` (don't-look bits: a task whose
moves improved nothing is looked at again only when a move changes its neighbours), until no task is
active or ``max_entries`` leg reads are spent. A relocation's change reads 6 legs, an exchange's 8 (6
for neighbours), a reversal's 4 plus, where the legs are not symmetric, 2 per reversed leg; every read
is counted and the count returned.

A move is taken only if each tour it changes keeps its range and time limit and, for ``total``, the
summed length falls, or, for ``makespan``, the longer of the changed tours' times falls (or stays while
their summed length falls): the longest tour then never grows and the others are balanced below it, the
usual acceptance for the min-max multiple TSP (e.g. Wang et al. 2017).

Toth, P. and Vigo, D. (2003). The granular tabu search and its application to the vehicle-routing problem.
INFORMS Journal on Computing 15(4), 333-346.
Wang, Y., Chen, Y. and Lin, Y. (2017). Memetic algorithm based on sequential variable neighborhood descent
for the minmax multiple traveling salesman problem. Computers & Industrial Engineering 106, 105-122.
"""

from __future__ import annotations

import numpy as np


def descend(legs, n, route, size, near, order, active, speeds, services, ranges, limits, prizes, objective,
            symmetric, max_entries, accept):
    """Improve the tours in ``route``/``size`` in place; the number of leg reads spent. ``objective`` is
    0 (total), 1 (makespan) or 2 (prize: ``prizes`` per task; the tasks in no tour are skipped and may
    be inserted or swapped in). ``accept`` is :func:`accept` (passed in, so that numba compiles it with
    the loop)."""
    m = order.shape[0]
    k_near = near.shape[1]
    length = np.zeros(n)
    served = np.zeros(n)
    tour_of = np.full(m, -1, dtype=np.int64)
    pos_of = np.zeros(m, dtype=np.int64)
    for u in range(n):
        for p in range(size[u] + 1):
            length[u] += legs[route[u, p], route[u, p + 1]]
        for p in range(1, size[u] + 1):
            task = route[u, p] - n
            served[u] += services[task]
            tour_of[task], pos_of[task] = u, p
    entries = 0
    for u in range(n):  # a start that breaks a limit is left to the split's penalty
        if not (length[u] <= ranges[u] * (1 + 1e-9) and length[u] / speeds[u] + served[u] <= limits[u] * (1 + 1e-9)):
            return entries
    touched = np.empty(6, dtype=np.int64)
    improved = True
    while improved and entries < max_entries:
        improved = False
        for step in range(m):
            if entries >= max_entries:
                break
            t = order[step]
            if not active[t]:
                continue
            active[t] = False
            tp = n + t
            for c in range(k_near):
                if entries >= max_entries:
                    break
                w = near[t, c]
                u, i = tour_of[t], pos_of[t]
                if w < n:
                    v, j = w, 0
                else:
                    v, j = tour_of[w - n], pos_of[w - n]
                moved = False
                new_u, new_v, serv_u, serv_v = 0.0, -1.0, 0.0, 0.0
                if u < 0:
                    # a skipped task (prize): insert it just after w where it fits
                    if v < 0:
                        continue
                    x, y = route[v, j], route[v, j + 1]
                    entries += 3
                    new_v = length[v] + legs[x, tp] + legs[tp, y] - legs[x, y]
                    if accept(length, served, speeds, ranges, limits, v, -1, new_v, -1.0, served[v] + services[t],
                              0.0, False, prizes[t]):
                        touched[0], touched[1], touched[2], touched[3] = x, y, x, y
                        for p in range(size[v] + 1, j, -1):
                            route[v, p + 1] = route[v, p]
                        route[v, j + 1] = tp
                        size[v] += 1
                        u, new_u, serv_u, new_v, serv_v = v, new_v, served[v] + services[t], -1.0, 0.0
                        moved = True
                elif v < 0:
                    # w skipped (prize): swap it in for t where it fits
                    a, b = route[u, i - 1], route[u, i + 1]
                    entries += 4
                    new_u = length[u] + legs[a, w] + legs[w, b] - legs[a, tp] - legs[tp, b]
                    serv_u = served[u] - services[t] + services[w - n]
                    if accept(length, served, speeds, ranges, limits, u, -1, new_u, -1.0, serv_u, 0.0, False,
                              prizes[w - n] - prizes[t]):
                        touched[0], touched[1], touched[2], touched[3] = a, b, a, b
                        route[u, i] = w
                        tour_of[t] = -1
                        moved = True
                else:
                    # relocate t just after w
                    if not (u == v and (j == i or j == i - 1)):
                        a, b = route[u, i - 1], route[u, i + 1]
                        x, y = route[v, j], route[v, j + 1]
                        entries += 6
                        drop = legs[a, b] - legs[a, tp] - legs[tp, b]
                        add = legs[x, tp] + legs[tp, y] - legs[x, y]
                        if u == v:
                            new_u, new_v, serv_u, serv_v = length[u] + drop + add, -1.0, served[u], 0.0
                        else:
                            new_u, new_v = length[u] + drop, length[v] + add
                            serv_u, serv_v = served[u] - services[t], served[v] + services[t]
                        if accept(length, served, speeds, ranges, limits, u, v, new_u, new_v, serv_u, serv_v,
                                  objective == 1, 0.0):
                            touched[0], touched[1], touched[2], touched[3] = a, b, x, y
                            # take t out of u, then put it after position j of v (shifted if it stood before t)
                            for p in range(i, size[u] + 1):
                                route[u, p] = route[u, p + 1]
                            size[u] -= 1
                            if u == v and j > i:
                                j -= 1
                            for p in range(size[v] + 1, j, -1):
                                route[v, p + 1] = route[v, p]
                            route[v, j + 1] = tp
                            size[v] += 1
                            moved = True
                    # exchange t and the task w
                    if not moved and w >= n:
                        a, b = route[u, i - 1], route[u, i + 1]
                        x, y = route[v, j - 1], route[v, j + 1]
                        if u == v and (j == i + 1 or j == i - 1):
                            first, second = (tp, w) if j == i + 1 else (w, tp)
                            before = route[u, min(i, j) - 1]
                            after = route[u, max(i, j) + 1]
                            entries += 6
                            delta = (legs[before, second] + legs[second, first] + legs[first, after]
                                     - legs[before, first] - legs[first, second] - legs[second, after])
                            new_u, new_v, serv_u, serv_v = length[u] + delta, -1.0, served[u], 0.0
                        else:
                            entries += 8
                            d_u = legs[a, w] + legs[w, b] - legs[a, tp] - legs[tp, b]
                            d_v = legs[x, tp] + legs[tp, y] - legs[x, w] - legs[w, y]
                            if u == v:
                                new_u, new_v, serv_u, serv_v = length[u] + d_u + d_v, -1.0, served[u], 0.0
                            else:
                                new_u, new_v = length[u] + d_u, length[v] + d_v
                                serv_u = served[u] - services[t] + services[w - n]
                                serv_v = served[v] - services[w - n] + services[t]
                        if accept(length, served, speeds, ranges, limits, u, v, new_u, new_v, serv_u, serv_v,
                                  objective == 1, 0.0):
                            touched[0], touched[1], touched[2], touched[3] = a, b, x, y
                            route[u, i], route[v, j] = w, tp
                            moved = True
                    # 2-opt within the tour: reverse a segment so that t and w become neighbours
                    if not moved and u == v:
                        lo, hi = min(i, j), max(i, j)
                        for variant in range(2):
                            # variant 0 reverses lo+1..hi, variant 1 reverses lo..hi-1 (never the base at 0)
                            first, last = (lo + 1, hi) if variant == 0 else (lo, hi - 1)
                            if last - first < 1 or first < 1:
                                continue
                            p, q = route[u, first - 1], route[u, last + 1]
                            s, e = route[u, first], route[u, last]
                            entries += 4
                            delta = legs[p, e] + legs[s, q] - legs[p, s] - legs[e, q]
                            if not symmetric:
                                for r in range(first, last):
                                    entries += 2
                                    delta += legs[route[u, r + 1], route[u, r]] - legs[route[u, r], route[u, r + 1]]
                            new_u, new_v, serv_u, serv_v = length[u] + delta, -1.0, served[u], 0.0
                            if accept(length, served, speeds, ranges, limits, u, -1, new_u, -1.0, serv_u, 0.0,
                                      objective == 1, 0.0):
                                touched[0], touched[1], touched[2], touched[3] = p, q, s, e
                                while first < last:
                                    route[u, first], route[u, last] = route[u, last], route[u, first]
                                    first += 1
                                    last -= 1
                                moved = True
                                break
                if moved:
                    touched[4], touched[5] = tp, w
                    for z in range(6):
                        if n <= touched[z] < n + m:
                            active[touched[z] - n] = True
                    # the changed tours' lengths from the moves' changes (no leg is read again)
                    length[u], served[u] = new_u, serv_u
                    if v >= 0 and v != u and new_v >= 0:
                        length[v], served[v] = new_v, serv_v
                    for z in (u, v):
                        if z < 0:
                            continue
                        for p in range(1, size[z] + 1):
                            task = route[z, p] - n
                            tour_of[task], pos_of[task] = z, p
                    improved = True
                    break
    return entries


def accept(length, served, speeds, ranges, limits, u, v, new_u, new_v, serv_u, serv_v, makespan, gain):
    """Whether a move that gives tour u (and v, when v >= 0 and v != u) these lengths and services
    keeps their limits and improves: the collected prize rises by ``gain`` > 0, or it stays
    (``gain`` 0) and the summed length falls (total, prize), or the longer time of the two falls or
    stays while the summed length falls (makespan)."""
    if gain < 0:
        return False
    if not new_u < np.inf:  # a leg that cannot be flown (inf, or inf - inf)
        return False
    time_u = new_u / speeds[u] + serv_u
    if new_u > ranges[u] * (1 + 1e-9) or time_u > limits[u] * (1 + 1e-9):
        return False
    old_len = length[u]
    old_peak = length[u] / speeds[u] + served[u]
    new_len = new_u
    new_peak = time_u
    if v >= 0 and v != u:
        if not new_v < np.inf:
            return False
        time_v = new_v / speeds[v] + serv_v
        if new_v > ranges[v] * (1 + 1e-9) or time_v > limits[v] * (1 + 1e-9):
            return False
        old_len += length[v]
        old_peak = max(old_peak, length[v] / speeds[v] + served[v])
        new_len += new_v
        new_peak = max(new_peak, time_v)
    if gain > 0:
        return True
    tol = 1e-10 * (1.0 + abs(old_len))
    if not makespan:
        return new_len < old_len - tol
    peak_tol = 1e-10 * (1.0 + abs(old_peak))
    if new_peak < old_peak - peak_tol:
        return True
    return new_peak <= old_peak and new_len < old_len - tol
