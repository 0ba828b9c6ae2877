"""A lower bound on routing's total and makespan: the arc LP with subtour cuts, bases merged.

The relaxation (Dantzig, Fulkerson and Johnson 1954's cutting planes, carried to several depots as
in the multi-depot TSP's two-index model; Benavent and Martinez, EJOR 226(1), 2013) keeps one
variable ``x_ab`` in [0, 1] per flyable arc between two points, base to base excluded, and forgets
which UAV flies an arc:

    in(j) = out(j) = 1 for every task j,    out(k) = in(k) <= 1 for every base k,
    x(delta-in(S)) >= 1 for every set S of tasks   (a subtour cut: S is reached from outside it).

Every solution's arcs satisfy these (a tour may here leave one base and end at another, and the
limits are dropped), so the least ``c . x`` bounds the least total from below; each LP solved along
the way bounds it already, so the bound holds whenever the time runs out. Open tours cost nothing
on their way back. For ``makespan`` the arc costs are flight times (legs / the UAV's speed on a
base's arcs, / the fastest speed between tasks), and

    makespan >= max( (LP + sum of services) / n,  max_j min_k (round trip k -> j -> k) / speed_k + service_j ),

the first because the longest of the n tours is at least their mean, the second because some tour
flies task j. The cuts are separated exactly (up to ``CUT_TOLERANCE``) by one maximum flow per task
from the bases (scipy's Dinic on capacities scaled to integers), every violated set added at once.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from allocbench.families.routing_tours import RoutingData

CUT_TOLERANCE = 1e-4  # a set is cut when less than 1 - this flows into it
FLOW_SCALE = 10 ** 6  # capacities for scipy's integral maximum flow
MAX_ROUNDS = 200
# one variable per arc and one maximum flow per task on a dense residual graph: past this many points
# (160,000 arcs) a round takes seconds to minutes, so no bound is attempted; every committed routing
# instance has at most 105
MAX_POINTS = 400


@dataclass(frozen=True)
class TourLpBound:
    """A lower bound on the first objective, and how it was reached."""

    value: float
    rounds: int
    cuts: int
    closed: bool  # no violated subtour cut was left: the value is the relaxation's own
    seconds: float

    def words(self) -> str:
        state = "every subtour cut held" if self.closed else "stopped with cuts still violated"
        return (f"arc LP bound {self.value:.10g} ({self.rounds} LP solves, {self.cuts} subtour cuts, {state}, "
                f"{self.seconds:.2f} s)")


def _arc_costs(data: RoutingData) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """(tails, heads, costs) of every flyable arc, base to base excluded; costs are lengths for total
    and the least flight times for makespan."""
    n, points = data.n_uavs, data.legs.shape[0]
    legs = np.asarray(data.legs, float).copy()
    if data.open:
        legs[n:, :n] = 0.0
    if data.objective == "makespan":
        speeds = data.filled().speeds
        legs[:n, :] /= speeds[:, None]
        legs[n:, :n] /= speeds[None, :]
        legs[n:, n:] /= float(speeds.max())
    tails, heads = np.nonzero(np.isfinite(legs) & ~np.eye(points, dtype=bool))
    keep = (tails >= n) | (heads >= n)
    tails, heads = tails[keep], heads[keep]
    return tails, heads, legs[tails, heads]


def _violated_sets(data: RoutingData, tails: NDArray[np.int64], heads: NDArray[np.int64],
                   x: NDArray[np.float64], deadline: float = math.inf) -> list[frozenset[int]]:
    """Sets of tasks into which less than 1 - CUT_TOLERANCE flows from the bases (a minimum cut from
    a source joined to every base, one per task not already inside a set found); the search stops
    with the sets found so far once ``time.perf_counter()`` passes ``deadline``."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import breadth_first_order, maximum_flow
    n, points = data.n_uavs, data.legs.shape[0]
    source = points
    used = x > 1e-9
    capacity = np.floor(x[used] * FLOW_SCALE).astype(np.int32)
    rows = np.concatenate([tails[used], np.full(n, source)])
    cols = np.concatenate([heads[used], np.arange(n)])
    caps = np.concatenate([capacity, np.full(n, 2 * FLOW_SCALE, dtype=np.int32)])
    graph = csr_array((caps, (rows, cols)), shape=(points + 1, points + 1))
    graph.sum_duplicates()
    dense = graph.toarray().astype(np.int64)
    found: list[frozenset[int]] = []
    covered: set[int] = set()
    for task in range(n, points):
        if task in covered:
            continue
        if time.perf_counter() > deadline:
            break
        result = maximum_flow(graph, source, task)
        if result.flow_value >= (1.0 - CUT_TOLERANCE) * FLOW_SCALE:
            continue
        residual = csr_array((dense - result.flow.toarray()) > 0)
        reached = np.zeros(points + 1, dtype=bool)
        reached[breadth_first_order(residual, source, directed=True, return_predecessors=False)] = True
        inside = frozenset(int(v) for v in np.flatnonzero(~reached[:points]))
        if inside and min(inside) >= n:  # every base is reached from the source, so this holds
            found.append(inside)
            covered |= inside
    return found


