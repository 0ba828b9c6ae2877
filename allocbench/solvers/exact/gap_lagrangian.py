"""gap-lagrange: the GAP proved with its Lagrangian bound, reduced-cost fixing and a zero-gap MILP.

Relaxing the assignment rows (each task on exactly one UAV) with multipliers u_j leaves one 0-1
knapsack per UAV (Ross and Soland, Math. Programming 8, 1975; Fisher, Jaikumar and Van Wassenhove,
Management Science 32(9), 1986):

    L(u) = sum_j u_j - sum_i max { sum_j (u_j - c_ij) x_ij : sum_j w_ij x_ij <= B_i, x_ij in {0, 1} }.

Every u gives a lower bound, and because the knapsacks lack the integrality property the best one
is at least the LP bound; starting from the LP's duals of the assignment rows makes that true of
the first iterate already. The steps:

1. the LP relaxation (scipy's HiGHS) for its assignment duals, the subgradient method's start;
2. subgradient steps (Polyak's step to the incumbent, Held, Wolfe and Crowder 1974), each
   knapsack solved exactly by dynamic programming over its integer capacity, each iterate's
   knapsack solutions repaired into an assignment (a Lagrangian heuristic), the best of them
   improved by shift and swap moves;
3. reduced-cost fixing: a pair (i, j) whose forced use lifts the bound to the incumbent's cost
   (with integral costs: above it less one) cannot be in a better solution and is removed; the
   incumbent's own pairs are kept;
4. the remaining MILP, solved by HiGHS (highspy) or CP-SAT at zero gap, started from the incumbent.

The bound this solver reports is recomputed from its multipliers by
:func:`allocbench.certify.family_evidence.knapsack_lagrangian_bound`, which shares no code with this module; an
incumbent at that bound (rounded up for integral costs) is proven without any MILP. Otherwise
``optimal`` is claimed only when the engine reports optimality at zero gap on the reduced model.
Knapsacks are exact only for integral weights and capacities; with fractional ones each is bounded
by its LP relaxation (Dantzig's bound), and the Lagrangian bound is the LP bound.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.certify.family_evidence import knapsack_lagrangian_bound
from allocbench.core.problem import Problem
from allocbench.core.result import SolveResult
from allocbench.families import usable_pairs
from allocbench.solvers.base import register

DP_MAX_CAPACITY = 10 ** 5  # a knapsack with a larger integer capacity is bounded by its LP relaxation
STALL = 20                 # subgradient iterations without a better bound before the step halves
SWAP_MOVES = 400           # improving swaps the incumbent's local search applies at most


@dataclass(frozen=True)
class Lagrangian:
    """The outcome of the subgradient method: the best multipliers and what they gave."""

    multipliers: NDArray[np.float64]
    value: float          # L(multipliers) as this module computed it (the certified one is recomputed)
    iterations: int
    incumbent: NDArray[np.int64] | None  # the best assignment found (UAV of each task), or None
    incumbent_cost: float


def _integral(values: NDArray[np.float64]) -> bool:
    finite = values[np.isfinite(values)]
    return bool(np.all(finite == np.rint(finite)))


def _knapsack(profits: NDArray[np.float64], weights: NDArray[np.int64], capacity: int
              ) -> tuple[float, NDArray[np.bool_], NDArray[np.float64]]:
    """Max-profit 0-1 knapsack by dynamic programming: (value, items taken, best value by capacity)."""
    best = np.zeros(capacity + 1)
    taken = np.zeros((len(profits), capacity + 1), dtype=bool)
    for k, (p, w) in enumerate(zip(profits, weights)):
        if w > capacity:
            continue
        candidate = best[:capacity + 1 - w] + p
        better = candidate > best[w:]
        taken[k, w:] = better
        best[w:] = np.where(better, candidate, best[w:])
    chosen = np.zeros(len(profits), dtype=bool)
    room = capacity
    for k in range(len(profits) - 1, -1, -1):
        if taken[k, room]:
            chosen[k] = True
            room -= int(weights[k])
    return float(best[capacity]), chosen, best


def _dantzig(profits: NDArray[np.float64], weights: NDArray[np.float64], capacity: float
             ) -> tuple[float, NDArray[np.bool_]]:
    """The LP-relaxed knapsack's value and the items taken whole (by profit per weight)."""
    order = np.argsort(-profits / np.maximum(weights, 1e-300), kind="stable")
    chosen = np.zeros(len(profits), dtype=bool)
    room, value = capacity, 0.0
    for k in order:
        if weights[k] <= room:
            chosen[k], room, value = True, room - weights[k], value + profits[k]
        else:
            value += profits[k] * room / weights[k]
            break
    return value, chosen


