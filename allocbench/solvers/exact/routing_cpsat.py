"""Routing with CP-SAT's circuit constraint (issue 25, work in progress): one ``AddCircuit`` per UAV over
its base (node 0) and the tasks, a self-loop marking a task the UAV does not fly (or, on the base, a UAV
that stays home).

CP-SAT needs integers: every leg is scaled so that the longest is ``RESOLUTION`` and rounded. The
solution is scored again from the true legs by :func:`allocbench.families.routing_tours.check_tours`;
limits use the legs rounded *up*, so a tour CP-SAT accepts is within its true limits (one that lies
within rounding of a limit may be refused: the engine is then not exact there, and says so in
``exact_to``). A bound on the scaled problem bounds the true optimum only up to the rounding of the
arcs a solution uses, so CP-SAT's optimality is reported with that tolerance, never as a zero gap.

Before the search, in at most ``LP_SHARE`` of the time limit, two bounds of the engine's own are
found (:mod:`.routing_lp`'s arc LP with subtour cuts for total and makespan, :mod:`.routing_subset`'s
farthest-tasks bound for makespan); where CP-SAT stops short of optimal, the bound reported is the
largest of its own and these. For makespan the larger is also a cut on the objective (less a
rounding margin). The search starts from the nearest-neighbour giant tour, split optimally (total,
makespan, where that keeps every limit) or by the prize decoder (:mod:`..heuristics.routing_split`).

CP-SAT runs ``WORKERS`` = 4 threads on this machine's two cores: with two, its portfolio has one
full-problem search (``default_lp``) beside the first-solution and neighbourhood workers; with four it
adds ``core`` and ``no_lp``, which is what closes 5 x 20 makespan within the minute
(``benchmarks/bench_routing.py``; with two it stopped 4.5-6% above its bound there in 60 s).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from allocbench.families.routing_tours import RoutingData, check_tours, encode

RESOLUTION = 10 ** 7  # the longest leg in scaled units
WORKERS = 4  # more than the cores: CP-SAT's portfolio gains its core and no_lp searches (docstring)
LP_SHARE = 0.25  # of the time limit, at most, for the arc LP bound before CP-SAT's search


@dataclass(frozen=True)
class RoutingCpsatResult:
    """The engine's claim: status, encoded solution, its true value, a true lower bound on the first
    objective (upper for prize), and the relative tolerance to which "optimal" holds."""

    status: str
    entries: tuple[int, ...] | None
    value: float
    bound: float
    exact_to: float
    message: str


def solve_routing_cpsat(data: RoutingData, time_limit_s: float | None = None, bounds: bool = True,
                        floor: float | None = None) -> RoutingCpsatResult:
    """Routing by CP-SAT (see the module docstring); ``bounds`` False leaves out the LP and subset
    bounds; ``floor``, a lower bound on the makespan proven elsewhere, is cut and reported as theirs."""
    from ortools.sat.python import cp_model
    start = time.perf_counter()
    found = _bounds(data, time_limit_s) if bounds else []
    known = [b.value for b in found] + ([] if floor is None or data.objective != "makespan" else [floor])
    proven = max(known, default=None)  # the best of them, or None
    bound_note = "".join(f"; {b.words()}" for b in found)
    m, n = data.n_tasks, data.n_uavs
    finite = data.legs[np.isfinite(data.legs)]
    scale = RESOLUTION / max(float(finite.max()) if finite.size else 1.0, 1e-300)
    fields = data.filled()
    speeds, services = fields.speeds, fields.services
    model = cp_model.CpModel()
    visits = [[None] * m for _ in range(n)]
    lengths, times, slack = [], [], 0.0
    chosen_arcs: list[list[tuple[int, int, object]]] = []
    circuits: list[list[tuple[int, int, Any]]] = []
    flight = [np.zeros((m + 1, m + 1), dtype=np.int64) for _ in range(n)]  # scaled flight times, for the start
    for k in range(n):
        nodes = [k] + [n + j for j in range(m)]
        legs = data.legs[np.ix_(nodes, nodes)].astype(float)
        if data.open:
            legs[1:, 0] = 0.0
        arcs, length_terms, limit_terms, time_terms = [], [], [], []
        for a in range(m + 1):
            for b in range(m + 1):
                if a == b or not math.isfinite(legs[a, b]):
                    continue
                literal = model.NewBoolVar(f"x{k}_{a}_{b}")
                arcs.append((a, b, literal))
                length_terms.append(round(legs[a, b] * scale) * literal)
                limit_terms.append(math.ceil(legs[a, b] * scale) * literal)
                time_terms.append(round(legs[a, b] * scale / speeds[k]) * literal)
                flight[k][a, b] = round(legs[a, b] * scale / speeds[k])
        home = model.NewBoolVar(f"home{k}")
        arcs.append((0, 0, home))
        for j in range(m):
            skip = model.NewBoolVar(f"skip{k}_{j}")
            arcs.append((j + 1, j + 1, skip))
            visits[k][j] = skip.Not()
            model.AddImplication(home, skip)
        model.AddCircuit(arcs)
        circuits.append(arcs)
        chosen_arcs.append([(a, b, lit) for a, b, lit in arcs if a != b])
        length = sum(length_terms)
        service = sum(round(services[j] * scale) * visits[k][j] for j in range(m))
        lengths.append(length)
        times.append(sum(time_terms) + service)
        if data.ranges is not None:
            model.Add(sum(limit_terms) <= math.floor(float(data.ranges[k]) * scale))
        if data.time_limits is not None:
            ceil_time = sum(math.ceil(legs[a, b] * scale / speeds[k]) * lit for a, b, lit in arcs if a != b)
            ceil_service = sum(math.ceil(services[j] * scale) * visits[k][j] for j in range(m))
            model.Add(ceil_time + ceil_service <= math.floor(float(data.time_limits[k]) * scale))
        slack += 0.5 * (m + 1) * max(1.0, 1.0 / speeds[k])
    for j in range(m):
        if data.objective == "prize":
            model.AddAtMostOne(visits[k][j] for k in range(n))
        else:
            model.AddExactlyOne(visits[k][j] for k in range(n))
    _break_symmetry(data, model, visits)
    total = sum(lengths)
    prize_scale = 1.0
    if data.objective == "prize":
        assert data.prizes is not None
        prizes = np.asarray(data.prizes, float)
        # integral prizes (the domain benchmark's 1-10) are exact; others are scaled and rounded
        integral = bool(np.all(prizes == np.rint(prizes)) and prizes.max(initial=0.0) < 2 ** 40)
        prize_scale = 1.0 if integral else RESOLUTION / max(float(prizes.max(initial=0.0)), 1e-300)
        first = -sum(int(round(prizes[j] * prize_scale)) * visits[k][j] for k in range(n) for j in range(m))
    elif data.objective == "total":
        first = total
    else:
        first = model.NewIntVar(0, 10 ** 15, "makespan")
        for t in times:
            model.Add(first >= t)
        # the longest tour is at least the mean one (as in the MILPs): valid for any legs, and it lifts
        # CP-SAT's linear relaxation, which the per-tour maxima alone leave weak
        model.Add(n * first >= sum(times))
        if proven is not None:  # the bounds found above, in the model's units, less more than rounding can take off
            model.Add(first >= max(0, math.floor(proven * scale - slack - m - 1)))
    model.Minimize(first)
    used = _hint_split(data, model, circuits)
    if data.objective == "makespan" and used is not None:  # the start's makespan in the model's units
        service_units = [round(services[j] * scale) for j in range(m)]
        model.AddHint(first, max(sum(int(flight[k][a, b]) + (service_units[b - 1] if b else 0) for a, b in arcs)
                                 for k, arcs in enumerate(used)))
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = WORKERS
    if time_limit_s is not None:
        solver.parameters.max_time_in_seconds = max(1e-3, float(time_limit_s) - (time.perf_counter() - start))
    status = solver.Solve(model)
    if status == cp_model.INFEASIBLE:
        return RoutingCpsatResult("infeasible", None, math.nan, math.nan, math.nan,
                                  "CP-SAT: no tours within the limits (rounded up)")
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        stopped = "time_limit" if time_limit_s is not None else "error"
        return RoutingCpsatResult(stopped, None, math.nan, math.nan if proven is None else proven,
                                  math.nan, f"CP-SAT {solver.StatusName(status)}{bound_note}")
    optimal = status == cp_model.OPTIMAL
    # a true bound: the scaled bound less what rounding the used arcs can have taken off
    if data.objective == "prize":  # an upper bound on the collected prize, at most every prize
        bound = min(-solver.BestObjectiveBound() / prize_scale, float(np.sum(data.prizes)))
    else:
        bound = max(0.0, (solver.BestObjectiveBound() - slack) / scale)
        if not optimal and proven is not None:
            bound = max(bound, proven)
    tours = [_tour(solver, arcs, m) for arcs in chosen_arcs]
    tie_note = ""
    if data.objective != "total" and optimal:
        model.Add(first <= round(solver.ObjectiveValue()))
        model.Minimize(total)
        model.ClearHints()
        for arcs in chosen_arcs:  # the first phase's optimum starts the tie-break
            for _, _, literal in arcs:
                model.AddHint(literal, solver.BooleanValue(literal))
        remaining = None if time_limit_s is None else max(1e-3, time_limit_s - (time.perf_counter() - start))
        if remaining is not None:
            solver.parameters.max_time_in_seconds = remaining
        status = solver.Solve(model)
        # the cost is optimal (the first phase) whatever the tie-break settles; a tie-break short of
        # optimal leaves a total that may not be the least at that cost, which the message says
        if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
            tours = [_tour(solver, arcs, m) for arcs in chosen_arcs]
        if status != cp_model.OPTIMAL:
            tie_note = (f"; the tie-break by the total stopped {solver.StatusName(status)} in the time left: the cost "
                        "is optimal, the total may not be the least at it")
    entries = encode(tours, m)
    checked = check_tours(data, entries)
    exact_to = (slack / max(1.0, abs(checked.cost) * scale) if data.objective != "prize"
                else 0.0 if prize_scale == 1.0 else 0.5 * m / max(1.0, abs(checked.cost) * prize_scale))
    message = (f"CP-SAT {solver.StatusName(status)}, bound {bound:.10g} (rounding {exact_to:.1e}){bound_note}; "
               f"{time.perf_counter() - start:.3f} s{tie_note}")
    return RoutingCpsatResult("optimal" if optimal else "time_limit", entries, checked.cost, bound, exact_to, message)


def _bounds(data: RoutingData, time_limit_s: float | None) -> list[Any]:
    """Those of the arc LP bound (total, makespan) and the farthest-tasks bound (makespan) that apply
    and were reached, in at most ``LP_SHARE`` of the time limit together."""
    from allocbench.solvers.exact.routing_lp import tour_lp_bound
    from allocbench.solvers.exact.routing_subset import subset_bound
    start = time.perf_counter()
    share = None if time_limit_s is None else LP_SHARE * time_limit_s
    relaxation = tour_lp_bound(data, share)
    left = None if share is None else share - (time.perf_counter() - start)
    subset = subset_bound(data, left, functools.partial(solve_routing_cpsat, bounds=False))
    return [b for b in (relaxation, subset) if b is not None]


def _hint_split(data: RoutingData, model: Any, circuits: list[list[tuple[int, int, Any]]]
                ) -> list[list[tuple[int, int]]] | None:
    """Start the search from the nearest-neighbour giant tour, split optimally (total, makespan, where
    that keeps every limit) or by the prize decoder (prize), and answer each UAV's arcs in it (None: no
    start). Without a start CP-SAT finds no solution at 10 x 60 makespan within 20 s, nor on the
    domain benchmark's 10 x 60 prize instance within 30 s."""
    from allocbench.families.routing_tours import decode
    from allocbench.solvers.heuristics.routing_split import nearest_order, prize_split, split
    n, m = data.n_uavs, data.n_tasks
    order = nearest_order(data)
    entries = prize_split(data, order) if data.objective == "prize" else split(data, order)
    if entries is None:
        return None
    tours, _ = decode(entries, n, m)
    flown = []
    for tour, arcs in zip(tours, circuits):
        nodes = [0] + [j + 1 for j in tour] + [0]
        legs = list(zip(nodes[:-1], nodes[1:])) if tour else []
        used = set(legs) | {(j + 1, j + 1) for j in set(range(m)) - set(tour)} | (set() if tour else {(0, 0)})
        for a, b, literal in arcs:
            model.AddHint(literal, (a, b) in used)
        flown.append(legs)
    return flown


def _break_symmetry(data: RoutingData, model, visits) -> None:
    """UAVs that are interchangeable (same base point, speed and limits) may be ordered by the
    lowest task each flies: then task j is flown by one of the first j + 1 of them. Valid for every
    objective, since swapping two such UAVs' tours changes nothing."""
    def profile(k: int) -> tuple:
        return (tuple(data.legs[k]), None if data.speeds is None else float(data.speeds[k]),
                None if data.ranges is None else float(data.ranges[k]),
                None if data.time_limits is None else float(data.time_limits[k]))
    groups: dict[tuple, list[int]] = {}
    for k in range(data.n_uavs):
        groups.setdefault(profile(k), []).append(k)
    for members in groups.values():
        for rank, k in enumerate(members):
            for j in range(min(rank, data.n_tasks)):
                model.Add(visits[k][j] == 0)


def _tour(solver, arcs: list[tuple[int, int, object]], m: int) -> list[int]:
    """A UAV's tasks in flying order, read from its chosen arcs (node 0 its base)."""
    successor = {a: b for a, b, literal in arcs if solver.BooleanValue(literal)}
    tour, node = [], successor.get(0, 0)
    while node != 0 and len(tour) <= m:
        tour.append(node - 1)
        node = successor[node]
    return tour
