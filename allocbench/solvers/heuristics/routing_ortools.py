"""OR-Tools' vehicle routing (guided local search) on routing problems: a reference the harness cannot
count, since it evaluates inside compiled code. It runs for a wall time (``seconds``) and is marked
uncounted in the report; its answer is scored by the counted evaluate once.

The model: one vehicle per UAV starting at its base and ending there (or, for open tours, at a dummy
node every point reaches at no cost); arc cost the leg scaled to integers; a distance dimension
holding each UAV's range and a time dimension (legs / speed + services) holding its time limit, both
with transits rounded up and limits rounded down so that OR-Tools never accepts a tour over a true
limit; ``makespan`` adds the time dimension's global span (the longest tour) to the objective with a
weight that makes it dominate the total; ``prize`` makes every task a disjunction whose penalty, its
prize in units that outweigh any length, is paid when the task is dropped.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from allocbench.core.problem import Problem
from allocbench.families.routing_tours import RoutingData, encode
from allocbench.solvers.base import register
from allocbench.solvers.heuristics.routing_uncounted import UNITS as _UNITS
from allocbench.solvers.heuristics.routing_uncounted import prize_units, wall_seconds

_SPAN_WEIGHT = 1000  # makespan: the span's weight against the summed arcs


def _integers(values: np.ndarray, scale: float, up: bool) -> np.ndarray:
    scaled = np.asarray(values, dtype=float) * scale
    return (np.ceil(scaled) if up else np.rint(scaled)).astype(np.int64)


def solve_with_ortools_routing(data: RoutingData, seconds: float) -> tuple[int, ...] | None:
    """The best tours OR-Tools' guided local search finds in ``seconds`` (None: none found)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    n, m = data.n_uavs, data.n_tasks
    legs = np.asarray(data.legs, dtype=float)
    finite = legs[np.isfinite(legs)]
    scale = _UNITS / max(float(finite.max()) if finite.size else 1.0, 1e-300)
    size = n + m + (1 if data.open else 0)
    big = 10 ** 12
    distance = np.full((size, size), big, dtype=np.int64)
    distance[:n + m, :n + m] = np.where(np.isfinite(legs), _integers(np.where(np.isfinite(legs), legs, 0), scale, True),
                                        big)
    if data.open:
        distance[:, n + m] = 0
    np.fill_diagonal(distance, 0)
    fields = data.filled()
    speeds, services = fields.speeds, fields.services
    ends = [n + m] * n if data.open else list(range(n))
    manager = pywrapcp.RoutingIndexManager(size, n, list(range(n)), ends)
    routing = pywrapcp.RoutingModel(manager)

    def node(index: int) -> int:
        return manager.IndexToNode(index)

    arc = routing.RegisterTransitCallback(lambda a, b: int(distance[node(a), node(b)]))
    routing.SetArcCostEvaluatorOfAllVehicles(arc)
    service_units = np.concatenate([np.zeros(n), _integers(services, scale, True), np.zeros(size - n - m)])
    timings = []
    for k in range(n):
        table = np.ceil(distance / speeds[k]).astype(np.int64) + service_units[:, None].astype(np.int64)
        timings.append(routing.RegisterTransitCallback(lambda a, b, t=table: int(t[node(a), node(b)])))
    horizon = big
    if data.ranges is not None:
        capacities = [int(math.floor(float(r) * scale)) for r in data.ranges]
        routing.AddDimensionWithVehicleCapacity(arc, 0, capacities, True, "length")
    limits = ([int(math.floor(float(t) * scale)) for t in data.time_limits] if data.time_limits is not None
              else [horizon] * n)
    routing.AddDimensionWithVehicleTransitAndCapacity(timings, 0, limits, True, "time")
    if data.objective == "makespan":
        routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(_SPAN_WEIGHT)
    if data.objective == "prize":  # a task may be dropped at the cost of its prize, which outweighs any length
        for j, penalty in enumerate(prize_units(data, n + m)):
            routing.AddDisjunction([manager.NodeToIndex(n + j)], int(penalty))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, int(seconds * 1000)))
    solution = routing.SolveWithParameters(params)
    if solution is None:
        return None
    tours = []
    for k in range(n):
        index, tour = solution.Value(routing.NextVar(routing.Start(k))), []
        while not routing.IsEnd(index):
            tour.append(node(index) - n)
            index = solution.Value(routing.NextVar(index))
        tours.append(tour)
    return encode(tours, m)


@register("ortools-routing", "heuristic", "OR-Tools vehicle routing with guided local search, for `seconds` of wall "
          "time (uncounted: it evaluates inside compiled code)", params={"seconds": 2.0}, deterministic=True,
          reads_costs=True, families=("routing", "routing-prize"),
          accounting="uncounted: OR-Tools evaluates inside compiled code for `seconds` of wall time; the harness "
                     "counts its answer once")
def ortools_routing(problem: Problem, rng: np.random.Generator) -> Any:
    """OR-Tools' routing solver for ``seconds`` (or the run's time limit, if shorter); it takes no seed."""
    return solve_with_ortools_routing(problem.extra, wall_seconds(problem, "ortools-routing", 2.0))