class _Relaxation:
    """The knapsacks of L(u) for one GAP (usable pairs only)."""

    def __init__(self, costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64]):
        self.usable = usable_pairs(costs, weights, capacities)
        self.costs = np.where(self.usable, costs, np.inf)
        self.weights = np.where(self.usable, weights, 0.0)
        self.capacities = capacities
        self.exact = (_integral(self.weights) and _integral(capacities)
                      and float(capacities.max(initial=0.0)) <= DP_MAX_CAPACITY)

    def evaluate(self, u: NDArray[np.float64], compiled: bool | None = None
                 ) -> tuple[float, NDArray[np.bool_], NDArray[np.float64]]:
        """(L(u), the knapsacks' choices as a UAV x task mask, each UAV's best profit by capacity
        (exact knapsacks only; rows padded past a UAV's capacity with its best)). ``compiled``:
        None uses the numba kernel where it is available, False the numpy path (same numbers)."""
        profit = u[None, :] - self.costs
        kernel = None if compiled is False or not self.exact else _compiled_knapsacks()
        if kernel is not None:
            values, chosen, tables = kernel(profit, self.weights.astype(np.int64),
                                            self.capacities.astype(np.int64))
            return float(u.sum() - float(np.sum(values))), chosen, tables
        chosen = np.zeros(self.costs.shape, dtype=bool)
        top = int(self.capacities.max(initial=0.0)) if self.exact else 0
        tables = np.zeros((self.costs.shape[0], top + 1))
        values = np.zeros(self.costs.shape[0])
        for i in range(self.costs.shape[0]):
            items = np.flatnonzero(profit[i] > 0)
            if self.exact:
                cap = int(self.capacities[i])
                values[i], taken, table = _knapsack(profit[i, items], self.weights[i, items].astype(np.int64), cap)
                tables[i, :cap + 1], tables[i, cap + 1:] = table, table[-1]
            else:
                values[i], taken = _dantzig(profit[i, items], self.weights[i, items], float(self.capacities[i]))
            chosen[i, items[taken]] = True
        return float(u.sum() - float(np.sum(values))), chosen, tables


def _compiled_knapsacks() -> Any:
    from allocbench.core.compiled import kernel
    return kernel("allocbench.solvers.exact.knapsack_kernel", "knapsacks")


def _repair(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
            chosen: NDArray[np.bool_]) -> NDArray[np.int64] | None:
    """An assignment from the knapsacks' choices: a task taken twice stays on its cheapest taker, a
    task taken by none goes (largest regret first) to the cheapest UAV with room, or where none has
    room to the UAV it overloads least; then tasks leave overloaded UAVs, each time the move with
    the least cost increase per unit of weight onto a UAV with room. None if overload remains."""
    n_uavs, n_tasks = costs.shape
    owner = np.where(chosen.any(axis=0), np.where(chosen, costs, np.inf).argmin(axis=0), -1)
    tasks = np.arange(n_tasks)
    placed = owner >= 0
    loads = np.bincount(owner[placed], weights=weights[owner[placed], tasks[placed]], minlength=n_uavs)
    free = np.flatnonzero(~placed)
    if free.size:
        ordered = np.sort(costs[:, free], axis=0)
        regret = (ordered[1] - ordered[0]) if n_uavs > 1 else np.zeros(free.size)
        for j in free[np.argsort(-np.where(np.isfinite(regret), regret, np.inf), kind="stable")]:
            fits = (loads + weights[:, j] <= capacities + 1e-9) & np.isfinite(costs[:, j])
            if fits.any():
                i = int(np.where(fits, costs[:, j], np.inf).argmin())
            else:
                i = int(np.where(np.isfinite(costs[:, j]), loads + weights[:, j] - capacities, np.inf).argmin())
            owner[j], loads[i] = i, loads[i] + weights[i, j]
    slack = 1e-9 * max(1.0, float(capacities.max()))
    for _ in range(n_tasks):
        over = loads - capacities
        i = int(over.argmax())
        if over[i] <= slack:
            return owner.astype(np.int64)
        mine = np.flatnonzero(owner == i)
        fits = (loads[:, None] + weights[:, mine] <= capacities[:, None] + slack) & np.isfinite(costs[:, mine])
        fits[i] = False
        rate = np.where(fits, (costs[:, mine] - costs[i, mine]) / np.maximum(weights[i, mine], 1e-300), np.inf)
        if not np.isfinite(rate).any():
            return None
        k, m = np.unravel_index(int(rate.argmin()), rate.shape)
        j = mine[m]
        loads[i] -= weights[i, j]
        loads[k] += weights[k, j]
        owner[j] = k
    return None


