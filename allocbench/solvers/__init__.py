"""Solvers behind one protocol: a registry of exact solvers and heuristics, plus user callables."""

from __future__ import annotations

import importlib
from typing import Any

from allocbench.solvers.base import (
    DEFAULT_BUDGET,
    SOLVERS,
    AssignmentProblem,
    InfeasibleError,
    Solver,
    SolveResult,
    SolverSpec,
    did_you_mean,
    register,
)

# The registration order is the registry's, and so the order of every listing and sweep.
# isort: off
from allocbench.solvers.heuristics import baselines  # noqa: F401 - registers its solvers
from allocbench.solvers.exact import bottleneck  # noqa: F401 - registers its solvers
from allocbench.solvers.libraries import deap_adapter  # noqa: F401 - registers its solvers
from allocbench.solvers.exact import engines  # noqa: F401 - registers its solvers
from allocbench.solvers.heuristics import gap_anneal  # noqa: F401 - registers its solvers
from allocbench.solvers.heuristics import gap_heuristics  # noqa: F401 - registers its solvers
from allocbench.solvers.exact import gap_lagrangian  # noqa: F401 - registers its solvers
from allocbench.solvers.heuristics import memetic_de  # noqa: F401 - registers its solvers
from allocbench.solvers.libraries import nevergrad_adapter  # noqa: F401 - registers its solvers
from allocbench.solvers.heuristics import paper_de  # noqa: F401 - registers its solvers
from allocbench.solvers.libraries import pymoo_adapter  # noqa: F401 - registers its solvers
from allocbench.solvers.heuristics import routing_ortools  # noqa: F401 - registers its solvers
from allocbench.solvers.heuristics import routing_pyvrp  # noqa: F401 - registers its solvers

# isort: on

USER_ACCOUNTING = ("user callable: every evaluate() is counted by the harness; reads of problem.costs are "
                   "detected and marked, not counted")

__all__ = ["DEFAULT_BUDGET", "SOLVERS", "AssignmentProblem", "InfeasibleError", "SolveResult", "Solver",
           "SolverSpec", "register", "registered", "resolve_solver"]


def resolve_solver(solver: str | Any, params: dict[str, Any] | None = None) -> SolverSpec:
    """A registry name, a ``package.module:callable`` path, or a callable -> its SolverSpec,
    configured by ``params`` and by a ``NAME[key=value,...]`` label (see :mod:`.params`).

    The configured spec is named by its canonical label and carries every parameter (defaults
    filled in), so two spellings of one configuration are one solver to the store.
    User callables count as heuristics: ``run`` repeats them ``--runs`` times with fresh seeds.
    """
    from dataclasses import replace

    from allocbench.solvers.params import check_params, label, split_label
    given = dict(params or {})
    if isinstance(solver, str):
        solver, in_label = split_label(solver)
        for key in in_label:
            if key in given:
                raise ValueError(f"solver {solver}: parameter {key!r} given both in the label and in params")
        given = {**in_label, **given}
    spec = _resolve_plain(solver)
    if not given:
        return spec
    checked = check_params(spec.name, spec.params if spec.builtin else given, spec.choices, given)
    budget = checked.pop("budget", None)
    if spec.check is not None and not spec.missing():
        spec.check({**spec.params, **checked})
    return replace(spec, name=label(spec.name, {**checked, **({"budget": budget} if budget else {})}),
                   params={**(spec.params if spec.builtin else {}), **checked}, budget=budget)


def registered(label: str) -> SolverSpec | None:
    """The spec of a registered solver's label (a configured one too), or None: a
    ``module:callable`` label (a user's, known without importing it) or an unknown name."""
    if ":" in str(label).split("[", 1)[0]:
        return None
    try:
        return resolve_solver(str(label))
    except ValueError:
        return None


def _resolve_plain(solver: str | Any) -> SolverSpec:
    if callable(solver):
        name = getattr(solver, "__name__", type(solver).__name__)
        return SolverSpec(name, "heuristic", solver, "user callable", accounting=USER_ACCOUNTING, builtin=False,
                          families=declared_families(solver))
    if not isinstance(solver, str):
        raise ValueError(f"solver must be a name or a callable, got {type(solver).__name__}")
    if solver in SOLVERS:
        return SOLVERS[solver]
    if ":" in solver:
        module_name, _, attribute = solver.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            hint = (f"; is the folder holding {module_name.split('.')[0]} on PYTHONPATH? "
                    "(e.g. PYTHONPATH=. allocbench ...)" if isinstance(exc, ModuleNotFoundError) else "")
            raise ValueError(f"solver {solver!r}: cannot import module {module_name!r}: {exc}{hint}") from None
        except Exception as exc:  # noqa: BLE001 - a user module that fails while importing
            raise ValueError(f"solver {solver!r}: importing {module_name!r} failed: "
                             f"{type(exc).__name__}: {exc}") from None
        function = getattr(module, attribute, None)
        if not callable(function):
            raise ValueError(f"solver {solver!r}: {module_name} has no callable {attribute!r}")
        return SolverSpec(solver, "heuristic", function, "user callable", accounting=USER_ACCOUNTING, builtin=False,
                          families=declared_families(function))
    raise ValueError(f"unknown solver {solver!r}{did_you_mean(solver, SOLVERS)} (known: {', '.join(SOLVERS)}; "
                     "or give package.module:callable)")


def declared_families(function: Any) -> tuple[str, ...]:
    """The families a user callable declares in its ``families`` attribute (default: lap only)."""
    from allocbench.core.family import family_names
    known = family_names()
    declared = getattr(function, "families", ("lap",))
    if isinstance(declared, str):
        declared = (declared,)
    try:
        declared = tuple(str(f) for f in declared)
    except TypeError:
        raise ValueError(f"solver {getattr(function, '__name__', function)!r}: families must be a list of "
                         f"{', '.join(known)}") from None
    unknown = [f for f in declared if f not in known]
    if unknown or not declared:
        raise ValueError(f"solver {getattr(function, '__name__', function)!r}: unknown family "
                         f"{unknown[0] if unknown else '(none)'!r} in its families (expected {', '.join(known)})")
    return declared
