"""PyVRP's hybrid genetic search (Wouda, Lan and Kool 2024) on routing problems: the strong reference,
which the harness cannot count (it evaluates inside compiled code). It runs for a wall time
(``seconds``), seeded, is marked uncounted in the report, and its answer is scored by the counted
evaluate once.

The model: a depot per UAV at its base (and, for open tours, one shared end depot every point reaches
at no cost), one vehicle per UAV starting there, every task a required client (for ``prize`` an optional
one whose prize outweighs any tours' length, so that PyVRP collects first); distances are the legs
scaled to integers and rounded up, so that its ``max_distance`` (the range, rounded down) and
``shift_duration`` (the time limit, rounded down; legs / speed + services, per UAV through its own
profile) never accept a tour over a true limit. PyVRP minimises the summed distance: on a
``makespan`` instance its tours are those of least total length, scored by their makespan (it has no
min-max objective), which the message says.

Wouda, N. A., Lan, L., & Kool, W. (2024). PyVRP: a high-performance VRP solver package. INFORMS
Journal on Computing 36(4), 943-955.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from allocbench.core.problem import Problem
from allocbench.core.result import SolveResult
from allocbench.families.routing_tours import RoutingData, encode
from allocbench.solvers.base import register
from allocbench.solvers.heuristics.routing_uncounted import UNITS as _UNITS
from allocbench.solvers.heuristics.routing_uncounted import prize_units, wall_seconds


def solve_with_pyvrp(data: RoutingData, seconds: float, seed: int) -> tuple[int, ...] | None:
    """The best feasible tours PyVRP finds in ``seconds`` (None: none feasible)."""
    from pyvrp import Model
    from pyvrp.stop import MaxRuntime
    n, m = data.n_uavs, data.n_tasks
    legs = np.asarray(data.legs, dtype=float)
    finite = np.isfinite(legs)
    scale = _UNITS / max(float(legs[finite].max()) if finite.any() else 1.0, 1e-300)
    far = 10 ** 12  # a leg that cannot be flown
    units = np.where(finite, np.ceil(np.where(finite, legs, 0.0) * scale), far).astype(np.int64)
    fields = data.filled()
    speeds, services = fields.speeds, fields.services
    model = Model()
    points = [model.add_location(0.0, 0.0) for _ in range(n + m + (1 if data.open else 0))]
    depots = [model.add_depot(points[k]) for k in range(n)]
    end = model.add_depot(points[n + m]) if data.open else None
    profiles = {}
    for speed in sorted(set(speeds.tolist())):
        profiles[speed] = model.add_profile()
    for k in range(n):
        model.add_vehicle_type(
            start_depot=depots[k], end_depot=end if data.open else depots[k], profile=profiles[float(speeds[k])],
            max_distance=(int(math.floor(float(data.ranges[k]) * scale)) if data.ranges is not None
                          else 9223372036854775807),
            shift_duration=(int(math.floor(float(data.time_limits[k]) * scale)) if data.time_limits is not None
                            else 9223372036854775807), name=f"uav{k}")
    prizes = prize_units(data, n + m) if data.objective == "prize" else np.zeros(m, dtype=np.int64)
    for j in range(m):
        model.add_client(points[n + j], service_duration=int(math.ceil(float(services[j]) * scale)),
                         required=data.objective != "prize", prize=int(prizes[j]))
    for speed, profile in profiles.items():
        for a in range(n + m):
            for b in range(n + m):
                if a != b:
                    model.add_edge(points[a], points[b], int(units[a, b]),
                                   int(math.ceil(units[a, b] / speed)), profile=profile)
            if data.open:
                model.add_edge(points[a], points[n + m], 0, 0, profile=profile)
                model.add_edge(points[n + m], points[a], far, far, profile=profile)
    result = model.solve(MaxRuntime(seconds), seed=seed, display=False, collect_stats=False)
    if not result.is_feasible():
        return None
    tours: list[list[int]] = [[] for _ in range(n)]
    for route in result.best.routes():
        # a route's activities are its depots and its clients, each client by its own index (our task)
        tours[route.vehicle_type()] = [int(act.idx) for act in route if _is_client(act)]
    return encode(tours, m)


def _is_client(activity: Any) -> bool:
    flag = activity.is_client
    return bool(flag() if callable(flag) else flag)


@register("pyvrp", "heuristic", "PyVRP's hybrid genetic search for `seconds` of wall time, seeded (uncounted: it "
          "evaluates inside compiled code)", params={"seconds": 1.0}, reads_costs=True,
          families=("routing", "routing-prize"),
          accounting="uncounted: PyVRP evaluates inside compiled code for `seconds` of wall time; the harness "
                     "counts its answer once")
def pyvrp_solver(problem: Problem, rng: np.random.Generator) -> Any:
    """PyVRP for ``seconds`` (or the run's time limit, if shorter), seeded from ``rng``."""
    seconds = wall_seconds(problem, "pyvrp", 1.0)
    data: RoutingData = problem.extra
    entries = solve_with_pyvrp(data, seconds, int(rng.integers(0, 2 ** 31 - 1)))
    if entries is None:
        return None
    note = ("PyVRP minimises the total length; its tours are scored by their makespan" if data.objective == "makespan"
            else "")
    return SolveResult(assignment=tuple(None if j < 0 else int(j) for j in entries), cost=math.nan, status="",
                       message=note, family=problem.family)