def _improve(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
             owner: NDArray[np.int64]) -> NDArray[np.int64]:
    """Best-improvement shift moves, then up to SWAP_MOVES best-improvement swaps (each followed by shifts)."""
    owner = owner.copy()
    n_uavs, n_tasks = costs.shape
    tasks = np.arange(n_tasks)
    loads = np.bincount(owner, weights=weights[owner, tasks], minlength=n_uavs)
    slack = 1e-9 * max(1.0, float(capacities.max()))

    def shifts() -> None:
        while True:
            fits = loads[:, None] + weights <= capacities[:, None] + slack
            delta = np.where(fits, costs - costs[owner, tasks], np.inf)
            i, j = np.unravel_index(int(delta.argmin()), delta.shape)
            if not delta[i, j] < -1e-9 * max(1.0, abs(costs[owner[j], j])):
                return
            loads[owner[j]] -= weights[owner[j], j]
            loads[i] += weights[i, j]
            owner[j] = i

    shifts()
    for _ in range(SWAP_MOVES):
        here_cost, here_weight = costs[owner, tasks], weights[owner, tasks]
        # task j moves to owner[k] and task k to owner[j]
        there_cost = costs[owner][:, tasks].T   # [j, k] = c[owner[k], j]
        there_weight = weights[owner][:, tasks].T
        delta = there_cost + there_cost.T - here_cost[:, None] - here_cost[None, :]
        load_j = loads[owner][:, None] - here_weight[:, None] + there_weight.T  # owner[j] takes k
        load_k = loads[owner][None, :] - here_weight[None, :] + there_weight   # owner[k] takes j
        ok = ((owner[:, None] != owner[None, :]) & (load_j <= capacities[owner][:, None] + slack)
              & (load_k <= capacities[owner][None, :] + slack))
        delta = np.where(ok, delta, np.inf)
        j, k = np.unravel_index(int(delta.argmin()), delta.shape)
        if not delta[j, k] < -1e-9 * max(1.0, abs(float(here_cost[j] + here_cost[k]))):
            break
        a, b = int(owner[j]), int(owner[k])
        loads[a] += weights[a, k] - weights[a, j]
        loads[b] += weights[b, j] - weights[b, k]
        owner[j], owner[k] = b, a
        shifts()
    return owner


def _cost(costs: NDArray[np.float64], owner: NDArray[np.int64]) -> float:
    return float(costs[owner, np.arange(len(owner))].sum())


