"""Tours for the routing family: the data, the flat encoding of a list of
tours, the independent check that recomputes every length, time and prize, and an exhaustive optimum
for small instances. Nothing here is shared with a solver.

The model. UAV i starts at its base (point i of the leg matrix), flies an ordered tour of tasks (task j
is point ``n_uavs + j``) and returns to its base, or with ``open`` ends at its last task. A tour's
*length* is the sum of its legs; its *time* is length / ``speeds[i]`` plus the ``services`` of its
tasks. ``ranges[i]`` limits UAV i's length and ``time_limits[i]`` its time. Objectives:

- ``total``: every task exactly once; minimise the summed lengths (a multi-depot VRP with limits);
- ``makespan``: every task exactly once; minimise the longest tour *time*, ties by the total length
  (min-max multiple TSP);
- ``prize``: a task may be skipped; maximise the collected ``prizes`` within every limit, ties by the
  total length (team orienteering). This is a maximisation and is reported as one.

The encoding. A solution is a tuple of ``n_tasks + n_uavs`` integers: UAV 0's tour, ``-1``, UAV 1's
tour, ``-1``, ... UAV n-1's tour, ``-1``, then the skipped tasks (a record holds each ``-1`` as
None). Every task appears exactly once and there are exactly ``n_uavs`` separators, so every
solution of an instance has the same length and a batch of them is a matrix, as the counted problem
of the other families scores them.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.family import CAPACITY_RTOL, Checked

OBJECTIVES = ("total", "makespan", "prize")
SEPARATOR = -1
MAX_ENUMERATED_TASKS = 8  # the exhaustive optimum: (n_uavs + 1)^n_tasks assignments of tasks


@dataclass(frozen=True)
class RoutingData:
    """A routing problem: the square ``legs`` over bases then tasks, and its limits and prizes."""

    legs: NDArray[np.float64]
    n_uavs: int
    objective: str = "total"
    open: bool = False
    speeds: NDArray[np.float64] | None = None
    services: NDArray[np.float64] | None = None
    ranges: NDArray[np.float64] | None = None
    time_limits: NDArray[np.float64] | None = None
    prizes: NDArray[np.float64] | None = None

    @property
    def n_tasks(self) -> int:
        return int(self.legs.shape[0]) - self.n_uavs

    @property
    def length(self) -> int:
        """Entries of an encoded solution."""
        return self.n_tasks + self.n_uavs

    def filled(self) -> Filled:
        """The optional fields with their defaults (speed 1, no service, no limit, no prize) as fresh
        writable float arrays, the form the solvers' code wants (numba types a read-only array apart)."""
        n, m = self.n_uavs, self.n_tasks

        def given(values: NDArray[np.float64] | None, size: int, default: float) -> NDArray[np.float64]:
            return np.full(size, default) if values is None else np.array(values, dtype=float)
        return Filled(speeds=given(self.speeds, n, 1.0), services=given(self.services, m, 0.0),
                      ranges=given(self.ranges, n, np.inf), time_limits=given(self.time_limits, n, np.inf),
                      prizes=given(self.prizes, m, 0.0))


@dataclass(frozen=True)
class Filled:
    """A routing problem's per-UAV and per-task fields, defaults filled in (:meth:`RoutingData.filled`)."""

    speeds: NDArray[np.float64]
    services: NDArray[np.float64]
    ranges: NDArray[np.float64]
    time_limits: NDArray[np.float64]
    prizes: NDArray[np.float64]


def encode(tours: Sequence[Sequence[int]], n_tasks: int) -> tuple[int, ...]:
    """The flat encoding of one tour per UAV (the tasks in none of them come last, as skipped)."""
    visited = [int(j) for tour in tours for j in tour]
    skipped = sorted(set(range(n_tasks)) - set(visited))
    out: list[int] = []
    for tour in tours:
        out += [int(j) for j in tour] + [SEPARATOR]
    return tuple(out + skipped)


def decode(entries: Sequence[Any], n_uavs: int, n_tasks: int) -> tuple[list[list[int]], list[int]]:
    """(tours, skipped) of an encoded solution; ValueError saying what is malformed."""
    if len(entries) != n_tasks + n_uavs:
        raise ValueError(f"it has {len(entries)} entries, expected n_tasks + n_uavs ({n_tasks + n_uavs})")
    tours: list[list[int]] = [[]]
    for entry in entries:
        if entry is None:  # the harness's records hold a separator as None, like an idle UAV elsewhere
            entry = SEPARATOR
        if isinstance(entry, (bool, np.bool_)) or not isinstance(entry, (int, np.integer)):
            raise ValueError(f"an entry is not a task index or the separator -1 ({entry!r})")
        if entry == SEPARATOR:
            tours.append([])
        elif 0 <= entry < n_tasks:
            tours[-1].append(int(entry))
        else:
            raise ValueError(f"task {int(entry)} does not exist")
    if len(tours) != n_uavs + 1:
        raise ValueError(f"it has {len(tours) - 1} separators, expected one per UAV ({n_uavs})")
    seen = [j for tour in tours for j in tour]
    if len(set(seen)) != len(seen):
        twice = next(j for j in seen if seen.count(j) > 1)
        raise ValueError(f"task {twice} appears twice")
    return tours[:-1], tours[-1]


