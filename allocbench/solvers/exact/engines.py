"""Exact solvers: scipy's LSA, OR-Tools' LSA, and the MILP engines (cvxpy/HiGHS, OR-Tools/SCIP,
CP-SAT), each engine dispatching to the formulation of the problem's family.

Each returns the solver's own claim (``status="optimal"``); whether the optimum is *proven* is
decided afterwards by the family's certificate (:mod:`allocbench.certify.certificate` for lap), which
trusts none of them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem as AssignmentProblem
from allocbench.core.problem import private_copy
from allocbench.core.result import SolveResult
from allocbench.solvers.base import register
from allocbench.solvers.exact.bottleneck import bottleneck_milp
from allocbench.solvers.exact.gap_exact import gap_cpsat, gap_cvxpy, gap_ortools
from allocbench.solvers.exact.lap_milp import _assignment_from_pairs, _failure, _result, lap_cvxpy, lap_ortools
from allocbench.solvers.exact.milp_tools import MILP_MAX_PAIRS
from allocbench.solvers.exact.routing_exact import routing_cpsat, routing_cvxpy, routing_scip

# each engine's formulation per family: a family brings its own, no engine tests a family's name
FORMULATIONS: dict[str, dict[str, Callable[[AssignmentProblem], SolveResult]]] = {
    "cvxpy": {"lap": lap_cvxpy, "gap": gap_cvxpy, "bottleneck": lambda problem: bottleneck_milp(problem, "cvxpy"),
              "routing": routing_cvxpy, "routing-prize": routing_cvxpy},
    "ortools": {"lap": lap_ortools, "gap": gap_ortools,
                "bottleneck": lambda problem: bottleneck_milp(problem, "ortools"), "routing": routing_scip,
                "routing-prize": routing_scip},
    "cpsat": {"gap": gap_cpsat, "routing": routing_cpsat, "routing-prize": routing_cpsat},
}


@register("lsa", "exact", "scipy.optimize.linear_sum_assignment (shortest augmenting path, Crouse 2016)")
def lsa(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """Solve with scipy's rectangular LSAP solver; inf entries are forbidden pairs."""
    from scipy.optimize import linear_sum_assignment
    try:
        # scipy copies a read-only matrix (which problem.costs is) with numpy's allocator, and at
        # n = 5000 that fresh 200 MB copy can stall on huge pages; a mapped copy does not
        rows, cols = linear_sum_assignment(private_copy(problem.costs))
    except ValueError as exc:
        return _failure(problem, "infeasible", str(exc))
    return _result(problem, _assignment_from_pairs(problem.n_uavs, rows, cols), "optimal")


def integer_scale(costs: NDArray[np.float64], size: int) -> tuple[float, float]:
    """(shift, scale) so that round((c - shift) * scale) fits OR-Tools' int64 cost arithmetic.

    OR-Tools' cost-scaling auction multiplies costs by about (size + 1) and bounds price changes
    by a further factor; with (max - min) * scale * (size + 1) at 2**52 it warns that overflow is
    not ruled out at n = 1000, at 2**47 it does not. The scale is a power of two, so scaling
    itself is exact in float64; the resolution is (max - min) * (size + 1) / 2**47.
    """
    finite = costs[np.isfinite(costs)]
    shift = float(finite.min())
    span = float(finite.max()) - shift
    span = span if span > 0 else 1.0  # all costs equal: any scale is exact
    scale = 2.0 ** math.floor(math.log2(2.0 ** 47 / (span * (size + 1))))
    return shift, scale


@register("ortools-lsa", "exact",
          "OR-Tools SimpleLinearSumAssignment on costs scaled to integers, re-scored in float64")
