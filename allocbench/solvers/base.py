"""The Solver protocol, the solver registry and the helpers solvers share (the result type is in the core)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from allocbench.core.cost_arrays import MAX_ABS_COST, InfeasibleError, as_cost_array, check_cost_matrix  # noqa: F401 - their old home
from allocbench.core.problem import DEFAULT_BUDGET, Problem  # noqa: F401 - DEFAULT_BUDGET: the registry re-exports it
from allocbench.core.result import SolveResult  # noqa: F401 - its old home, kept for code that imports it from here

AssignmentProblem = Problem  # the name of the first release


class Solver(Protocol):
    """Any callable ``solver(problem, rng) -> SolveResult`` is a solver."""

    def __call__(self, problem: Problem, rng: np.random.Generator) -> SolveResult | Any: ...


Kind = Literal["exact", "heuristic"]

COUNTED = "counted by the harness: each evaluate() is one evaluation"
EXACT_ACCOUNTING = "exact solver: reads the matrix, no evaluation budget"


@dataclass(frozen=True)
class SolverSpec:
    """A registered solver: its CLI name, kind, callable, parameters, size limit for `run`, and how
    its work is counted (``accounting``; ``reads_costs`` when it reads the matrix outside the
    counted ``evaluate``)."""

    name: str
    kind: Kind
    function: Solver
    summary: str
    params: dict[str, Any] = field(default_factory=dict)
    max_pairs_in_run: int | None = None  # `run` skips larger problems by default (MILP paths)
    deterministic: bool = False          # a heuristic that ignores its seed runs once in `run`
    accounting: str = COUNTED
    reads_costs: bool = False
    builtin: bool = True
    choices: dict[str, tuple[Any, ...]] = field(default_factory=dict)  # allowed values of a parameter
    budget: int | None = None  # a per-solver budget, set by the reserved parameter ``budget``
    families: tuple[str, ...] = ("lap",)  # the problem families it solves
    compiled: bool = False  # runs numba kernels: prepared before any run's clock (allocbench.solvers.warmup)
    requires: tuple[str, ...] = ()  # the optional libraries (import names) it runs on: an extra
    check: Callable[[dict[str, Any]], None] | None = None  # refuses a configuration (ValueError) at once

    def supports(self, family: str) -> bool:
        return family in self.families

    def missing(self) -> tuple[str, ...]:
        """The libraries it requires that are not installed (found without importing them)."""
        import importlib.util
        return tuple(lib for lib in self.requires if importlib.util.find_spec(lib) is None)


SOLVERS: dict[str, SolverSpec] = {}


def register(name: str, kind: Kind, summary: str, params: dict[str, Any] | None = None,
             max_pairs_in_run: int | None = None, deterministic: bool = False,
             accounting: str | None = None, reads_costs: bool | None = None,
             choices: dict[str, tuple[Any, ...]] | None = None,
             families: tuple[str, ...] = ("lap",), compiled: bool = False,
             requires: tuple[str, ...] = (),
             check: Callable[[dict[str, Any]], None] | None = None) -> Callable[[Solver], Solver]:
    """Decorator adding a solver to :data:`SOLVERS`; a name may be registered only once.

    ``params`` are the solver's settable parameters with their defaults (it reads them from
    ``problem.params``); ``choices`` lists the allowed values of a parameter where its default's
    type is not enough. ``accounting`` states how the solver's work is charged; a solver that reads
    ``problem.costs`` outside ``evaluate`` must say so (``reads_costs=True``). ``families`` are
    the problem families (lap, gap, bottleneck) it solves; a sweep runs it on no other. ``compiled``
    marks a solver that runs numba kernels, which a sweep compiles once before forking its workers.
    ``requires`` names the optional libraries it imports (an adapter of another library's optimizer):
    the default sweep leaves it out, and a sweep naming it refuses it where they are not installed.
    ``check`` refuses a configuration (ValueError) when it is resolved, before any run, where the
    parameters' types and ``choices`` are not enough (a name in the library's own registry).
    """
    def add(function: Solver) -> Solver:
        if name in SOLVERS:
            raise RuntimeError(f'Encountered a name collision "{name}"')
        exact = kind == "exact"
        SOLVERS[name] = SolverSpec(name, kind, function, summary, dict(params or {}), max_pairs_in_run,
                                   deterministic, accounting or (EXACT_ACCOUNTING if exact else COUNTED),
                                   exact if reads_costs is None else reads_costs,
                                   builtin=function.__module__.startswith("allocbench."),
                                   choices=dict(choices or {}), families=tuple(families), compiled=compiled,
                                   requires=tuple(requires), check=check)
        return function
    return add


def assignment_cost(costs: NDArray[np.float64], assignment: tuple[int | None, ...]) -> float:
    """Total cost of an assignment (inf if it uses a forbidden pair)."""
    rows = [i for i, j in enumerate(assignment) if j is not None]
    cols = [assignment[i] for i in rows]
    return float(costs[rows, cols].sum()) if rows else 0.0


def is_complete_assignment(costs: NDArray[np.float64], assignment: tuple[int | None, ...]) -> bool:
    """One task per UAV at most, each task once at most, and min(n_uavs, n_tasks) pairs served."""
    n_uavs, n_tasks = costs.shape
    if len(assignment) != n_uavs:
        return False
    used = [j for j in assignment if j is not None]
    return (all(0 <= j < n_tasks for j in used) and len(set(used)) == len(used)
            and len(used) == min(n_uavs, n_tasks))


def did_you_mean(word: str, choices: Any) -> str:
    """'; did you mean X?' for the closest of ``choices``, or ''."""
    import difflib
    options = [str(c) for c in choices]
    same = [c for c in options if c.lower() == str(word).lower()]  # 'f' for 'F': difflib sees nothing alike
    close = same or difflib.get_close_matches(str(word), options, n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""