def tour_length(data: RoutingData, uav: int, tour: Sequence[int]) -> float:
    """The summed legs of UAV ``uav``'s tour: base, the tasks in order, and back unless open."""
    if not tour:
        return 0.0
    points = [uav] + [data.n_uavs + j for j in tour] + ([] if data.open else [uav])
    return float(sum(float(data.legs[a, b]) for a, b in zip(points[:-1], points[1:])))


def tour_time(data: RoutingData, uav: int, tour: Sequence[int], length: float) -> float:
    """Flying ``length`` at the UAV's speed plus the services of its tasks."""
    speed = 1.0 if data.speeds is None else float(data.speeds[uav])
    service = 0.0 if data.services is None else float(sum(float(data.services[j]) for j in tour))
    return length / speed + service


def _within(value: float, limit: float) -> bool:
    return value <= limit + CAPACITY_RTOL * max(1.0, abs(limit))


def check_tours(data: RoutingData, entries: Sequence[Any]) -> Checked:
    """Feasibility and score of an encoded solution recomputed from the data alone.

    ``cost`` is the objective's value: the summed lengths (``total``), the longest tour time
    (``makespan``) or the collected prize (``prize``, to be maximised); ``total`` is the summed
    lengths (every objective's tie-break).
    """
    try:
        tours, skipped = decode(entries, data.n_uavs, data.n_tasks)
    except ValueError as exc:
        return Checked(False, math.inf, math.inf, str(exc), malformed=True)
    if skipped and data.objective != "prize":
        return Checked(False, math.inf, math.inf, f"task {skipped[0]} is not visited (objective "
                                                   f"{data.objective!r} visits every task)")
    lengths, times = [], []
    for uav, tour in enumerate(tours):
        length = tour_length(data, uav, tour)
        if not math.isfinite(length):
            return Checked(False, math.inf, math.inf, f"UAV {uav}'s tour has a leg that cannot be flown")
        time = tour_time(data, uav, tour, length)
        if data.ranges is not None and not _within(length, float(data.ranges[uav])):
            return Checked(False, math.inf, math.inf, f"UAV {uav}'s tour is {length:.6g} long, over its range "
                                                       f"{float(data.ranges[uav]):.6g}")
        if data.time_limits is not None and not _within(time, float(data.time_limits[uav])):
            return Checked(False, math.inf, math.inf, f"UAV {uav}'s tour takes {time:.6g}, over its time limit "
                                                       f"{float(data.time_limits[uav]):.6g}")
        lengths.append(length)
        times.append(time)
    total = float(sum(lengths))
    if data.objective == "total":
        return Checked(True, total, total)
    if data.objective == "makespan":
        return Checked(True, float(max(times, default=0.0)), total)
    assert data.prizes is not None
    collected = float(sum(float(data.prizes[j]) for tour in tours for j in tour))
    return Checked(True, collected, total)


def better(data: RoutingData, a: Checked, b: Checked, rtol: float = 1e-9) -> bool:
    """Whether feasible ``a`` beats ``b``: lower cost (higher prize), then a lower total."""
    if not b.feasible:
        return a.feasible
    if not a.feasible:
        return False
    scale = max(1.0, abs(a.cost), abs(b.cost))
    if abs(a.cost - b.cost) > rtol * scale:
        return a.cost > b.cost if data.objective == "prize" else a.cost < b.cost
    return a.total < b.total - rtol * max(1.0, abs(a.total), abs(b.total))


def _shortest_orders(data: RoutingData, uav: int) -> dict[int, tuple[float, tuple[int, ...]]]:
    """For every subset of tasks (a bit mask), the shortest order in which UAV ``uav`` flies it."""
    best: dict[int, tuple[float, tuple[int, ...]]] = {0: (0.0, ())}
    for size in range(1, data.n_tasks + 1):
        for subset in itertools.combinations(range(data.n_tasks), size):
            mask = sum(1 << j for j in subset)
            best[mask] = min(((tour_length(data, uav, order), order) for order in itertools.permutations(subset)),
                             key=lambda pair: pair[0])
    return best


def enumerate_best(data: RoutingData) -> tuple[Checked, tuple[int, ...]] | None:
    """The optimum by exhaustion (every task on every UAV or skipped, every order), for up to
    :data:`MAX_ENUMERATED_TASKS` tasks; None when no solution is feasible. Written for the tests:
    it trusts nothing but :func:`check_tours`, which scores every candidate it keeps."""
    if data.n_tasks > MAX_ENUMERATED_TASKS:
        raise ValueError(f"enumeration is limited to {MAX_ENUMERATED_TASKS} tasks, got {data.n_tasks}")
    orders = [_shortest_orders(data, i) for i in range(data.n_uavs)]
    owners = range(-1 if data.objective == "prize" else 0, data.n_uavs)
    best: tuple[Checked, tuple[int, ...]] | None = None
    for choice in itertools.product(owners, repeat=data.n_tasks):
        masks = [sum(1 << j for j, owner in enumerate(choice) if owner == i) for i in range(data.n_uavs)]
        tours = [orders[i][mask][1] for i, mask in enumerate(masks)]
        entries = encode(tours, data.n_tasks)
        checked = check_tours(data, entries)
        if checked.feasible and (best is None or better(data, checked, best[0])):
            best = (checked, entries)
    return best
