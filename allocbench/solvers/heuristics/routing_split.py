"""The optimal split of a giant tour (issue 25, work in progress): the decoder that carries a permutation
DE to routing, as the literature does (Prins 2004, *A simple and effective evolutionary algorithm for
the vehicle routing problem*, Computers & Operations Research 31(12)).

A giant tour is a permutation of the tasks. UAV 0 flies its first segment, UAV 1 the next, and so on
(a segment may be empty); the split chooses the cut points that give the best solution under every
UAV's range and time limit, by dynamic programming over (UAV, position): O(n_uavs x n_tasks^2) segment
evaluations, each extended by one leg at a time. ``total`` sums the segments' lengths; ``makespan``
keeps, per state, the Pareto front of (longest time, total) so that its tie-break by the total is exact
too (a single best pair per state would not be: a larger maximum can be absorbed by a later one).
Prize collection, which must also choose what to skip, is decoded greedily instead
(:func:`prize_split`: :mod:`.routing_split_loop`'s prize decoder, each task where it still fits).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from allocbench.families.routing_tours import RoutingData, encode


def _segments(data: RoutingData, uav: int, order: Sequence[int], start: int) -> list[tuple[float, float]]:
    """(length, time) of UAV ``uav`` flying order[start:stop] for every stop >= start, inf past a limit."""
    speed = 1.0 if data.speeds is None else float(data.speeds[uav])
    out = [(0.0, 0.0)]
    flown, service, last = 0.0, 0.0, uav
    for j in order[start:]:
        point = data.n_uavs + j
        flown += float(data.legs[last, point])
        service += 0.0 if data.services is None else float(data.services[j])
        last = point
        length = flown + (0.0 if data.open else float(data.legs[last, uav]))
        time = length / speed + service
        over = ((data.ranges is not None and length > float(data.ranges[uav]) * (1 + 1e-9))
                or (data.time_limits is not None and time > float(data.time_limits[uav]) * (1 + 1e-9)))
        if over or not math.isfinite(length):
            break  # longer segments only add legs and services: every one of them is over too
        out.append((length, time))
    return out


def nearest_order(data: RoutingData) -> list[int]:
    """The giant tour from UAV 0's base to the nearest task not yet flown, and so on (ties to the
    lower task)."""
    n, m = data.n_uavs, data.n_tasks
    legs = np.asarray(data.legs)
    left, here, order = set(range(m)), 0, []
    while left:
        nearest = min(left, key=lambda j: (legs[here, n + j], j))
        order.append(nearest)
        left.remove(nearest)
        here = n + nearest
    return order


def prize_split(data: RoutingData, order: Sequence[int]) -> tuple[int, ...]:
    """The prize decoder's encoded solution for ``order`` (each task joins the current tour if it fits,
    else the next UAV's, else is skipped): within every limit, whatever the order."""
    from allocbench.solvers.heuristics.routing_split_loop import fits, prize_split_batch
    fields = data.filled()
    out = np.empty((1, data.n_tasks + data.n_uavs), dtype=np.int64)
    prize_split_batch(np.array(data.legs, dtype=float), data.n_uavs, np.array([order], dtype=np.int64),
                      bool(data.open), fields.speeds, fields.services, fields.ranges, fields.time_limits, out, fits)
    return tuple(int(e) for e in out[0])


def _pareto(points: list[tuple[float, float, int]]) -> list[tuple[float, float, int]]:
    """The (peak, total, origin) points that no other has both no larger: the front, by peak."""
    front: list[tuple[float, float, int]] = []
    for point in sorted(points):
        if not front or point[1] < front[-1][1]:
            front.append(point)
    return front


def split(data: RoutingData, order: Sequence[int]) -> tuple[int, ...] | None:
    """The best encoded solution that flies ``order`` in consecutive segments, UAV by UAV; None when
    no split keeps every limit. Objectives ``total`` and ``makespan`` only."""
    if data.objective not in ("total", "makespan"):
        raise ValueError(f"split serves objectives total and makespan, not {data.objective!r}")
    m, n = len(order), data.n_uavs
    # states[k][p]: the first p tasks flown by UAVs 0..k-1, as Pareto points (peak, total, cut)
    states: list[list[list[tuple[float, float, int]]]] = [[[] for _ in range(m + 1)] for _ in range(n + 1)]
    states[0][0] = [(0.0, 0.0, -1)]
    for k in range(n):
        incoming: list[list[tuple[float, float, int]]] = [[] for _ in range(m + 1)]
        for p in range(m + 1):
            if not states[k][p]:
                continue
            for extra, (length, time) in enumerate(_segments(data, k, order, p)):
                q = p + extra
                for peak, total, _ in states[k][p]:
                    if data.objective == "total":
                        incoming[q].append((0.0, total + length, p))
                    else:
                        incoming[q].append((max(peak, time), total + length, p))
        for q in range(m + 1):
            states[k + 1][q] = _pareto(incoming[q]) if data.objective == "makespan" else \
                sorted(incoming[q], key=lambda s: s[1])[:1]
    if not states[n][m]:
        return None
    return _walk_back(data, order, states)


def _walk_back(data: RoutingData, order: Sequence[int], states: list[list[list[tuple[float, float, int]]]]
               ) -> tuple[int, ...]:
    """The tours of the best final state, found again cut by cut from the last UAV back to the first."""
    n, m = data.n_uavs, len(order)
    target = min(states[n][m], key=lambda s: (s[0], s[1]))
    tours: list[list[int]] = [[] for _ in range(n)]
    q, goal = m, target
    for k in range(n - 1, -1, -1):
        p = goal[2]
        tours[k] = list(order[p:q])
        segment = _segments(data, k, order, p)[q - p]
        # the state at (k, p) that this segment extends into the goal
        for peak, total, cut in states[k][p]:
            reached = (0.0 if data.objective == "total" else max(peak, segment[1]), total + segment[0])
            if np.isclose(reached[0], goal[0], rtol=1e-12, atol=1e-12) and \
                    np.isclose(reached[1], goal[1], rtol=1e-12, atol=1e-12):
                goal = (peak, total, cut)
                break
        q = p
    return encode(tours, data.n_tasks)