def subgradient(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
                start: NDArray[np.float64], iterations: int, deadline: float = math.inf) -> Lagrangian:
    """Maximise L(u) from ``start`` by at most ``iterations`` subgradient steps (fewer if the bound
    meets the incumbent, the subgradient vanishes, the step shrinks below 1e-4 or ``deadline``, a
    ``time.perf_counter`` value, passes)."""
    relaxation = _Relaxation(costs, weights, capacities)
    integral = _integral(costs[relaxation.usable])
    u = np.asarray(start, dtype=float).copy()
    best_u, best_value = u.copy(), -math.inf
    incumbent, incumbent_cost = None, math.inf
    step, stall, done = 2.0, 0, 0
    for done in range(1, iterations + 1):
        value, chosen, _ = relaxation.evaluate(u)
        if not math.isfinite(best_value) or value > best_value + 1e-9 * max(1.0, abs(best_value)):
            best_u, best_value, stall = u.copy(), value, 0
        else:
            stall += 1
            if stall >= STALL:
                step, stall = step / 2, 0
        owner = _repair(relaxation.costs, relaxation.weights, capacities, chosen)
        if owner is not None and _cost(relaxation.costs, owner) < incumbent_cost:
            incumbent, incumbent_cost = owner, _cost(relaxation.costs, owner)
        # without an incumbent the step aims 0.1% above the best bound (the step's halving corrects it)
        target = incumbent_cost if math.isfinite(incumbent_cost) else best_value + max(1.0, abs(best_value)) * 1e-3
        closed = math.isfinite(incumbent_cost) and incumbent_cost - best_value < (
            1.0 - 1e-6 if integral else 1e-9 * max(1.0, abs(incumbent_cost)))
        subgrad = 1.0 - chosen.sum(axis=0)
        norm = float(subgrad @ subgrad)
        if closed or norm == 0.0 or step < 1e-4 or time.perf_counter() > deadline:
            break
        u = u + step * max(target - value, 1e-9 * max(1.0, abs(target))) / norm * subgrad
    if incumbent is not None:
        incumbent = _improve(relaxation.costs, relaxation.weights, capacities, incumbent)
        incumbent_cost = _cost(relaxation.costs, incumbent)
    return Lagrangian(best_u, best_value, done, incumbent, incumbent_cost)