def ortools_lsa(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """OR-Tools' assignment solver. Costs are shifted, scaled by a power of two and rounded; the
    returned assignment is re-scored in float64 and only the certificate can call it optimal."""
    try:
        from ortools.graph.python import linear_sum_assignment
    except ImportError as exc:  # pragma: no cover - ortools is a core dependency
        return _failure(problem, "unavailable", f"ortools is not installed: {exc}")
    costs = problem.costs
    n_uavs, n_tasks = costs.shape
    size = max(n_uavs, n_tasks)
    shift, scale = integer_scale(costs, size)
    solver = linear_sum_assignment.SimpleLinearSumAssignment()
    rows, cols = np.nonzero(np.isfinite(costs))
    scaled = np.rint((costs[rows, cols] - shift) * scale).astype(np.int64)
    # Pad to a square problem: dummy rows or columns cost 0 and mean "left without a partner".
    dummy_r, dummy_c = np.meshgrid(np.arange(n_uavs, size), np.arange(n_tasks), indexing="ij")
    extra_r, extra_c = np.meshgrid(np.arange(size), np.arange(n_tasks, size), indexing="ij")
    all_r = np.concatenate([rows, dummy_r.ravel(), extra_r.ravel()])
    all_c = np.concatenate([cols, dummy_c.ravel(), extra_c.ravel()])
    all_w = np.concatenate([scaled, np.zeros(dummy_r.size + extra_r.size, dtype=np.int64)])
    solver.add_arcs_with_cost(all_r, all_c, all_w)
    status = solver.solve()
    if status == solver.INFEASIBLE:
        return _failure(problem, "infeasible", "OR-Tools: no complete assignment exists")
    if status != solver.OPTIMAL:
        return _failure(problem, "error", f"OR-Tools LSA status {status}")
    mates = np.array([solver.right_mate(i) for i in range(n_uavs)])
    real = np.flatnonzero(mates < n_tasks)
    assignment = _assignment_from_pairs(n_uavs, real, mates[real])
    return _result(problem, assignment, "optimal",
                   f"integer costs round((c - {shift:.6g}) * 2^{int(math.log2(scale))})")


@register("milp-cvxpy", "exact", "boolean MILP through cvxpy, solved by HiGHS (zero gap for gap and routing)",
          max_pairs_in_run=MILP_MAX_PAIRS, families=("lap", "gap", "bottleneck", "routing", "routing-prize"))
def milp_cvxpy(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """The assignment MILP in cvxpy, solved by HiGHS (a formulation cross-check); for gap the GAP
    MILP, for bottleneck the min-max MILP then the least total at that value, for routing the MTZ
    tour MILP (:mod:`allocbench.solvers.exact.routing_milp`)."""
    try:
        import cvxpy  # noqa: F401 - only whether it is there: a missing cvxpy is an outcome
    except ImportError as exc:  # pragma: no cover
        return _failure(problem, "unavailable", f"cvxpy is not installed: {exc}")
    return FORMULATIONS["cvxpy"][problem.family](problem)


@register("milp-ortools", "exact", "boolean MILP through OR-Tools' linear solver, solved by SCIP (zero gap for gap "
          "and routing)", max_pairs_in_run=MILP_MAX_PAIRS,
          families=("lap", "gap", "bottleneck", "routing", "routing-prize"))
def milp_ortools(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """The assignment MILP in OR-Tools with SCIP: a different modelling layer *and* a different
    MIP engine from ``milp-cvxpy`` (HiGHS), so the two cross-check each other (CP-SAT cannot
    prove n = 100 within 30 s on two workers). gap and bottleneck as in ``milp-cvxpy``."""
    return FORMULATIONS["ortools"][problem.family](problem)


@register("cpsat", "exact", "OR-Tools CP-SAT: the GAP (exact on integral data), routing by one circuit per UAV",
          max_pairs_in_run=MILP_MAX_PAIRS, families=("gap", "routing", "routing-prize"))
def cpsat(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """CP-SAT on the GAP (:func:`allocbench.solvers.exact.gap_exact.gap_cpsat`) or on routing
    (:mod:`allocbench.solvers.exact.routing_cpsat`: integer legs, optimal to their rounding)."""
    return FORMULATIONS["cpsat"][problem.family](problem)
