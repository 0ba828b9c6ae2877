"""The routing engines as the registry's exact solvers see them: the MTZ MILP through cvxpy/HiGHS and
through OR-Tools/SCIP (:mod:`.routing_milp`) and CP-SAT's circuits (:mod:`.routing_cpsat`), each answer a SolveResult
whose tours the harness re-checks and whose bound is the engine's claim."""

from __future__ import annotations

import math

import numpy as np

from allocbench.core.problem import Problem, as_assignment
from allocbench.core.result import SolveResult


def _answer(problem: Problem, status: str, entries: tuple[int, ...] | None, bound: float, message: str) -> SolveResult:
    if entries is None:
        return SolveResult(assignment=(None,) * problem.length, cost=math.inf, status=status, message=message,
                           lower_bound=bound, family=problem.family)
    return SolveResult(assignment=as_assignment(np.asarray(entries, dtype=np.int64)), cost=math.nan, status=status,
                       message=message, lower_bound=bound, family=problem.family)


def routing_cvxpy(problem: Problem) -> SolveResult:
    """The routing MILP (MTZ positions, limits linear in the arcs) through cvxpy and HiGHS at zero gap."""
    from allocbench.solvers.exact.routing_milp import solve_routing_milp
    claim = solve_routing_milp(problem.extra, problem.time_limit_s)
    return _answer(problem, claim.status, claim.entries, claim.bound, claim.message)


def routing_scip(problem: Problem) -> SolveResult:
    """The same MTZ MILP through OR-Tools' linear solver, solved by SCIP at zero gap."""
    from allocbench.solvers.exact.routing_milp import solve_routing_scip
    claim = solve_routing_scip(problem.extra, problem.time_limit_s)
    return _answer(problem, claim.status, claim.entries, claim.bound, claim.message)


def routing_cpsat(problem: Problem) -> SolveResult:
    """CP-SAT with one circuit constraint per UAV on legs scaled to integers."""
    from allocbench.solvers.exact.routing_cpsat import solve_routing_cpsat
    claim = solve_routing_cpsat(problem.extra, problem.time_limit_s)
    return _answer(problem, claim.status, claim.entries, claim.bound, claim.message)