def lp_assignment_duals(costs: NDArray[np.float64], weights: NDArray[np.float64],
                        capacities: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """The duals of the assignment rows in the LP relaxation, and its value (HiGHS through scipy;
    zeros and -inf if it is not solved)."""
    from scipy.optimize import linprog
    from scipy.sparse import csr_matrix
    rows, cols = np.nonzero(usable_pairs(costs, weights, capacities))
    k, (n_uavs, n_tasks) = len(rows), costs.shape
    by_task = csr_matrix((np.ones(k), (cols, np.arange(k))), shape=(n_tasks, k))
    by_uav = csr_matrix((weights[rows, cols], (rows, np.arange(k))), shape=(n_uavs, k))
    result = linprog(costs[rows, cols], A_ub=by_uav, b_ub=capacities, A_eq=by_task, b_eq=np.ones(n_tasks),
                     bounds=(0, 1), method="highs")
    if result.status != 0 or result.eqlin is None:
        return np.zeros(n_tasks), -math.inf
    return np.asarray(result.eqlin.marginals, dtype=float), float(result.fun)


def fixed_pairs(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
                multipliers: NDArray[np.float64], cutoff: float) -> NDArray[np.bool_]:
    """The usable pairs that no solution cheaper than ``cutoff`` can use: forcing x_ij = 1 gives
    L(u) + K_i - p_ij - K_i(B_i - w_ij) >= cutoff, where K_i(b) is UAV i's best knapsack at
    capacity b (an upper bound on its knapsack with j forced in). Exact knapsacks only."""
    relaxation = _Relaxation(costs, weights, capacities)
    out = np.zeros(costs.shape, dtype=bool)
    if not relaxation.exact:
        return out
    value, _, tables = relaxation.evaluate(multipliers)
    profit = multipliers[None, :] - relaxation.costs
    for i, table in enumerate(tables):
        js = np.flatnonzero(relaxation.usable[i])
        room = (capacities[i] - relaxation.weights[i, js]).astype(np.int64)
        forced = value + table[int(capacities[i])] - profit[i, js] - table[room]
        out[i, js] = forced >= cutoff
    return out


def _highs(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
           keep: NDArray[np.bool_], start: NDArray[np.int64] | None, time_limit: float | None
           ) -> tuple[NDArray[np.int64] | None, bool, float, str]:
    """The MILP on the kept pairs by HiGHS at zero gap: (assignment or None, optimal, dual bound, status)."""
    import highspy
    rows, cols = np.nonzero(keep)
    n_uavs, n_tasks = costs.shape
    k = len(rows)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = k, n_tasks + n_uavs
    lp.col_cost_ = costs[rows, cols].astype(float)
    lp.col_lower_, lp.col_upper_ = np.zeros(k), np.ones(k)
    lp.row_lower_ = np.concatenate([np.ones(n_tasks), np.full(n_uavs, -highspy.kHighsInf)])
    lp.row_upper_ = np.concatenate([np.ones(n_tasks), capacities.astype(float)])
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.arange(0, 2 * k + 1, 2, dtype=np.int32)
    lp.a_matrix_.index_ = np.column_stack([cols, n_tasks + rows]).ravel().astype(np.int32)
    lp.a_matrix_.value_ = np.column_stack([np.ones(k), weights[rows, cols]]).ravel().astype(float)
    lp.integrality_ = [highspy.HighsVarType.kInteger] * k
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("mip_abs_gap", 0.0)
    h.setOptionValue("random_seed", 0)
    if time_limit is not None:
        h.setOptionValue("time_limit", max(float(time_limit), 0.01))
    h.passModel(lp)
    if start is not None:
        solution = highspy.HighsSolution()
        solution.col_value = (start[cols] == rows).astype(float)
        solution.value_valid = True
        h.setSolution(solution)
    h.run()
    status = h.getModelStatus()
    info = h.getInfo()
    bound = float(info.mip_dual_bound)
    name = h.modelStatusToString(status)
    if status == highspy.HighsModelStatus.kInfeasible:
        return None, True, math.inf, name
    values = np.asarray(h.getSolution().col_value) if info.primal_solution_status else None
    if values is None or len(values) != k:
        return None, False, bound, name
    owner = np.full(n_tasks, -1, dtype=np.int64)
    picked = values > 0.5
    owner[cols[picked]] = rows[picked]
    optimal = status == highspy.HighsModelStatus.kOptimal and not float(info.mip_gap) > 1e-12
    return (owner if (owner >= 0).all() else None), optimal, bound, name


def _cpsat(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
           keep: NDArray[np.bool_], start: NDArray[np.int64] | None, time_limit: float | None
           ) -> tuple[NDArray[np.int64] | None, bool, float, str]:
    """The MILP on the kept pairs by CP-SAT (integral data only), hinted with the incumbent."""
    from ortools.sat.python import cp_model
    rows, cols = np.nonzero(keep)
    n_uavs, n_tasks = costs.shape
    model = cp_model.CpModel()
    xs = [model.new_bool_var(f"x{k}") for k in range(len(rows))]
    for j in range(n_tasks):
        model.add_exactly_one(xs[k] for k in np.flatnonzero(cols == j))
    for i in range(n_uavs):
        members = np.flatnonzero(rows == i)
        if members.size:
            model.add(sum(int(weights[i, cols[k]]) * xs[k] for k in members) <= int(capacities[i]))
    model.minimize(sum(int(costs[rows[k], cols[k]]) * xs[k] for k in range(len(rows))))
    if start is not None:
        for k, var in enumerate(xs):
            model.add_hint(var, int(start[cols[k]] == rows[k]))
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 2
    solver.parameters.random_seed = 0
    solver.parameters.relative_gap_limit = 0.0
    solver.parameters.absolute_gap_limit = 0.0
    if time_limit is not None:
        solver.parameters.max_time_in_seconds = max(float(time_limit), 0.01)
    status = solver.solve(model)
    name = solver.status_name(status)
    if status == cp_model.INFEASIBLE:
        return None, True, math.inf, name
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return None, False, -math.inf, name
    owner = np.full(n_tasks, -1, dtype=np.int64)
    for k, var in enumerate(xs):
        if solver.value(var):
            owner[cols[k]] = rows[k]
    return owner, status == cp_model.OPTIMAL, float(solver.best_objective_bound), name


ENGINES = {"highs": _highs, "cpsat": _cpsat}


def check_iterations(params: dict[str, Any]) -> None:
    """ValueError unless ``iterations`` is at least 1."""
    if int(params.get("iterations", 300)) < 1:
        raise ValueError(f"gap-lagrange: iterations must be at least 1, got {params['iterations']}")


@register("gap-lagrange", "exact",
          "GAP: Lagrangian bound (knapsack subproblems, certified), reduced-cost fixing, then a zero-gap MILP "
          "(HiGHS or CP-SAT) from the best Lagrangian-heuristic solution",
          params={"iterations": 300, "engine": "highs"}, choices={"engine": tuple(ENGINES)}, families=("gap",),
          compiled=True, check=check_iterations)
def gap_lagrange(problem: Problem, rng: np.random.Generator) -> SolveResult:
    """Prove a GAP optimum by its Lagrangian bound where it closes the gap, else by a reduced MILP."""
    start = time.perf_counter()
    limit = problem.time_limit_s
    deadline = start + (0.5 * limit if limit is not None else math.inf)
    costs, weights, capacities = problem.costs, problem.weights, problem.capacities
    iterations, engine = int(problem.params.get("iterations", 300)), str(problem.params.get("engine", "highs"))
    n_tasks = problem.n_tasks
    none: tuple[int | None, ...] = (None,) * n_tasks
    usable = usable_pairs(costs, weights, capacities)
    if not usable.any(axis=0).all():
        return SolveResult(none, math.inf, "infeasible", message="a task has no UAV within its capacity", family="gap")
    integral = _integral(costs[usable])
    duals, lp_value = lp_assignment_duals(costs, weights, capacities)
    if not math.isfinite(lp_value):
        return SolveResult(none, math.inf, "infeasible", message="the LP relaxation is infeasible", family="gap")
    relaxed = subgradient(costs, weights, capacities, duals, iterations, deadline)
    bound = knapsack_lagrangian_bound(costs, weights, capacities, relaxed.multipliers)
    proven_floor = math.ceil(bound - 1e-6) if integral else bound
    steps = (f"LP {lp_value:.10g}; Lagrangian bound {bound:.10g} certified from the multipliers after "
             f"{relaxed.iterations} subgradient steps")
    incumbent, cost = relaxed.incumbent, relaxed.incumbent_cost
    if incumbent is not None and cost <= proven_floor + (0 if integral else 1e-9 * max(1.0, abs(bound))):
        return SolveResult(tuple(int(i) for i in incumbent), math.nan, "optimal", lower_bound=bound, family="gap",
                           multipliers=tuple(relaxed.multipliers.tolist()),
                           message=f"{steps}; the incumbent {cost:.10g} meets it: proven without a MILP "
                                   f"({time.perf_counter() - start:.3f} s)")
    cutoff = (cost - 1 + 1e-6 if integral else cost + 1e-9 * max(1.0, abs(cost))) if incumbent is not None else math.inf
    drop = fixed_pairs(costs, weights, capacities, relaxed.multipliers, cutoff) & usable
    if incumbent is not None:
        drop[incumbent, np.arange(n_tasks)] = False
    keep = usable & ~drop
    remaining = None if limit is None else limit - (time.perf_counter() - start)
    if engine == "cpsat" and not (integral and _integral(weights[usable]) and _integral(capacities)):
        return SolveResult(none, math.inf, "error", message="engine=cpsat needs integral costs, weights and "
                                                            "capacities", family="gap")
    owner, optimal, engine_bound, name = ENGINES[engine](costs, weights, capacities, keep, incumbent, remaining)
    if owner is not None and incumbent is not None and _cost(costs, incumbent) < _cost(costs, owner):
        owner = incumbent
    elif owner is None:
        owner = incumbent
    # the reduced model's bound holds for the whole problem only up to the cutoff of the fixing
    known = _cost(costs, owner) if owner is not None else math.inf
    best_bound = max(bound, min(engine_bound, known)) if optimal or math.isfinite(engine_bound) else bound
    if optimal and owner is not None:
        best_bound = known
    message = (f"{steps}; fixed {int(drop.sum())} of {int(usable.sum())} pairs; {engine} {name} on the rest, "
               f"bound {best_bound:.10g} ({time.perf_counter() - start:.3f} s)")
    if owner is None:
        status = "infeasible" if optimal else ("time_limit" if limit is not None else "error")
        return SolveResult(none, math.inf, status, message=message, lower_bound=best_bound, family="gap")
    # a MILP stopped by the clock may still have reached the certified bound
    status = "optimal" if optimal or known <= proven_floor + (0 if integral else 1e-9 * max(1.0, abs(bound))) \
        else "time_limit"
    return SolveResult(tuple(int(i) for i in owner), math.nan, status, message=message, lower_bound=best_bound,
                       family="gap", multipliers=tuple(relaxed.multipliers.tolist()))
