"""The counted local search of routing heuristics: a giant tour's split, improved tour by tour by the
granular descent of :mod:`.routing_descent_loop` (compiled where numba is), back as a giant tour."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem
from allocbench.families.routing_tours import OBJECTIVES, RoutingData


class TourSearch:
    """The counted local search on the tours of a split giant tour (:mod:`.routing_descent_loop`);
    ``split`` maps giant tours (rows) to encoded solutions.

    Its neighbour lists read every leg once (charged as ``(n + m)^2`` leg reads when it is built); a
    descent is charged the leg reads it made. A full evaluation reads at most ``n + m`` legs, so
    ``n + m`` reads are charged as one evaluation.
    """

    # The granular neighbourhood: each task's moves with its NEAR nearest points. Of 4, 6, 8, 12 and 20 tried
    # on eil51/eil76 with 2 salesmen at 20,000 evaluations, 8 came closest to the published optima; prize,
    # whose skipped tasks are inserted only next to their nearest points, did better with 16 than 8 on
    # the committed domain instances.
    NEAR = {"total": 8, "makespan": 8, "prize": 16}

    def __init__(self, problem: Problem, split: Callable[[NDArray[np.int64]], NDArray[np.int64]]) -> None:
        data: RoutingData = problem.extra
        n, m = data.n_uavs, data.n_tasks
        points = n + m
        legs = np.asarray(data.legs, dtype=float)
        self._legs = np.zeros((points + 1, points + 1))  # point n + m: where an open tour ends (legs 0)
        self._legs[:points, :points] = legs
        self._end = np.full(n, points, dtype=np.int64) if data.open else np.arange(n, dtype=np.int64)
        self._symmetric = bool(np.array_equal(legs, legs.T))
        rows = legs[n:].copy()
        rows[np.arange(m), n + np.arange(m)] = np.inf
        near = min(self.NEAR[data.objective], points - 1)
        self._near = np.ascontiguousarray(np.argsort(rows, axis=1, kind="stable")[:, :near])
        self._split, self._unit = split, problem.length
        self.n_uavs, self.n_tasks = n, m
        # writable copies, as in GiantTours: a read-only array would compile the kernel again inside a run
        fields = data.filled()
        self._speeds, self._services, self._ranges = fields.speeds, fields.services, fields.ranges
        self._limits, self._prizes = fields.time_limits, fields.prizes
        self._objective = OBJECTIVES.index(data.objective)
        problem.charge(points * points / self._unit)
        from allocbench.core.compiled import kernel
        compiled = "allocbench.solvers.heuristics.routing_descent_kernel"
        descend, accept = kernel(compiled, "descend"), kernel(compiled, "accept")
        if descend is None or accept is None:
            from allocbench.solvers.heuristics.routing_descent_loop import accept, descend
        self._descend, self._accept = descend, accept

    def tours(self, encoded: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """An encoded solution's tours as rows (base, tasks as points, end) and their sizes (the tasks
        after the last separator, skipped, are in no row)."""
        n, m = self.n_uavs, self.n_tasks
        route = np.empty((n, m + 2), dtype=np.int64)
        size = np.zeros(n, dtype=np.int64)
        uav = 0
        route[0, 0] = 0
        for entry in encoded:
            if uav >= n:
                break
            if entry < 0:
                route[uav, size[uav] + 1] = self._end[uav]
                uav += 1
                if uav < n:
                    route[uav, 0] = uav
            else:
                size[uav] += 1
                route[uav, size[uav]] = n + entry
        return route, size

    def encoded(self, route: NDArray[np.int64], size: NDArray[np.int64]) -> NDArray[np.int64]:
        """The encoded solution of these tours (the tasks in none of them last, as skipped)."""
        visited = self.order(route, size, skipped=False)
        left = np.setdiff1d(np.arange(self.n_tasks), visited)
        parts = [np.append(route[u, 1:size[u] + 1] - self.n_uavs, -1) for u in range(self.n_uavs)]
        return np.concatenate(parts + [left]).astype(np.int64)

    def order(self, route: NDArray[np.int64], size: NDArray[np.int64], skipped: bool = True) -> NDArray[np.int64]:
        """The giant tour of these tours: their tasks in UAV order, then (``skipped``) the others."""
        visited = np.concatenate([route[u, 1:size[u] + 1] for u in range(self.n_uavs)]) - self.n_uavs
        if not skipped:
            return visited.astype(np.int64)
        return np.concatenate([visited, np.setdiff1d(np.arange(self.n_tasks), visited)]).astype(np.int64)

    def _neighbours(self, route: NDArray[np.int64], size: NDArray[np.int64]) -> NDArray[np.int64]:
        """Each task's point before and after it (m x 2; -1 for a skipped task)."""
        n = self.n_uavs
        pairs = np.full((self.n_tasks, 2), -1, dtype=np.int64)
        for u in range(n):
            tasks = route[u, 1:size[u] + 1] - n
            pairs[tasks, 0] = route[u, :size[u]]
            pairs[tasks, 1] = route[u, 2:size[u] + 2]
        return pairs

    def descend(self, problem: Problem, route: NDArray[np.int64], size: NDArray[np.int64], rng: np.random.Generator,
                active: NDArray[np.bool_] | None = None) -> None:
        """Improve these tours in place (from the ``active`` tasks; all by default); charged."""
        m = self.n_tasks
        slack = 22 + 4 * m  # the most one neighbour's moves read: the descent stops within this of its allowance
        allowance = int(problem.remaining * self._unit) - slack
        if allowance <= 0:
            return
        active = np.ones(m, dtype=np.bool_) if active is None else np.ascontiguousarray(active, dtype=np.bool_)
        entries = self._descend(self._legs, self.n_uavs, route, size, self._near, rng.permutation(m).astype(np.int64),
                                active, self._speeds, self._services, self._ranges, self._limits, self._prizes,
                                self._objective, self._symmetric, allowance, self._accept)
        problem.charge(entries / self._unit)

    def improve(self, problem: Problem, order: NDArray[np.int64], rng: np.random.Generator,
                reference: NDArray[np.int64] | None = None) -> NDArray[np.int64]:
        """The giant tour of ``order``'s split after a descent (its tours in UAV order); charged. With a
        ``reference`` (an order already descended), only the tasks whose neighbours differ from its
        split's start active."""
        route, size = self.tours(self._split(order)[0])
        active = None
        if reference is not None:
            before = self._neighbours(*self.tours(self._split(reference)[0]))
            active = (self._neighbours(route, size) != before).any(axis=1)
        self.descend(problem, route, size, rng, active)
        return self.order(route, size)

    def ruin(self, route: NDArray[np.int64], size: NDArray[np.int64], rng: np.random.Generator,
             share: float) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
        """Copies of these tours without a random ``share`` of their tasks (at least one), and the tasks
        to look at again: the removed ones and their neighbours (a kick for prize, whose descent
        inserts what fits)."""
        n = self.n_uavs
        visited = self.order(route, size, skipped=False)
        active = np.zeros(self.n_tasks, dtype=np.bool_)
        if len(visited) == 0:
            return route.copy(), size.copy(), ~active
        drop = rng.choice(visited, size=max(1, int(round(share * len(visited)))), replace=False)
        pairs = self._neighbours(route, size)
        active[drop] = True
        for point in pairs[drop].ravel():
            if point >= n and point - n < self.n_tasks:
                active[point - n] = True
        out, kept, dropped = route.copy(), size.copy(), set(drop.tolist())
        for u in range(n):
            tasks = [int(p) for p in route[u, 1:size[u] + 1] if p - n not in dropped]
            kept[u] = len(tasks)
            out[u, 1:len(tasks) + 1] = tasks
            out[u, len(tasks) + 1] = self._end[u]
        return out, kept, active
