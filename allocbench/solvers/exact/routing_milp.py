"""The routing MILP (issue 25, work in progress) in cvxpy, solved by HiGHS at a zero gap.

For each UAV k a graph on its base (node 0) and the tasks (nodes 1..m), with binary arcs
``x[k][a, b]``, binary visits ``y[k][j]`` and a binary ``u[k]`` (UAV k flies):

    in-degree(j) = out-degree(j) = y[k][j],   out-degree(base) = in-degree(base) = u[k],  y[k] <= u[k],
    sum_k y[k][j] = 1 (total, makespan) or <= 1 (prize),
    p[k][j] >= p[k][i] + 1 - m (1 - x[k][i, j])   (Miller-Tucker-Zemlin positions, 0 <= p <= m),
    L_k = sum_ab d_ab x[k][a, b] <= ranges[k],    L_k / speeds[k] + services . y[k] <= time_limits[k].

An open tour is a closed one whose legs back to the base cost nothing (in length, time and objective).
MTZ is chosen for being correct for any legs (zero-length legs between coincident tasks included) and
small (O(n m^2) rows); its relaxation is weak, which limits the sizes it proves. The limits need no
resource variables: a tour's length and time are linear in its arcs. Objectives: ``total`` minimises
sum_k L_k; ``makespan`` minimises z >= L_k / speeds[k] + services . y[k], then the total at that z;
``prize`` maximises the collected prize, then minimises the total at that prize (two solves each, so
that ties are broken exactly rather than by a small weight).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from allocbench.families.routing_tours import RoutingData, check_tours, encode
from allocbench.solvers.exact.milp_tools import cvxpy_without_highs, solve_with_highs

TIE_RTOL = 1e-9  # the second solve keeps the first objective within this share of its optimum


@dataclass(frozen=True)
class RoutingMilpResult:
    """What the engine claims: a status, an encoded solution (or None), its objective value and
    the best bound on the first objective, in words."""

    status: str
    entries: tuple[int, ...] | None
    value: float
    bound: float
    message: str


def _uav_legs(data: RoutingData, k: int) -> np.ndarray:
    """UAV k's (m+1) x (m+1) legs: node 0 its base, node 1 + j task j; back to base free if open."""
    nodes = [k] + [data.n_uavs + j for j in range(data.n_tasks)]
    legs = data.legs[np.ix_(nodes, nodes)].astype(float)
    if data.open:
        legs[1:, 0] = 0.0
    np.fill_diagonal(legs, 0.0)
    return legs


