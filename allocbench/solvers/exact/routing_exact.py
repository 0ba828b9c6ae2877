"""The routing engines as the registry's exact solvers see them: the MTZ MILP through cvxpy/HiGHS and
through OR-Tools/SCIP (:mod:`.routing_milp`) and CP-SAT's circuits (:mod:`.routing_cpsat`), each answer a SolveResult
whose tours the harness re-checks and whose bound is the engine's claim. Each refuses, before building
anything, a model of more than ``MAX_ARCS`` arc variables (``n_uavs x (n_tasks + 1)^2``)."""

from __future__ import annotations

import math

import numpy as np

from allocbench.core.problem import Problem, as_assignment
from allocbench.core.result import SolveResult
from allocbench.families.routing_tours import RoutingData

# Every engine builds one variable per UAV and flyable arc in Python: 15 x 90 (124,215 arcs) takes
# a few seconds to build; 5 x 2000, which `run`'s pair limit admits, would be 20 million.
MAX_ARCS = 250_000


def arc_count(data: RoutingData) -> int:
    """The arc variables of a routing model: one per UAV and ordered pair of its base and the tasks."""
    return data.n_uavs * (data.n_tasks + 1) ** 2


def _too_large(problem: Problem, engine: str) -> SolveResult | None:
    arcs = arc_count(problem.extra)
    if arcs <= MAX_ARCS:
        return None
    return _answer(problem, "error", None, math.nan,
                   f"{engine}: {problem.extra.n_uavs} UAVs x {problem.extra.n_tasks} tasks is {arcs:,} arc variables, "
                   f"past the routing engines' limit of {MAX_ARCS:,}; the heuristics solve it")


def _answer(problem: Problem, status: str, entries: tuple[int, ...] | None, bound: float, message: str) -> SolveResult:
    if entries is None:
        return SolveResult(assignment=(None,) * problem.length, cost=math.inf, status=status, message=message,
                           lower_bound=bound, family=problem.family)
    return SolveResult(assignment=as_assignment(np.asarray(entries, dtype=np.int64)), cost=math.nan, status=status,
                       message=message, lower_bound=bound, family=problem.family)


def routing_cvxpy(problem: Problem) -> SolveResult:
    """The routing MILP (MTZ positions, limits linear in the arcs) through cvxpy and HiGHS at zero gap."""
    if (refused := _too_large(problem, "cvxpy/HiGHS")) is not None:
        return refused
    from allocbench.solvers.exact.routing_milp import solve_routing_milp
    claim = solve_routing_milp(problem.extra, problem.time_limit_s)
    return _answer(problem, claim.status, claim.entries, claim.bound, claim.message)


def routing_scip(problem: Problem) -> SolveResult:
    """The same MTZ MILP through OR-Tools' linear solver, solved by SCIP at zero gap."""
    if (refused := _too_large(problem, "OR-Tools/SCIP")) is not None:
        return refused
    from allocbench.solvers.exact.routing_milp import solve_routing_scip
    claim = solve_routing_scip(problem.extra, problem.time_limit_s)
    return _answer(problem, claim.status, claim.entries, claim.bound, claim.message)


def routing_cpsat(problem: Problem) -> SolveResult:
    """CP-SAT with one circuit constraint per UAV on legs scaled to integers."""
    if (refused := _too_large(problem, "CP-SAT")) is not None:
        return refused
    from allocbench.solvers.exact.routing_cpsat import solve_routing_cpsat
    claim = solve_routing_cpsat(problem.extra, problem.time_limit_s)
    return _answer(problem, claim.status, claim.entries, claim.bound, claim.message)
