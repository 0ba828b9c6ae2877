"""Solvers behind one protocol: a registry of exact solvers and heuristics, plus user callables."""

from __future__ import annotations

import importlib
from typing import Any

from . import baselines, exact, memetic_de, paper_de  # noqa: F401 - importing registers the solvers
from .base import (DEFAULT_BUDGET, SOLVERS, AssignmentProblem, InfeasibleError, SolveResult, Solver,
                   SolverSpec, register)

__all__ = ["DEFAULT_BUDGET", "SOLVERS", "AssignmentProblem", "InfeasibleError", "SolveResult", "Solver",
           "SolverSpec", "register", "resolve_solver"]


def resolve_solver(solver: str | Any) -> SolverSpec:
    """A registry name, a ``package.module:callable`` path, or a callable -> its SolverSpec.

    User callables count as heuristics: ``run`` repeats them ``--runs`` times with fresh seeds.
    """
    if callable(solver):
        name = getattr(solver, "__name__", type(solver).__name__)
        return SolverSpec(name, "heuristic", solver, "user callable")
    if not isinstance(solver, str):
        raise ValueError(f"solver must be a name or a callable, got {type(solver).__name__}")
    if solver in SOLVERS:
        return SOLVERS[solver]
    if ":" in solver:
        module_name, _, attribute = solver.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ValueError(f"solver {solver!r}: cannot import module {module_name!r}: {exc}") from None
        function = getattr(module, attribute, None)
        if not callable(function):
            raise ValueError(f"solver {solver!r}: {module_name} has no callable {attribute!r}")
        return SolverSpec(solver, "heuristic", function, "user callable")
    raise ValueError(f"unknown solver {solver!r} (known: {', '.join(SOLVERS)}; "
                     "or give package.module:callable)")