def solve_routing_milp(data: RoutingData, time_limit_s: float | None = None) -> RoutingMilpResult:
    """The routing MILP through cvxpy and HiGHS (see the module docstring for the model)."""
    import cvxpy as cp
    missing = cvxpy_without_highs()
    if missing:
        return RoutingMilpResult("unavailable", None, math.nan, math.nan, missing)
    start = time.perf_counter()
    m, n = data.n_tasks, data.n_uavs
    legs = [_uav_legs(data, k) for k in range(n)]
    if not all(np.isfinite(d).all() for d in legs):
        return RoutingMilpResult("error", None, math.nan, math.nan, "a leg that cannot be flown: not modelled yet")
    xs = [cp.Variable((m + 1, m + 1), boolean=True) for _ in range(n)]
    ys = [cp.Variable(m, boolean=True) for _ in range(n)]
    us = cp.Variable(n, boolean=True)
    ps = [cp.Variable(m) for _ in range(n)]
    fields = data.filled()
    speeds, services = fields.speeds, fields.services
    constraints = []
    lengths, times = [], []
    for k in range(n):
        x, y, p = xs[k], ys[k], ps[k]
        constraints += [cp.diag(x) == 0, cp.sum(x[:, 1:], axis=0) == y, cp.sum(x[1:, :], axis=1) == y,
                        cp.sum(x[0, 1:]) == us[k], cp.sum(x[1:, 0]) == us[k], y <= us[k], p >= 0, p <= m]
        if m > 1:
            after = np.ones((m, 1)) @ cp.reshape(p, (1, m), order="C")   # [i, j] = p[j]
            before = cp.reshape(p, (m, 1), order="C") @ np.ones((1, m))  # [i, j] = p[i]
            constraints.append(after - before >= 1 - m * (1 - x[1:, 1:]))
        length = cp.sum(cp.multiply(legs[k], x))
        lengths.append(length)
        times.append(length / speeds[k] + services @ y)
        if data.ranges is not None:
            constraints.append(length <= float(data.ranges[k]))
        if data.time_limits is not None:
            constraints.append(times[-1] <= float(data.time_limits[k]))
    served = sum(ys)
    constraints.append(served <= 1 if data.objective == "prize" else served == 1)
    total = sum(lengths)
    if data.objective == "total":
        first, sense = total, "min"
    elif data.objective == "makespan":
        z = cp.Variable()
        # the longest tour is at least the mean one: valid for any legs, and it lifts the weak bound
        constraints += [z >= t for t in times] + [n * z >= sum(times)]
        first, sense = z, "min"
    else:
        assert data.prizes is not None
        first, sense = np.asarray(data.prizes, float) @ served, "max"
    goal = cp.Minimize(first) if sense == "min" else cp.Maximize(first)
    model = cp.Problem(goal, constraints)
    failed = solve_with_highs(model, time_limit_s, zero_gap=True)
    if failed:
        return RoutingMilpResult("error", None, math.nan, math.nan, failed)
    stats = model.solver_stats.extra_stats if model.solver_stats is not None else None
    bound = float(getattr(stats, "mip_dual_bound", math.nan)) if stats is not None else math.nan
    if sense == "max":  # cvxpy hands HiGHS the negated prize to minimise: its bound is on that
        bound = -bound
    if model.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return RoutingMilpResult("infeasible", None, math.nan, bound, "HiGHS: no tours within the limits")
    if xs[0].value is None:
        status = "time_limit" if time_limit_s is not None else "error"
        return RoutingMilpResult(status, None, math.nan, bound, f"HiGHS status {model.status}, no incumbent")
    optimal = model.status == cp.OPTIMAL
    # the incumbent's value recomputed from its rounded tours: HiGHS's own value is within its
    # feasibility tolerances (~1e-7) of it, and the tie-break must keep the incumbent feasible
    tours = [_tour(np.asarray(x.value)) for x in xs]
    incumbent = check_tours(data, encode(tours, m))
    value = incumbent.cost if incumbent.feasible else float(first.value)
    tie_note = ""
    if data.objective != "total" and optimal:
        # the tie-break: the least total among solutions as good in the first objective
        keep = first <= value + TIE_RTOL * max(1.0, abs(value)) if sense == "min" else \
            first >= value - TIE_RTOL * max(1.0, abs(value))
        second = cp.Problem(cp.Minimize(total), constraints + [keep])
        remaining = None if time_limit_s is None else max(1e-3, time_limit_s - (time.perf_counter() - start))
        failed = solve_with_highs(second, remaining, zero_gap=True)
        # the cost is optimal whatever the tie-break settles; one short of optimal is said in the message.
        # Its tours replace the first solve's only when they pass the independent check: an incumbent of a
        # tie-break stopped at the limit may miss a task within HiGHS's tolerances
        if not failed and xs[0].value is not None:
            tied = [_tour(np.asarray(x.value)) for x in xs]
            if check_tours(data, encode(tied, m)).feasible:
                tours = tied
            else:
                failed = failed or "its incumbent fails the check; the first solve's tours are kept"
        if failed or second.status != cp.OPTIMAL:
            tie_note = (f"; the tie-break by the total stopped ({failed or second.status}): the cost is optimal, the "
                        "total may not be the least at it")
    message = f"HiGHS {model.status}, bound {bound:.10g}; {time.perf_counter() - start:.3f} s{tie_note}"
    return RoutingMilpResult("optimal" if optimal else "time_limit", encode(tours, m), value, bound, message)


def _tour(x: np.ndarray) -> list[int]:
    """The tasks in flying order, following the chosen arcs from the base (node 0)."""
    chosen = x > 0.5
    tour: list[int] = []
    node = int(np.argmax(chosen[0])) if chosen[0].any() else 0
    while node != 0 and len(tour) <= len(x):
        tour.append(node - 1)
        node = int(np.argmax(chosen[node]))
    return tour