def tour_lp_bound(data: RoutingData, time_limit_s: float | None = None) -> TourLpBound | None:
    """The arc LP bound of the module docstring on ``data``'s total or makespan (None for prize, past
    ``MAX_POINTS`` points, or when not even the first LP is solved). HiGHS's dual simplex re-solves
    from the last basis after each round of cuts; the time limit bounds the LP solves and the search
    for cuts alike."""
    import highspy
    if data.objective not in ("total", "makespan") or data.n_tasks == 0 or data.legs.shape[0] > MAX_POINTS:
        return None
    start = time.perf_counter()
    deadline = math.inf if time_limit_s is None else start + time_limit_s
    n, points = data.n_uavs, data.legs.shape[0]
    tails, heads, costs = _arc_costs(data)
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("random_seed", 0)
    h.addVars(costs.size, np.zeros(costs.size), np.ones(costs.size))
    h.changeColsCost(costs.size, np.arange(costs.size, dtype=np.int32), costs.astype(float))
    for point in range(points):
        into, out = np.flatnonzero(heads == point), np.flatnonzero(tails == point)
        if point >= n:  # a task: entered once and left once
            _add_row(h, into, np.ones(into.size), 1.0, 1.0)
            _add_row(h, out, np.ones(out.size), 1.0, 1.0)
        else:  # a base: left at most once, and entered as often as left
            _add_row(h, out, np.ones(out.size), 0.0, 1.0)
            _add_row(h, np.concatenate([out, into]), np.concatenate([np.ones(out.size), -np.ones(into.size)]),
                     0.0, 0.0)
    value, rounds, cuts, closed = -math.inf, 0, 0, False
    outside = np.zeros(points, dtype=bool)
    while rounds < MAX_ROUNDS:
        if time_limit_s is not None and rounds and time.perf_counter() - start > time_limit_s:
            break
        if time_limit_s is not None:
            h.setOptionValue("time_limit", max(0.05, time_limit_s - (time.perf_counter() - start)))
        h.run()
        rounds += 1
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            break
        value = max(value, float(h.getInfo().objective_function_value))
        sets = _violated_sets(data, tails, heads, np.asarray(h.getSolution().col_value), deadline)
        if not sets:
            closed = time.perf_counter() <= deadline  # else the search for cuts was cut short
            break
        for inside in sets:
            outside[:] = True
            outside[list(inside)] = False
            entering = np.flatnonzero(outside[tails] & ~outside[heads])
            _add_row(h, entering, np.ones(entering.size), 1.0, highspy.kHighsInf)
            cuts += 1
    if not math.isfinite(value):
        return None
    if data.objective == "makespan":
        value = _makespan_bound(data, value)
    return TourLpBound(value=value, rounds=rounds, cuts=cuts, closed=closed, seconds=time.perf_counter() - start)


def _add_row(h, columns: NDArray[np.int64], values: NDArray[np.float64], lower: float, upper: float) -> None:
    h.addRow(lower, upper, columns.size, columns.astype(np.int32), values.astype(float))


def _makespan_bound(data: RoutingData, flight_times: float) -> float:
    """The larger of the mean-tour bound and the farthest task's round trip (module docstring)."""
    n, m = data.n_uavs, data.n_tasks
    fields = data.filled()
    speeds, services = fields.speeds, fields.services
    legs = np.asarray(data.legs, float)
    back = np.zeros((m, n)) if data.open else legs[n:, :n]
    trips = (legs[:n, n:] + back.T) / speeds[:, None] + services[None, :]
    return max((flight_times + float(services.sum())) / n, float(trips.min(axis=0).max()))
