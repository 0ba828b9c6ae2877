"""Exact assignment solvers: scipy's LSA, OR-Tools' LSA, and MILP through cvxpy/HiGHS and OR-Tools/SCIP.

Each returns the solver's own claim (``status="optimal"``); whether the optimum is *proven* is
decided afterwards by :mod:`allocbench.certificate`, which trusts none of them.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from .base import AssignmentProblem, SolveResult, assignment_cost, register
from ..problem import private_copy

MILP_MAX_PAIRS = 100 * 100  # `run` uses the MILP cross-checks only up to this many UAV x task pairs
MILP_INFINITY = 1e20  # HiGHS (infinite_cost) and SCIP treat coefficients this large as infinite


def _too_large_for_milp(problem: AssignmentProblem, engine: str) -> SolveResult | None:
    """A MILP engine would read a coefficient >= 1e20 as infinity and fail or mislead: refuse it."""
    costs = problem.costs
    finite = costs[np.isfinite(costs)]
    largest = float(np.abs(finite).max()) if finite.size else 0.0
    if largest >= MILP_INFINITY:
        return _failure(problem, "error", f"{engine} treats costs of {MILP_INFINITY:g} or more as infinite and this "
                                          f"matrix has one of {largest:.3g}; give a forbidden pair as null instead "
                                          "of a big number")
    return None


def _assignment_from_pairs(n_uavs: int, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> tuple[int | None, ...]:
    out: list[int | None] = [None] * n_uavs
    for i, j in zip(rows, cols):
        out[int(i)] = int(j)
    return tuple(out)


def _result(problem: AssignmentProblem, assignment: tuple[int | None, ...], status: str,
            message: str = "") -> SolveResult:
    return SolveResult(assignment=assignment, cost=assignment_cost(problem.costs, assignment),
                       status=status, message=message)


def _failure(problem: AssignmentProblem, status: str, message: str) -> SolveResult:
    return SolveResult(assignment=(None,) * problem.n_uavs, cost=math.inf, status=status, message=message)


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


@contextlib.contextmanager
def _native_stdout_silenced() -> Iterator[None]:
    """HiGHS prints its banner and SCIP its errors from C/C++ straight to file descriptors 1 and 2,
    before any option applies; keep them out of ``--json`` output and the terminal by pointing both
    at /dev/null for the duration (the solver's status says what went wrong)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as sink:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


def time_limit_ms(seconds: float) -> int:
    """OR-Tools' limit in milliseconds: at least 1 (0 means no limit), at most what an int64 holds."""
    return int(min(max(1.0, seconds * 1000.0), 2.0 ** 62))


def highs_options(time_limit_s: float | None, zero_gap: bool = False) -> dict[str, bool | float]:
    """HiGHS options through cvxpy: silent, the run's time limit, and with ``zero_gap`` no
    relative or absolute MIP gap (HiGHS stops at 1e-4 relative by default)."""
    options: dict[str, bool | float] = {"output_flag": False}
    if zero_gap:
        options.update(mip_rel_gap=0.0, mip_abs_gap=0.0)
    if time_limit_s is not None:
        options["time_limit"] = float(time_limit_s)
    return options


def scip_zero_gap():  # -> pywraplp.MPSolverParameters
    """Solve parameters asking OR-Tools' SCIP for a relative MIP gap of 0 (its default is 1e-4)."""
    from ortools.linear_solver import pywraplp
    settings = pywraplp.MPSolverParameters()
    settings.SetDoubleParam(pywraplp.MPSolverParameters.RELATIVE_MIP_GAP, 0.0)
    return settings


def rows_of(owners: NDArray[np.int64], count: int, values: NDArray[np.float64] | None = None):  # -> csr_matrix
    """The (count x k) sparse matrix with ``values`` (default 1) at (owners[k], k): one
    constraint row per UAV or task over the k pair variables."""
    from scipy.sparse import csr_matrix
    k = len(owners)
    return csr_matrix((np.ones(k) if values is None else values, (owners, np.arange(k))), shape=(count, k))


def members_of(owners: NDArray[np.int64], count: int) -> list[list[int]]:
    """The pair variables of each of ``count`` UAVs or tasks, for OR-Tools' row-by-row models."""
    members: list[list[int]] = [[] for _ in range(count)]
    for k, owner in enumerate(owners.tolist()):
        members[owner].append(k)
    return members


def _incidence(problem: AssignmentProblem) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    rows, cols = np.nonzero(np.isfinite(problem.costs))
    return rows, cols, problem.costs[rows, cols]


def _assignment_from_x(problem: AssignmentProblem, rows: NDArray[np.int64], cols: NDArray[np.int64],
                       x: NDArray[np.float64]) -> tuple[int | None, ...]:
    chosen = np.asarray(x) > 0.5
    return _assignment_from_pairs(problem.n_uavs, rows[chosen], cols[chosen])


def build_cvxpy_model(problem: AssignmentProblem):  # -> (cvxpy.Problem, variable, rows, cols)
    """Boolean assignment variables for the finite pairs; equality on the side that is fully served."""
    import cvxpy as cp
    rows, cols, weights = _incidence(problem)
    x = cp.Variable(len(rows), boolean=True)
    by_uav, by_task = rows_of(rows, problem.n_uavs), rows_of(cols, problem.n_tasks)
    if problem.n_uavs <= problem.n_tasks:
        constraints = [by_uav @ x == 1, by_task @ x <= 1]
    else:
        constraints = [by_uav @ x <= 1, by_task @ x == 1]
    return cp.Problem(cp.Minimize(weights @ x), constraints), x, rows, cols


@register("milp-cvxpy", "exact", "boolean MILP through cvxpy, solved by HiGHS (zero gap for gap)",
          max_pairs_in_run=MILP_MAX_PAIRS, families=("lap", "gap", "bottleneck"))
def milp_cvxpy(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """The assignment MILP in cvxpy, solved by HiGHS (a formulation cross-check); for gap the GAP
    MILP, for bottleneck the min-max MILP then the least total at that value."""
    try:
        import cvxpy as cp
    except ImportError as exc:  # pragma: no cover
        return _failure(problem, "unavailable", f"cvxpy is not installed: {exc}")
    if problem.family == "gap":
        from .gap_exact import gap_cvxpy
        return gap_cvxpy(problem)
    if problem.family == "bottleneck":
        from .bottleneck import bottleneck_milp
        return bottleneck_milp(problem, "cvxpy")
    if "HIGHS" not in cp.installed_solvers():
        return _failure(problem, "unavailable", "cvxpy has no HiGHS solver (pip install highspy)")
    refused = _too_large_for_milp(problem, "HiGHS")
    if refused:
        return refused
    start = time.perf_counter()
    model, x, rows, cols = build_cvxpy_model(problem)
    built = time.perf_counter()
    try:
        with _native_stdout_silenced():
            model.solve(solver=cp.HIGHS, **highs_options(problem.time_limit_s))
    except cp.error.SolverError as exc:
        return _failure(problem, "error", f"HiGHS via cvxpy: {exc}")
    total = time.perf_counter() - built
    engine = model.solver_stats.solve_time if model.solver_stats is not None else None
    engine = total if engine is None else engine
    # cvxpy compiles the model inside solve(): count that compilation as model building
    timing = f"build {built - start + total - engine:.3f} s, solve {engine:.3f} s"
    if model.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return _failure(problem, "infeasible", f"HiGHS: infeasible ({timing})")
    if x.value is None:
        status = "time_limit" if problem.time_limit_s is not None else "error"
        return _failure(problem, status, f"HiGHS status {model.status} ({timing})")
    assignment = _assignment_from_x(problem, rows, cols, x.value)
    status = "optimal" if model.status == cp.OPTIMAL else "time_limit"
    return _result(problem, assignment, status, f"HiGHS {model.status}; {timing}")


def build_ortools_model(problem: AssignmentProblem, backend: str = "SCIP"):  # -> (solver, vars, rows, cols)
    """The same MILP in OR-Tools' linear solver wrapper."""
    from ortools.linear_solver import pywraplp
    solver = pywraplp.Solver.CreateSolver(backend)
    if solver is None:
        raise ImportError(f"OR-Tools has no {backend} backend")
    rows, cols, weights = _incidence(problem)
    xs = [solver.BoolVar(f"x{k}") for k in range(len(rows))]
    by_uav, by_task = members_of(rows, problem.n_uavs), members_of(cols, problem.n_tasks)
    uav_equal = problem.n_uavs <= problem.n_tasks
    for members in by_uav:
        total = solver.Sum([xs[k] for k in members])
        solver.Add(total == 1 if uav_equal else total <= 1)
    for members in by_task:
        total = solver.Sum([xs[k] for k in members])
        solver.Add(total <= 1 if uav_equal else total == 1)
    objective = solver.Objective()
    for var, weight in zip(xs, weights):
        objective.SetCoefficient(var, float(weight))
    objective.SetMinimization()
    return solver, xs, rows, cols


@register("milp-ortools", "exact", "boolean MILP through OR-Tools' linear solver, solved by SCIP (zero gap for gap)",
          max_pairs_in_run=MILP_MAX_PAIRS, families=("lap", "gap", "bottleneck"))
def milp_ortools(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """The assignment MILP in OR-Tools with SCIP: a different modelling layer *and* a different
    MIP engine from ``milp-cvxpy`` (HiGHS), so the two cross-check each other (CP-SAT cannot
    prove n = 100 within 30 s on two workers). gap and bottleneck as in ``milp-cvxpy``."""
    if problem.family == "gap":
        from .gap_exact import gap_ortools
        return gap_ortools(problem)
    if problem.family == "bottleneck":
        from .bottleneck import bottleneck_milp
        return bottleneck_milp(problem, "ortools")
    refused = _too_large_for_milp(problem, "SCIP")
    if refused:
        return refused
    try:
        from ortools.linear_solver import pywraplp
        start = time.perf_counter()
        solver, xs, rows, cols = build_ortools_model(problem)
    except ImportError as exc:
        return _failure(problem, "unavailable", str(exc))
    built = time.perf_counter()
    if problem.time_limit_s is not None:
        solver.SetTimeLimit(time_limit_ms(problem.time_limit_s))  # 0 would mean no limit
    with _native_stdout_silenced():
        status = solver.Solve()
    timing = f"build {built - start:.3f} s, solve {time.perf_counter() - built:.3f} s"
    names = {pywraplp.Solver.OPTIMAL: "OPTIMAL", pywraplp.Solver.FEASIBLE: "FEASIBLE",
             pywraplp.Solver.INFEASIBLE: "INFEASIBLE", pywraplp.Solver.UNBOUNDED: "UNBOUNDED",
             pywraplp.Solver.ABNORMAL: "ABNORMAL", pywraplp.Solver.NOT_SOLVED: "NOT_SOLVED",
             pywraplp.Solver.MODEL_INVALID: "MODEL_INVALID"}
    name = names.get(status, str(status))
    if status == pywraplp.Solver.INFEASIBLE:
        return _failure(problem, "infeasible", f"SCIP: infeasible ({timing})")
    if status not in (pywraplp.Solver.OPTIMAL, pywraplp.Solver.FEASIBLE):
        stopped = status == pywraplp.Solver.NOT_SOLVED and problem.time_limit_s is not None
        what = "stopped by the time limit without an incumbent" if stopped else "did not solve the model"
        return _failure(problem, "time_limit" if stopped else "error", f"SCIP {name}: {what} ({timing})")
    assignment = _assignment_from_x(problem, rows, cols, np.array([v.solution_value() for v in xs]))
    label = "optimal" if status == pywraplp.Solver.OPTIMAL else "time_limit"
    return _result(problem, assignment, label, f"SCIP {'OPTIMAL' if label == 'optimal' else 'FEASIBLE'}; {timing}")


@register("cpsat", "exact", "the GAP as an OR-Tools CP-SAT model (a third engine; exact on integral data)",
          max_pairs_in_run=MILP_MAX_PAIRS, families=("gap",))
def cpsat(problem: AssignmentProblem, rng: np.random.Generator) -> SolveResult:
    """CP-SAT on the GAP; see :func:`allocbench.solvers.gap_exact.gap_cpsat`."""
    from .gap_exact import gap_cpsat
    return gap_cpsat(problem)