def solve_routing_scip(data: RoutingData, time_limit_s: float | None = None) -> RoutingMilpResult:
    """The same MTZ model in OR-Tools' linear solver, solved by SCIP at zero gap (every objective):
    a different modelling layer and MIP engine from the cvxpy/HiGHS path, so the two cross-check."""
    from ortools.linear_solver import pywraplp

    from allocbench.solvers.exact.milp_tools import native_stdout_silenced, scip_zero_gap, time_limit_ms
    solver = pywraplp.Solver.CreateSolver("SCIP")
    if solver is None:
        return RoutingMilpResult("unavailable", None, math.nan, math.nan, "OR-Tools has no SCIP backend")
    start = time.perf_counter()
    m, n = data.n_tasks, data.n_uavs
    legs = [_uav_legs(data, k) for k in range(n)]
    if not all(np.isfinite(d).all() for d in legs):
        return RoutingMilpResult("error", None, math.nan, math.nan, "a leg that cannot be flown: not modelled yet")
    fields = data.filled()
    speeds, services = fields.speeds, fields.services
    xs = [[[solver.BoolVar(f"x{k}_{a}_{b}") if a != b else None for b in range(m + 1)] for a in range(m + 1)]
          for k in range(n)]
    ys = [[solver.BoolVar(f"y{k}_{j}") for j in range(m)] for k in range(n)]
    us = [solver.BoolVar(f"u{k}") for k in range(n)]
    lengths, times = [], []
    for k in range(n):
        x, y = xs[k], ys[k]
        p = [solver.NumVar(0, m, f"p{k}_{j}") for j in range(m)]
        for j in range(m):
            solver.Add(solver.Sum([x[a][j + 1] for a in range(m + 1) if a != j + 1]) == y[j])
            solver.Add(solver.Sum([x[j + 1][b] for b in range(m + 1) if b != j + 1]) == y[j])
            solver.Add(y[j] <= us[k])
            for i in range(m):
                if i != j:
                    solver.Add(p[j] - p[i] >= 1 - m * (1 - x[i + 1][j + 1]))
        solver.Add(solver.Sum([x[0][b] for b in range(1, m + 1)]) == us[k])
        solver.Add(solver.Sum([x[a][0] for a in range(1, m + 1)]) == us[k])
        length = solver.Sum([float(legs[k][a, b]) * x[a][b] for a in range(m + 1) for b in range(m + 1) if a != b])
        lengths.append(length)
        times.append(length * (1.0 / float(speeds[k])) + solver.Sum([float(services[j]) * y[j] for j in range(m)]))
        if data.ranges is not None:
            solver.Add(length <= float(data.ranges[k]))
        if data.time_limits is not None:
            solver.Add(times[-1] <= float(data.time_limits[k]))
    for j in range(m):
        served = solver.Sum([ys[k][j] for k in range(n)])
        solver.Add(served <= 1 if data.objective == "prize" else served == 1)
    total = solver.Sum(lengths)
    sense = 1.0
    if data.objective == "prize":
        assert data.prizes is not None
        sense = -1.0  # SCIP minimises: the negated prize, and its bound negated back
        first = solver.Sum([-float(data.prizes[j]) * ys[k][j] for k in range(n) for j in range(m)])
    elif data.objective == "total":
        first = total
    else:
        first = solver.NumVar(0, solver.infinity(), "makespan")
        for t in times:
            solver.Add(first >= t)
        solver.Add(n * first >= solver.Sum(times))
    solver.Minimize(first)

    def run(limit: float | None) -> int:
        if limit is not None:
            solver.SetTimeLimit(time_limit_ms(limit))
        with native_stdout_silenced():
            return solver.Solve(scip_zero_gap())
    status = run(time_limit_s)
    if status == pywraplp.Solver.INFEASIBLE:
        return RoutingMilpResult("infeasible", None, math.nan, math.nan, "SCIP: no tours within the limits")
    if status not in (pywraplp.Solver.OPTIMAL, pywraplp.Solver.FEASIBLE):
        stopped = "time_limit" if time_limit_s is not None else "error"
        return RoutingMilpResult(stopped, None, math.nan, math.nan, f"SCIP status {status}, no incumbent")
    bound = sense * float(solver.Objective().BestBound())
    optimal = status == pywraplp.Solver.OPTIMAL

    def chosen(k: int) -> np.ndarray:
        return np.array([[0.0 if a == b else xs[k][a][b].solution_value() for b in range(m + 1)]
                         for a in range(m + 1)])
    tours = [_tour(chosen(k)) for k in range(n)]
    incumbent = check_tours(data, encode(tours, m))
    value = incumbent.cost if incumbent.feasible else sense * float(solver.Objective().Value())
    tie_note = ""
    if data.objective != "total" and optimal:
        solver.Add(first <= sense * value + TIE_RTOL * max(1.0, abs(value)))
        solver.Minimize(total)
        remaining = None if time_limit_s is None else max(1e-3, time_limit_s - (time.perf_counter() - start))
        status = run(remaining)
        # the cost is optimal whatever the tie-break settles; one short of optimal is said in the message
        if status in (pywraplp.Solver.OPTIMAL, pywraplp.Solver.FEASIBLE):
            tied = [_tour(chosen(k)) for k in range(n)]
            if check_tours(data, encode(tied, m)).feasible:  # else the first solve's tours stand (as for HiGHS)
                tours = tied
        if status != pywraplp.Solver.OPTIMAL:
            tie_note = ("; the tie-break by the total stopped in the time left: the cost is optimal, the total may "
                        "not be the least at it")
    message = (f"SCIP {'OPTIMAL' if optimal else 'FEASIBLE'}, bound {bound:.10g}; {time.perf_counter() - start:.3f} s"
               f"{tie_note}")
    return RoutingMilpResult("optimal" if optimal else "time_limit", encode(tours, m), value, bound, message)
