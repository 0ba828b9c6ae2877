"""What the MILP formulations share: engine options, output silencing, sparse constraint rows."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

MILP_MAX_PAIRS = 100 * 100  # `run` uses the MILP cross-checks only up to this many UAV x task pairs
MILP_INFINITY = 1e20  # HiGHS (infinite_cost) and SCIP treat coefficients this large as infinite


@contextlib.contextmanager
def native_stdout_silenced() -> Iterator[None]:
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


def cvxpy_without_highs() -> str:
    """Why cvxpy cannot solve the MILPs here, or '' when its HiGHS solver is installed."""
    import cvxpy as cp
    return "" if "HIGHS" in cp.installed_solvers() else "cvxpy has no HiGHS solver (pip install highspy)"


def solve_with_highs(model: Any, time_limit_s: float | None, zero_gap: bool = False) -> str:
    """Solve a cvxpy model with HiGHS, its native output silenced: '' or what the engine raised."""
    import cvxpy as cp
    try:
        with native_stdout_silenced():
            model.solve(solver=cp.HIGHS, **highs_options(time_limit_s, zero_gap=zero_gap))
    except cp.error.SolverError as exc:
        return f"HiGHS via cvxpy: {exc}"
    return ""


def too_large_for_milp(engine: str, **coefficients: NDArray[np.float64]) -> str:
    """Why ``engine`` would misread a coefficient (one of 1e20 or more reads as infinite), or ''."""
    for name, array in coefficients.items():
        finite = array[np.isfinite(array)]
        largest = float(np.abs(finite).max()) if finite.size else 0.0
        if largest >= MILP_INFINITY:
            return (f"{engine} treats {name} of {MILP_INFINITY:g} or more as infinite and this problem has one of "
                    f"{largest:.3g}; give a forbidden pair as null instead of a big number")
    return ""


def highs_refusal(**coefficients: NDArray[np.float64]) -> tuple[str, str] | None:
    """(status, reason) when cvxpy cannot solve this model with HiGHS here: 'unavailable' without
    the solver, 'error' for a coefficient HiGHS would read as infinite; None when it can."""
    missing = cvxpy_without_highs()
    if missing:
        return "unavailable", missing
    too_large = too_large_for_milp("HiGHS", **coefficients)
    return ("error", too_large) if too_large else None


def highs_without_incumbent(model: Any, x: Any, time_limit_s: float | None) -> str:
    """The status of a solved cvxpy model that has no assignment to read ('infeasible', 'time_limit'
    under a limit, else 'error'), or '' when ``x`` holds one."""
    import cvxpy as cp
    if model.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return "infeasible"
    if x.value is None:
        return "time_limit" if time_limit_s is not None else "error"
    return ""
